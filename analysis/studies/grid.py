"""The paper's Tables I-III as a grid of runs: the eight trainings, each table's rows, the claims tested paired.

    Table I   task-specific models 1-3 (own task), MSRnet without SSP, MSRnet         (simple scenes)
    Table II  MSRnet trained on simple scenes: tested on simple, on complex, and fine-tuned on complex
    Table III VGG16, Darknet53, Inception V3 without SSP, Inception V3 with SSP        (simple scenes)

VGG16 and Darknet53 are MSRnet without SSP on that backbone (Table III's Inception row without SSP is Table I's
MSRnet without SSP); a profile may train another backbone in a row (`Profile.table_backbones`).
"""
from __future__ import annotations

from dataclasses import dataclass

# Training time per demo and epoch relative to MSRnet on Inception V3, measured on the cpu grid (docs/throughput.md,
# "The grid's trainings by backbone"): side by side, the costliest runs start first.
BACKBONE_COST = {"inception_v3": 1.0, "darknet53": 1.9, "vgg16": 3.4, "vgg16_bn": 3.4}
VARIANT_COST = {"msrnet": 1.0, "msrnet-nossp": 1.15, "task-specific": 0.7}


@dataclass(frozen=True)
class Run:
    name: str
    variant: str = "msrnet"
    backbone: str = "inception_v3"
    task: str | None = None
    scenes: str = "simple"
    init_from: str | None = None       # another run's name


RUNS = (
    Run("task_specific_pour", "task-specific", task="pour"),
    Run("task_specific_take_spoon", "task-specific", task="take_spoon"),
    Run("task_specific_stir", "task-specific", task="stir"),
    Run("msrnet_nossp", "msrnet-nossp"),
    Run("msrnet"),
    Run("msrnet_finetune_complex", scenes="complex", init_from="msrnet"),
    Run("vgg16", "msrnet-nossp", backbone="vgg16"),
    Run("darknet53", "msrnet-nossp", backbone="darknet53"),
)

# table -> row label (the paper's) -> (run, test scenes)
ROWS = {
    "table_1": {"task-specific model 1": ("task_specific_pour", "simple"),
                "task-specific model 2": ("task_specific_take_spoon", "simple"),
                "task-specific model 3": ("task_specific_stir", "simple"),
                "MSRnet without SSP": ("msrnet_nossp", "simple"),
                "MSRnet": ("msrnet", "simple")},
    "table_2": {"Simple scenes": ("msrnet", "simple"),
                "Complex scenes": ("msrnet", "complex"),
                "Complex scenes + fine-tune": ("msrnet_finetune_complex", "complex")},
    "table_3": {"Vgg16": ("vgg16", "simple"),
                "Darknet53": ("darknet53", "simple"),
                "InceptionV3": ("msrnet_nossp", "simple"),
                "InceptionV3 + SSP": ("msrnet", "simple")},
}

TASK_SPECIFIC = ("task_specific_pour", "task_specific_take_spoon", "task_specific_stir")

# the paper's claims, tested paired on the held-out set: (label A, runs A, label B, runs B, test scenes)
CLAIMS = (
    ("MSRnet", ("msrnet",), "without SSP", ("msrnet_nossp",), "simple"),
    ("multi-task MSRnet", ("msrnet",), "task-specific 1-3", TASK_SPECIFIC, "simple"),
    ("InceptionV3", ("msrnet_nossp",), "Vgg16", ("vgg16",), "simple"),
    ("InceptionV3", ("msrnet_nossp",), "Darknet53", ("darknet53",), "simple"),
    ("complex + fine-tune", ("msrnet_finetune_complex",), "complex", ("msrnet",), "complex"),
    ("MSRnet", ("msrnet",), "per-task-mean floor", ("floor",), "simple"),
)


def training_cost(run: Run, backbone: str, demos_per_task: int) -> float:
    """A run's estimated training time (relative), on `backbone` (the paper's or the profile's substitute)."""
    demos = demos_per_task * (1 if run.task else 3)
    return demos * BACKBONE_COST.get(backbone, 1.0) * VARIANT_COST.get(run.variant, 1.0)
