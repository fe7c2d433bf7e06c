"""Training profiles: the paper's setting, a reduced one for a 2-core CPU, and a seconds-long smoke test.

A profile scales the input size, the channel width and the schedule, and names the training recipe
(optimiser, learning-rate schedule, batch, init of the new layers), never the architecture's structure or
its parameter names. The `paper` profile keeps the paper's recipe exactly (SGD, batch 10, N(0, 0.01));
`cpu` and `smoke` use the recipe that learns from scratch on a CPU (AdamW, one-cycle, batch 32,
N(0, 0.044)): with the paper's recipe every model stays at its per-task mean joints there.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any, TypeVar

from workbench.cli_args import flag
from workbench.cli_help import shown_value
from workbench.errors import WorkbenchError

OPTIMIZERS = ("sgd", "adamw")
SCHEDULES = ("cosine", "onecycle", "constant")
SELECTIONS = ("best", "last")
C = TypeVar("C")


@dataclass(frozen=True)
class Recipe:
    """How the weights are fitted: the one declaration of the recipe, from which `workbench train` makes a flag
    for every field (its default: the profile's) and TrainConfig an override (with_recipe_overrides)."""
    optimizer: str = flag("sgd", choices=OPTIMIZERS)
    lr: float = flag(0.01, "peak learning rate of the new layers", rule="positive")
    schedule: str = flag("cosine", "per-batch learning-rate schedule", choices=SCHEDULES)   # cosine to 0, one-cycle, constant
    warmup: float = flag(0.0, "share of all steps spent warming up (one-cycle: rising)", rule="nonneg")     # linear
    momentum: float = flag(0.9, "SGD momentum / AdamW beta1", rule="nonneg")      # one-cycle cycles it down by 0.1
    weight_decay: float = flag(1e-4, rule="nonneg")
    batch_size: int = flag(10, rule="positive")                                    # the paper's
    backbone_lr_scale: float = flag(1.0, "backbones' learning rate relative to the new layers' (e.g. 0.1 to fine-tune)",
                                    rule="positive")
    init_std: float = flag(0.01, "std of new layers' N(0, std) init (paper: 0.01)", rule="positive")
    epochs: int = flag(40, rule="positive")
    bn_recalibrate: bool = flag(False, "recompute BatchNorm statistics on the training set before each validation")
    clutter: float = flag(0.0, "share of training images given painted distractor boxes (0 = none; README: profiles)",
                          metavar="SHARE", rule="nonneg")                         # augment.py
    ema: float = flag(0.0, "decay of the weights' moving average that validation, best.pt and prediction use (0 = off; "
                      "e.g. 0.98: train/ema.py)", metavar="DECAY", rule="nonneg")
    select: str = flag("best", "which epoch best.pt keeps: the best validation, or the last; a fine-tune (--init-from) "
                       "keeps the last", choices=SELECTIONS)      # last: a validation too small to rank

    def validate(self) -> None:
        if self.optimizer not in OPTIMIZERS:
            raise WorkbenchError(f"unknown optimizer {self.optimizer!r} (choose from {', '.join(OPTIMIZERS)})")
        if self.select not in SELECTIONS:
            raise WorkbenchError(f"unknown selection {self.select!r} (choose from {', '.join(SELECTIONS)})")
        if self.schedule not in SCHEDULES:
            raise WorkbenchError(f"unknown schedule {self.schedule!r} (choose from {', '.join(SCHEDULES)})")
        for name in ("lr", "init_std", "backbone_lr_scale"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise WorkbenchError(f"--{name.replace('_', '-')} must be a finite positive number, got {v}")
        if not (math.isfinite(self.clutter) and 0 <= self.clutter <= 1):
            raise WorkbenchError(f"--clutter is a share of the training images, in [0, 1]; got {self.clutter}")
        for name in ("momentum", "weight_decay", "warmup"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise WorkbenchError(f"--{name.replace('_', '-')} must be a finite number >= 0, got {v}")
        if self.ema >= 1:
            raise WorkbenchError(f"--ema is a decay below 1 (0 = off), got {self.ema}")
        if self.momentum >= 1:
            raise WorkbenchError(f"--momentum must be below 1, got {self.momentum}")
        if self.batch_size < 2:
            raise WorkbenchError(f"--batch-size must be at least 2 (BatchNorm), got {self.batch_size}")
        if self.epochs < 1:
            raise WorkbenchError(f"--epochs must be at least 1, got {self.epochs}")
        if self.warmup >= 1:
            raise WorkbenchError(f"--warmup is a share of all steps, below 1; got {self.warmup}")
        if self.schedule == "onecycle" and self.warmup <= 0:
            raise WorkbenchError("--schedule onecycle needs --warmup above 0 (the share of steps spent rising)")

    def override(self, **given) -> "Recipe":
        """This recipe with the options the user gave (None = keep the profile's)."""
        known = {f.name for f in fields(self)}
        return replace(self, **{k: v for k, v in given.items() if k in known and v is not None})

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def completed(cls, recorded: dict) -> dict:
        """A recipe recorded by an older version (a checkpoint, a plan), with every field added since at its
        default: that run ran with the default."""
        return cls().to_dict() | recorded


def with_recipe_overrides(cls: type[C]) -> type[C]:
    """Give a config class (under its @dataclass) one field per Recipe field, typed as the recipe's or None (None:
    the profile's value), so that the overrides are Recipe's own declaration, not a second list of its names."""
    for f in fields(Recipe):
        cls.__annotations__[f.name] = f"{f.type} | None"
        setattr(cls, f.name, None)
    return cls


def recipe_overrides(config: object) -> dict[str, Any]:
    """The recipe fields of a config made by with_recipe_overrides (or of parsed flags), by name."""
    return {f.name: getattr(config, f.name) for f in fields(Recipe)}


@dataclass(frozen=True)
class Profile:
    name: str
    input_size: tuple[int, int]      # W, H
    width: float
    recipe: Recipe
    cache_images: bool = False       # keep decoded, resized first frames in memory after first use
    why: str = ""
    study_epochs: int | None = None  # each training of `reproduce` (grid, scaling, views); None = the recipe's
    table_backbones: dict[str, str] = field(default_factory=dict)   # the paper's backbone -> the one `reproduce` trains
    precision: str = "fp32"          # the arithmetic of training and evaluation (train/precision.py)
    compile: bool = False            # torch.compile the training step (docs/throughput.md: what it costs and gains)
    bc_epochs: int = 40              # a behaviour-cloning run's (train/bc.py): an epoch there is every recorded frame

    def table_backbone(self, paper_backbone: str) -> str:
        """The backbone `reproduce` trains for a row of the paper's: the paper's own unless this profile
        substitutes one (and says why, in the README's profile table)."""
        return self.table_backbones.get(paper_backbone, paper_backbone)

    def epochs_for_study(self, given: int | None) -> int | None:
        """A study trains ten models or more on one time budget, where `workbench train` trains one: the
        user's --epochs, else the profile's study epochs, else (None) the recipe's own."""
        return given if given is not None else self.study_epochs

    def to_dict(self) -> dict:
        d = asdict(self)
        d["input_size"] = list(self.input_size)
        return d


# The recipe that learns on a CPU from scratch (the paper's stays at the per-task mean there): AdamW, one-cycle,
# batch 32, new layers N(0, 0.044) so that the control module's gradients are not starved, synthetic clutter on half
# the images for unseen distractors; what each piece gains is measured in docs/profiles.md and docs/results.md.
CPU_RECIPE = Recipe(optimizer="adamw", lr=2e-3, schedule="onecycle", warmup=0.3, momentum=0.95,
                    weight_decay=0.05, batch_size=32, init_std=0.044, epochs=120, clutter=0.5)
# `reproduce --profile cpu` trains eleven models or more: half the epochs, so that it fits 90 minutes on 2 cores
CPU_STUDY_EPOCHS = 60

# bf16 autocast where the CPU has AVX-512-BF16/AMX (fp32 elsewhere, where bf16 is emulated and slower); its speed
# and its accuracy against fp32 are in docs/throughput.md and docs/results.md; the paper profile keeps the paper's fp32
CPU_PRECISION = "auto"

# a BC epoch is every recorded frame (about 40 a demo): at the cpu profile this many fit one run at 300 demos a task
# well inside an hour on 2 cores (docs/results.md, "Behaviour cloning")
CPU_BC_EPOCHS = 12

# A fine-tune (Table II's last row) at a twentieth of the profile's learning rate, from the first step: at the
# one-cycle peak it wrecks the model it starts from; it keeps its last epoch, the complex validation split being too
# small to rank epochs (docs/history.md, "Synthetic clutter and the fine-tune"; docs/results.md, "One training")
FINETUNE_LR_SCALE = 0.05


# The plain VGG16 does not learn from scratch at this profile; with BatchNorm and pooled as the other backbones are
# it does (docs/history.md, "VGG16 from scratch"): `vgg16_bn` is the cpu profile's VGG16 row of Table III
CPU_TABLE_BACKBONES = {"vgg16": "vgg16_bn"}


def finetune_overrides(recipe: Recipe) -> dict:
    """The recipe options a fine-tune run changes (passed as TrainConfig fields)."""
    return {"lr": recipe.lr * FINETUNE_LR_SCALE, "schedule": "cosine", "warmup": 0.0, "select": "last"}

PROFILES = {
    "paper": Profile("paper", (640, 480), 1.0, Recipe(), why="the paper's setting (a GPU)"),
    "cpu": Profile("cpu", (160, 120), 0.25, CPU_RECIPE, cache_images=True,
                   why="one model in under 30 minutes, the whole grid in about 90, on 2 cores",
                   study_epochs=CPU_STUDY_EPOCHS, table_backbones=CPU_TABLE_BACKBONES, precision=CPU_PRECISION,
                   bc_epochs=CPU_BC_EPOCHS),
    "smoke": Profile("smoke", (96, 80), 0.125, replace(CPU_RECIPE, batch_size=16, epochs=2), cache_images=True,
                     why="seconds, for tests and the quickstart's grid",
                     table_backbones=CPU_TABLE_BACKBONES, precision=CPU_PRECISION, bc_epochs=1),
}
PROFILE_NAMES = tuple(PROFILES)


def get_profile(name: str) -> Profile:
    if name not in PROFILES:
        raise WorkbenchError(f"unknown profile {name!r} (choose from {', '.join(PROFILES)})")
    return PROFILES[name]


def per_profile(value: Callable[[Profile], Any], whose: str = "the profile's") -> str:
    """A setting the profile decides, for --help: "the profile's: paper 0.01, cpu 0.002, smoke 0.002", or "best in
    every profile" where they agree."""
    shown = {name: shown_value(value(p)) for name, p in PROFILES.items()}
    if len(set(shown.values())) == 1:
        return f"{next(iter(shown.values()))} in every profile"
    return f"{whose}: " + ", ".join(f"{name} {v}" for name, v in shown.items())


def recipe_default(name: str) -> str:
    """What stands in for recipe flag --NAME not given, for --help (a BC run's epochs are its profile's bc_epochs)."""
    words = per_profile(lambda p: getattr(p.recipe, name))
    if name == "epochs":
        bc = per_profile(lambda p: p.bc_epochs, whose="a BC run's")
        words += f"; {bc}"
    return words
