"""The floor every table row is checked against: the per-task-mean predictor.

It is told the true task and predicts that task's mean goal joints over the training split. A model that
does not beat it has learnt *which* task to do but not *where*: the rate it scores comes from the table
region alone, not from seeing the cup.
"""
from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from workbench.analysis.eval.scoring import assemble, check_radii, scored_rows
from workbench.errors import WorkbenchError
from workbench.recorders.meta import dataset_fingerprint
from workbench.tasks import TASKS
from workbench.train.data import first_slots, select_demos

VARIANT = "per-task mean"


def task_means(dataset: Path, scenes: str, demos_per_task: int | None = None) -> dict[str, np.ndarray]:
    """Mean goal joints (rad) of each task over `mask/train` of `scenes` (its first slots, as a model saw them)."""
    samples = select_demos(dataset, "train", scenes)
    if demos_per_task is not None:
        samples = first_slots(samples, demos_per_task)
    out: dict[str, list[np.ndarray]] = {}
    with h5py.File(dataset, "r") as f:
        for s in samples:
            out.setdefault(s.task, []).append(np.asarray(f["data"][s.demo]["goal_joints"][()], dtype=np.float64))
    return {t: np.mean(v, axis=0) for t, v in out.items()}


def per_task_mean_results(train_dataset: Path, train_scenes: str, dataset: Path, split: str, scenes: str,
                          radii: list[float] | None = None, task: str | None = None,
                          demos_per_task: int | None = None, closed_loop: bool = False) -> dict:
    """Results (README: Results) of the per-task-mean predictor on a test set; pred_task is None (it is told).
    `closed_loop`: each mean also performed in physics, onto the end of the task (its physical outcome)."""
    radii = check_radii(radii)
    means = task_means(Path(train_dataset), train_scenes, demos_per_task)
    samples = select_demos(Path(dataset), split, scenes, task)
    if not samples:
        raise WorkbenchError(f"{dataset}: no {split} demos for scenes={scenes}")
    missing = [t for t in TASKS.ordered({s.task for s in samples}) if t not in means]
    if missing:
        raise WorkbenchError(f"{train_dataset}: no training demos of {', '.join(missing)} in scenes={train_scenes}")
    q = np.stack([means[s.task] for s in samples])
    reached = outcomes = None
    if closed_loop:
        from workbench.analysis.eval.closed_loop import drive_to

        reached, outcomes = drive_to(Path(dataset), [s.demo for s in samples], q)
    rows = scored_rows(samples, q, [None] * len(samples), radii, reached, outcomes)
    model = {"variant": VARIANT, "backbone": None, "task": task,
             "trained_on": {"path": str(train_dataset), "fingerprint": dataset_fingerprint(Path(train_dataset)),
                            "scenes": train_scenes, "demos_per_task": demos_per_task}}
    return assemble(rows, Path(dataset), split, scenes, radii, model, None)
