"""MSRnet's configuration: the paper's model structures (Table I's variants) and what rebuilds a model, saved in
every checkpoint."""
from __future__ import annotations

from dataclasses import dataclass, field

from workbench.errors import WorkbenchError
from workbench.models.backbones import get_backbone
from workbench.models.fusion import check_fusion
from workbench.policies.goal.config import GoalConfig
from workbench.registry import Registry

CONTROL_HIDDEN = (1024, 512, 256, 128)          # five fully connected layers with the output


@dataclass(frozen=True)
class Variant:
    """One of the paper's model structures (Table I)."""
    name: str
    reasoning: bool          # the self-reasoning branch: a multi-task model that names the task itself
    ssp: bool                # shared shallow layers: one stem feeds both branches

    @property
    def one_task(self) -> bool:
        """Without the reasoning branch a model learns one task (--task), on that task's data alone."""
        return not self.reasoning


VARIANTS: Registry[Variant] = Registry("variant")
for _v in (Variant("msrnet", reasoning=True, ssp=True), Variant("msrnet-nossp", reasoning=True, ssp=False),
           Variant("task-specific", reasoning=False, ssp=False)):
    VARIANTS.add(_v.name, _v)


def one_task(variant: str) -> bool:
    """Whether `variant` (a known one) learns one task; False for a name not registered (validate says so)."""
    return variant in VARIANTS and VARIANTS.get(variant).one_task


@dataclass
class ModelConfig(GoalConfig):
    """What rebuilds an MSRnet (or one of the paper's baselines): saved in every checkpoint."""
    variant: str = "msrnet"
    backbone: str = "inception_v3"
    control_hidden: tuple[int, ...] = field(default=CONTROL_HIDDEN)
    fusion: str = "concat"                       # how several views are joined (models/fusion.py)

    @property
    def own_task(self) -> str | None:
        """The one task a task-specific model learns (and is scored on); None for a multi-task model."""
        return self.task if one_task(self.variant) else None

    def validate(self) -> None:
        variant = VARIANTS.get(self.variant)
        get_backbone(self.backbone)
        if variant.one_task and self.task not in self.tasks:
            raise WorkbenchError(f"a task-specific model needs --task, one of {', '.join(self.tasks)}")
        super().validate()
        check_fusion(self.fusion)
        if self.fusion != "concat" and self.views == 1:
            raise WorkbenchError(f"--fusion {self.fusion} joins several views; give --cameras two or more")
