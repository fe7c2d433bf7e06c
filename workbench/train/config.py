"""One training run's configuration, and `workbench train`'s flags: each field's default and help are its flag's
(cli_args.flag), declared once, beside the field; the recipe's fields come from Recipe (profiles.py)."""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

from workbench.cameras import DEFAULT_CAMERAS
from workbench.cli_args import camera_names, flag
from workbench.cli_args import seed as seed_type
from workbench.device import pick_device
from workbench.errors import WorkbenchError
from workbench.tasks import TASKS
from workbench.train.loss import LossConfig
from workbench.train.precision import resolve_precision
from workbench.train.profiles import Recipe, get_profile, per_profile, recipe_overrides, with_recipe_overrides


def _variants() -> list[str]:
    from workbench.policies import POLICIES

    return list(POLICIES.variants())


def _backbones() -> tuple[str, ...]:
    from workbench.models.backbones import BACKBONES

    return BACKBONES.names()


def _fusions() -> tuple[str, ...]:
    from workbench.models.fusion import FUSIONS

    return FUSIONS.names()


def _tasks() -> list[str]:
    return list(TASKS)


def _scene_choices() -> tuple[str, ...]:
    from workbench.tasks import SCENE_CHOICES

    return SCENE_CHOICES


def _profiles() -> tuple[str, ...]:
    from workbench.train.profiles import PROFILE_NAMES

    return PROFILE_NAMES


def _precisions() -> tuple[str, ...]:
    from workbench.train.precision import PRECISIONS

    return tuple(PRECISIONS)


@dataclass
@with_recipe_overrides
class TrainConfig:
    """One training run, and `workbench train`'s flags: each field's default and help are its flag's (cli_args.flag).
    Besides the fields below it has one per Recipe field (epochs, lr, ...: the recipe's declaration,
    profiles.with_recipe_overrides), each None to take the profile's value."""
    dataset: str = flag(help="the collection to train on (mask/train; mask/valid selects the kept epoch)", parse=str)
    out: str = flag("runs/msrnet", "the run's folder: best.pt, last.pt, metrics.jsonl, config.json", parse=str)
    variant: str = flag("msrnet", "the model: MSRnet and the paper's baselines, closed-loop behaviour cloning (docs/bc.md), "
                        "or an installed policy's (workbench/policies)", choices=_variants)
    backbone: str = flag("inception_v3", "a goal model's backbone (Table III)", choices=_backbones)
    cameras: tuple[str, ...] = flag(DEFAULT_CAMERAS, "views the model sees, comma-separated, agentview first (late "
                                    "fusion; README: views)", metavar="NAMES", parse=camera_names)
    depth: bool = flag(False, "give each view its depth as a fourth input channel")
    fusion: str = flag("concat", "how several views are joined (attention mixes them before joining)", choices=_fusions)
    task: str | None = flag(None, "the task of a task-specific model, which needs one (default: none)",
                           choices=_tasks)
    tasks: tuple[str, ...] | None = flag(None, "the tasks a multi-task model learns (default: every task of the training "
                                         "demos)", choices=_tasks, nargs="+", metavar="TASK")
    scenes: str = flag("all", "the scene types trained and validated on", choices=_scene_choices)
    profile: str = flag("cpu", "input size, width and training recipe (README: profiles)", choices=_profiles)
    seed: int = flag(0, "weights' init, shuffle and augmentation", parse=seed_type)
    pretrained: str | None = flag(None, "torchvision ImageNet checkpoint file for the backbone (default: none: "
                                  "random init)", parse=str)
    init_from: str | None = flag(None, "workbench checkpoint to fine-tune from (default: none)", parse=str)
    resume: bool = flag(False, "continue the run in --out from its last.pt")
    overwrite: bool = flag(False, "replace the run in --out (its best.pt, last.pt, metrics.jsonl, config.json); without "
                           "it, or --resume, an --out that holds a run is refused")
    device: str = flag("auto", "cpu, cuda, cuda:N or auto", parse=str)
    loader_workers: int = flag(0, "data-loader processes", rule="nonneg")
    precision: str | None = flag(None, "arithmetic of the model's forward and backward: fp32, bf16 (autocast; weights, "
                                 "loss and FK stay fp32), fp16 (GPUs), auto (bf16 where the device has it natively) "
                                 f"(default: {per_profile(lambda p: p.precision)})", choices=_precisions)
    compile: bool | None = flag(None, "torch.compile the training step (minutes of compiling first; docs/throughput.md) "
                                f"(default: {per_profile(lambda p: p.compile)})")
    stop_after: int | None = flag(None, "end after N more epochs (for time-sliced jobs; --resume continues; default: "
                                  "run every epoch)", metavar="N", rule="positive")
    demos_per_task: int | None = flag(None, "train on the first N demos of each (task, scene) only (data scaling; "
                                      "validation stays whole; default: every demo)", metavar="N", rule="positive")
    loss: LossConfig = field(default_factory=LossConfig)     # its own flags (train/loss.py)
    options: dict[str, Any] = field(default_factory=dict)   # the policy's own (its PolicySpec's options dataclass)

    if TYPE_CHECKING:        # what the type checker cannot see: the recipe's fields, added by the decorator
        def __init__(self, dataset: str, out: str = ..., **options: Any) -> None: ...

    def recipe(self, epochs: int | None = None) -> Recipe:
        """The profile's recipe with this run's overrides, checked; `epochs` a policy's own default (BC's)."""
        given = recipe_overrides(self)
        given["select"] = given["select"] or ("last" if self.init_from else None)   # a fine-tune: see FINETUNE_LR_SCALE
        given["epochs"] = given["epochs"] or epochs
        r = get_profile(self.profile).recipe.override(**given)
        r.validate()
        return r

    def resolved_precision(self) -> str:
        """The run's precision (given, else the profile's) resolved for its device; the seed checked beside it."""
        if not 0 <= self.seed < 2**63:
            raise WorkbenchError(f"--seed must be in [0, 2**63), got {self.seed}")
        return resolve_precision(self.precision or get_profile(self.profile).precision, pick_device(self.device))

    def to_dict(self) -> dict:
        d = asdict(self)
        d["loss"] = self.loss.to_dict()
        return d
