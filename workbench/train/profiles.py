"""Training profiles: the paper's setting, a reduced one for a 2-core CPU, and a seconds-long smoke test.

A profile scales the input size, the channel width and the schedule, and names the training recipe
(optimiser, learning-rate schedule, batch, init of the new layers), never the architecture's structure or
its parameter names. The `paper` profile keeps the paper's recipe exactly (SGD, batch 10, N(0, 0.01));
`cpu` and `smoke` use the recipe that learns from scratch on a CPU (AdamW, one-cycle, batch 32,
N(0, 0.044)): with the paper's recipe every model stays at its per-task mean joints there.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace

from workbench.errors import WorkbenchError

OPTIMIZERS = ("sgd", "adamw")
SCHEDULES = ("cosine", "onecycle", "constant")
SELECTIONS = ("best", "last")


@dataclass(frozen=True)
class Recipe:
    """How the weights are fitted: every field can be overridden from the command line."""
    optimizer: str = "sgd"
    lr: float = 0.01                 # the peak learning rate of the new layers
    schedule: str = "cosine"         # per batch: cosine to 0, one-cycle (warm-up inside), or constant
    warmup: float = 0.0              # share of all steps spent warming up (linear; one-cycle's rise)
    momentum: float = 0.9            # SGD's momentum (AdamW: beta1); one-cycle cycles it down by 0.1
    weight_decay: float = 1e-4
    batch_size: int = 10             # the paper's
    backbone_lr_scale: float = 1.0   # the backbones' learning rate relative to the new layers'
    init_std: float = 0.01           # new layers N(0, std): the paper's 0.01
    epochs: int = 40
    bn_recalibrate: bool = False     # recompute BatchNorm statistics on the training set before validating
    clutter: float = 0.0             # share of training images given synthetic clutter (augment.py); 0 = none
    select: str = "best"             # best.pt: the best validation epoch, or the last (a validation too small to rank)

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


@dataclass(frozen=True)
class Profile:
    name: str
    input_size: tuple[int, int]      # W, H
    width: float
    recipe: Recipe
    cache_images: bool = False       # keep decoded, resized first frames in memory after first use
    collect_resolution: tuple[int, int] = (640, 480)   # what `reproduce` collects at for this profile
    why: str = ""
    study_epochs: int | None = None  # each training of `reproduce` (grid, scaling, views); None = the recipe's
    table_backbones: dict[str, str] = field(default_factory=dict)   # the paper's backbone -> the one `reproduce` trains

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
        d["collect_resolution"] = list(self.collect_resolution)
        return d


# The recipe that learns on a CPU from scratch (measured in docs/results.md): AdamW with a one-cycle
# schedule at batch 32, and new layers initialised N(0, 0.044) (He-like for the 1024-wide layers) so that
# the five-layer control module's gradients are not starved.
# Synthetic clutter on half the training images (augment.py) lifts unseen complex scenes from 24% to 44%
# Pre-rate(4.5) at no cost on simple ones (docs/results.md). At 30 epochs the schedule ended while the model
# was still learning: 120 epochs with AdamW's usual weight decay (0.05) reach 98.3% / 88.0% on held-out simple
# scenes and 91.7% on unseen complex ones, where 30 epochs at 1e-4 reached 88.0% / 62.0% and 43.7% (24 minutes
# of training on one core, docs/results.md "Longer training").
CPU_RECIPE = Recipe(optimizer="adamw", lr=2e-3, schedule="onecycle", warmup=0.3, momentum=0.95,
                    weight_decay=0.05, batch_size=32, init_std=0.044, epochs=120, clutter=0.5)
# `reproduce --profile cpu` trains its grid and the scaling study (eleven models) at half that, so that the whole
# of it fits 90 minutes on 2 cores (measured: 85 with the collection, docs/results.md).
# 60 epochs at 0.05: 92.0% / 71.7% simple, 64.0% complex.
CPU_STUDY_EPOCHS = 60

# Fine-tuning a trained model (Table II's last row): the profile's recipe at a twentieth of its learning rate,
# decaying from the first step. At the full one-cycle peak (2e-3) the cpu fine-tune wrecks the model it starts
# from (validation prediction loss 0.02 -> 145 by epoch 8); at 5e-4 it still loses what it knew.
# It keeps its last epoch: the complex scenes' validation split holds 10 demos a task (80/10/10 of 100), too few
# to rank epochs. Selecting on it kept epoch 1 of a 60-epoch fine-tune (86.7% on those 30 demos, 64.0% on the
# 300 held-out ones) where the last epoch scores 80.0% there (docs/results.md).
FINETUNE_LR_SCALE = 0.05


# From scratch the plain VGG16 never gets below the per-task mean joints at this profile: at lr 2e-3 it reaches
# that loss by epoch 6, sits there and diverges at the one-cycle peak; at 5e-4 or 2e-4, or without dropout, it
# sits there still. With BatchNorm after each convolution but read through the fully connected fc6/fc7 it sits
# there for 20 epochs, then learns slowly and unsteadily (25% by epoch 30, the task lost twice). With BatchNorm
# and read out as Inception V3's and Darknet53's features are (the last convolution globally average-pooled) it
# learns as they do (docs/results.md, "VGG16 from scratch"): `vgg16_bn`, the cpu profile's VGG16 row of Table III.
CPU_TABLE_BACKBONES = {"vgg16": "vgg16_bn"}


def finetune_overrides(recipe: Recipe) -> dict:
    """The recipe options a fine-tune run changes (passed as TrainConfig fields)."""
    return {"lr": recipe.lr * FINETUNE_LR_SCALE, "schedule": "cosine", "warmup": 0.0, "select": "last"}

PROFILES = {
    "paper": Profile("paper", (640, 480), 1.0, Recipe(), why="the paper's setting (a GPU)"),
    "cpu": Profile("cpu", (160, 120), 0.25, CPU_RECIPE, cache_images=True, collect_resolution=(160, 120),
                   why="one model in under 30 minutes, the whole grid in about 90, on 2 cores",
                   study_epochs=CPU_STUDY_EPOCHS, table_backbones=CPU_TABLE_BACKBONES),
    "smoke": Profile("smoke", (96, 80), 0.125, replace(CPU_RECIPE, batch_size=16, epochs=2), cache_images=True,
                     collect_resolution=(160, 120), why="seconds, for tests and the quickstart's grid",
                     table_backbones=CPU_TABLE_BACKBONES),
}
PROFILE_NAMES = tuple(PROFILES)


def get_profile(name: str) -> Profile:
    if name not in PROFILES:
        raise WorkbenchError(f"unknown profile {name!r} (choose from {', '.join(PROFILES)})")
    return PROFILES[name]
