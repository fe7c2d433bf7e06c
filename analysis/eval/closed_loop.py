"""Closed-loop scoring: rebuild each test scene in PyBullet and let position control reach the prediction.

FK says where the predicted joints put the TCP in an ideal arm; physics says where the arm actually
gets with its effort limits, gravity, a held cup, and contacts with the table or objects on it. The
arm comes onto the predicted joints the way the scene's expert came onto its label (`Task.approach`:
above the goal, then straight down), so the labels themselves meet every criterion: the ceiling.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from workbench.analysis.eval.scoring import aggregate, assemble, check_radii, scored_rows
from workbench.arm import PlanarIK, load_arm
from workbench.errors import WorkbenchError
from workbench.expert import perform
from workbench.recorders.hdf5 import open_dataset
from workbench.scenes.catalogue import load_catalogue
from workbench.tasks import TASKS
from workbench.tasks.base import SceneSpec
from workbench.train.data import select_demos
from workbench.world import World

RESOLUTION = (64, 48)       # nothing is rendered; the world only needs a camera to exist
VARIANT = "labels (closed loop)"


def drive_to(dataset: Path, demos: list[str], joints: np.ndarray,
             tasks: list[str | None] | None = None) -> tuple[np.ndarray, list[dict]]:
    """Each demo's scene driven from its first state onto `joints[i]` and on to the end of the task:
    ((N, 3) TCP positions physics reached at the goal, each episode's physical outcome as a record).

    The plan is task `tasks[i]`'s (the model's predicted task: a wrong task inferred is a task not done), or
    the scene's own where it is None; the outcome is always judged by the scene's task."""
    world = World(load_catalogue(), RESOLUTION)
    ik = PlanarIK(load_arm())
    reached, outcomes = [], []
    try:
        with open_dataset(dataset) as f:
            for i, (demo, q) in enumerate(zip(demos, joints)):
                g = f["data"][demo]
                spec = SceneSpec.from_meta(json.loads(g.attrs["ep_meta"]))
                task = (tasks[i] if tasks is not None else None) or spec.task
                plan = TASKS[task].approach(np.asarray(q, dtype=float), ik, spec, world.cat, whole=True)
                tcp, outcome = perform(world, spec, np.asarray(g["states"][0][:6], dtype=float), plan)
                reached.append(tcp)
                outcomes.append(outcome.meta() | {"executed": task})
    finally:
        world.close()
    return np.array(reached).reshape(len(reached), 3), outcomes


def _closed_loop_first(row: dict) -> dict:
    """A scored row whose own TCP, distance and success are the closed-loop ones; the FK ones under "fk"."""
    cl = row["closed_loop"]
    fk = {"tcp_xyz": row["pred_tcp_xyz"], "distance_xy": row["distance_xy"], "success": row["success"]}
    return row | {"pred_tcp_xyz": cl["tcp_xyz"], "distance_xy": cl["distance_xy"], "success": cl["success"], "fk": fk}


def label_ceiling(dataset: Path, split: str = "test", scenes: str = "all", radii: list[float] | None = None) -> dict:
    """The labels driven in closed loop, as results (README: Results): the ceiling row of every table.

    Success is the closed-loop one (what no model can beat through physics); the labels' FK score,
    1.0 by construction, is kept under "fk". Like the floor, it is told the task: pred_task is None."""
    radii = check_radii(radii)
    dataset = Path(dataset)
    samples = select_demos(dataset, split, scenes)
    if not samples:
        raise WorkbenchError(f"{dataset}: no {split} demos for scenes={scenes}")
    with open_dataset(dataset) as f:
        labels = np.array([f["data"][s.demo]["goal_joints"][()] for s in samples], dtype=np.float64)
    reached, outcomes = drive_to(dataset, [s.demo for s in samples], labels)
    rows = [_closed_loop_first(r) for r in scored_rows(samples, labels, [None] * len(samples), radii, reached,
                                                       outcomes)]
    result = assemble(rows, dataset, split, scenes, radii, {"variant": VARIANT, "backbone": None, "task": None}, None)
    _add_fk_rates(result, rows, radii)
    return result


def _add_fk_rates(result: dict, rows: list[dict], radii: list[float]) -> None:
    """FK's Pre-rate beside the closed-loop one, overall and per task: it shows the gap is physics'."""
    fk = [r | {"success": r["fk"]["success"]} for r in rows]
    result["overall"]["fk"] = aggregate(fk, radii)["pre_rate"]
    for t, agg in result["per_task"].items():
        agg["fk"] = aggregate([r for r in fk if r["task"] == t], radii)["pre_rate"]
