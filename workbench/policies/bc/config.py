"""A behaviour-cloning policy's configuration: its variants (told the task or not) and what rebuilds it, saved in its
checkpoint as ModelConfig is in MSRnet's."""
from __future__ import annotations

from dataclasses import dataclass

from workbench.cli_args import flag
from workbench.errors import WorkbenchError
from workbench.models import resnet  # noqa: F401  (registers the encoders)
from workbench.models.encoders import ENCODERS
from workbench.policies.config import PolicyConfig
from workbench.registry import Registry

CHUNK = 10                    # actions a step predicts: 1 s at the 10 Hz the demos are recorded at
KEYPOINTS = 32                # the spatial softmax's (robomimic's default)
HIDDEN = (512, 512)


@dataclass(frozen=True)
class BCVariant:
    name: str
    told: bool                # given the task as a one-hot vector


BC_VARIANTS: Registry[BCVariant] = Registry("variant")
for _v in (BCVariant("bc", told=False), BCVariant("bc-told", told=True)):
    BC_VARIANTS.add(_v.name, _v)


@dataclass(frozen=True)
class BCOptions:
    """A BC run's own options (`train --encoder`, `--chunk`), kept in TrainConfig.options."""
    encoder: str = flag("resnet18", "a BC policy's image encoder (models/encoders.py)", choices=tuple(ENCODERS))
    chunk: int = flag(CHUNK, "a BC policy's action chunk: the next K actions predicted a step (ACT)", metavar="K",
                      rule="positive")


@dataclass
class BCConfig(PolicyConfig):
    """What rebuilds a BC policy: saved in its checkpoint, as ModelConfig is in MSRnet's."""
    variant: str = "bc"
    input_size: tuple[int, int] = (160, 120)     # W, H
    cameras: tuple[str, ...] = ("agentview",)
    encoder: str = "resnet18"
    chunk: int = CHUNK
    keypoints: int = KEYPOINTS
    hidden: tuple[int, ...] = HIDDEN
    policy: str = "bc"                           # tells a BC checkpoint from an MSRnet one (registry.owner)

    @property
    def told(self) -> bool:
        return BC_VARIANTS.get(self.variant).told

    @property
    def depth(self) -> bool:
        return False

    @property
    def own_task(self) -> None:
        """A BC policy learns every task (what MSRnet's task-specific models do not)."""
        return None

    def validate(self) -> None:
        BC_VARIANTS.get(self.variant)
        ENCODERS.get(self.encoder)
        if not 1 <= self.chunk <= 100:
            raise WorkbenchError(f"--chunk must be in [1, 100] actions, got {self.chunk}")
        if tuple(self.cameras) != ("agentview",):
            raise WorkbenchError(f"a BC policy sees agentview alone; got cameras {', '.join(self.cameras)}")
