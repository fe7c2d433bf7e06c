"""`workbench reproduce`: every training and evaluation that the paper's Tables I-III need, resumably.

    Table I   task-specific models 1-3 (own task), MSRnet without SSP, MSRnet         (simple scenes)
    Table II  MSRnet trained on simple scenes: tested on simple, on complex, and fine-tuned on complex
    Table III VGG16, Darknet53, Inception V3 without SSP, Inception V3 with SSP        (simple scenes)

VGG16 and Darknet53 are MSRnet without SSP on that backbone (Table III's Inception row without SSP
is Table I's MSRnet without SSP). A finished run (its `done.json`) and a written evaluation are not
repeated, so an interrupted reproduce run continues where it stopped.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

from analysis.evaluate import evaluate, write_results
from workbench.errors import WorkbenchError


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

COLLECT = {"smoke": {"simple": 4, "complex": 3, "resolution": (160, 120)},
           "cpu": {"simple": 100, "complex": 40, "resolution": (640, 480)},
           "paper": {"simple": 100, "complex": 40, "resolution": (640, 480)}}


def ensure_dataset(runs: Path, dataset: Path | None, profile: str, workers: int, progress: bool) -> Path:
    if dataset is not None:
        if not dataset.exists():
            raise WorkbenchError(f"{dataset}: no such file")
        return dataset
    from workbench.collect import CollectConfig, collect

    c = COLLECT[profile]
    path = runs / "cm.hdf5"
    collect(CollectConfig(counts=(("simple", c["simple"]), ("complex", c["complex"])), resolution=c["resolution"]),
            path, workers, progress=progress)
    return path


def reproduce(runs: Path, profile: str, dataset: Path | None = None, workers: int = 1, seed: int = 0,
              epochs: int | None = None, closed_loop: bool = False, progress: bool = True,
              pretrained: dict[str, Path] | None = None, log=print) -> dict:
    """Train and evaluate the grid into `runs/`; writes `runs/reproduce.json` (the tables' index).

    `pretrained` maps a backbone name to its ImageNet file, used by every run of that backbone that does
    not start from another run (the paper initialises from ImageNet)."""
    pretrained = pretrained or {}
    from workbench.train.trainer import TrainConfig, train

    runs.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    dataset = ensure_dataset(runs, dataset, profile, workers, progress)
    timings = {}
    for run in RUNS:
        out = runs / run.name
        done = out / "done.json"
        if done.exists():
            log(f"[reproduce] {run.name}: done already")
            continue
        log(f"[reproduce] training {run.name} ({run.variant}, {run.backbone}, scenes={run.scenes}"
            + (f", task={run.task}" if run.task else "") + ")")
        cfg = TrainConfig(dataset=str(dataset), out=str(out), variant=run.variant, backbone=run.backbone,
                          task=run.task, scenes=run.scenes, profile=profile, epochs=epochs, seed=seed,
                          init_from=str(runs / run.init_from / "best.pt") if run.init_from else None,
                          pretrained=None if run.init_from or run.backbone not in pretrained
                          else str(pretrained[run.backbone]),
                          resume=(out / "last.pt").exists())
        result = train(cfg, progress=progress)
        done.write_text(json.dumps({"wall_s": result["wall_s"], "best": result["best"]}))
    index: dict = {"profile": profile, "dataset": str(dataset), "tables": {}}
    for table, rows in ROWS.items():
        index["tables"][table] = {}
        for label, (run, scenes) in rows.items():
            out = runs / run / f"eval_test_{scenes}"
            if not (out / "results.json").exists():
                log(f"[reproduce] evaluating {run} on test/{scenes}")
                write_results(evaluate(runs / run / "best.pt", dataset, "test", scenes, closed_loop=closed_loop), out)
            index["tables"][table][label] = str((out / "results.json").relative_to(runs))
    for run in RUNS:
        timings[run.name] = json.loads((runs / run.name / "done.json").read_text())["wall_s"]
    index["train_wall_s"] = timings
    index["wall_s_this_call"] = time.perf_counter() - t0
    (runs / "reproduce.json").write_text(json.dumps(index, indent=1))
    return index
