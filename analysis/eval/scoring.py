"""A prediction's rows and aggregates, the paper's way: each demo's predicted joints through FK to the TCP, scored by
its task's criterion at every radius (workbench/metrics.py, as the trainer's validation scores), and the rates with
their intervals over all demos and per task; `evaluate` and the closed loop build their results from here."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from workbench.analysis.eval.results import RESULTS_FORMAT, RESULTS_VERSION
from workbench.cameras import DEFAULT_CAMERAS, camera_records
from workbench.errors import WorkbenchError
from workbench.metrics import pre_hits, rea_hits, score_joints, score_tcp
from workbench.rates import rate
from workbench.recorders.meta import DatasetMeta, dataset_fingerprint
from workbench.tasks import PAPER_RADII_CM, TASKS, radius_key
from workbench.train.data import Sample


def aggregate(rows: list[dict], radii: list[float]) -> dict:
    """n, Pre-rate at each radius and Rea-rate (None for a model that names no task), each with its interval."""
    rea = rea_hits([x["pred_task"] for x in rows], [x["task"] for x in rows])
    return {"n": len(rows), "pre_rate": {radius_key(r): rate(pre_hits((x["success"] for x in rows), radius_key(r)))
                                         for r in radii},
            "rea_rate": None if rea is None else rate(rea)}


def scored_rows(samples: list[Sample], q: np.ndarray, pred_tasks: list[str | None], radii: list[float],
                reached: np.ndarray | None = None, outcomes: list[dict] | None = None) -> list[dict]:
    """One results row per sample: predicted joints (rad) through FK, scored by the task's criterion
    (workbench/metrics.py, as the trainer's validation scores)."""
    rows = []
    for i, (s, x) in enumerate(zip(samples, score_joints(samples, q, radii))):
        row = {"demo": s.demo, "task": s.task, "scene": s.scene, "target_xyz": list(s.target_xyz),
               "height_ref": s.height_ref, "pred_joints": [float(v) for v in q[i]], "pred_tcp_xyz": x.tcp.tolist(),
               "distance_xy": x.distance_xy, "pred_task": pred_tasks[i], "success": x.success}
        if reached is not None:
            cl = score_tcp(s, reached[i], radii)
            row["closed_loop"] = {"tcp_xyz": reached[i].tolist(), "distance_xy": cl.distance_xy, "success": cl.success}
            if outcomes is not None:
                row["closed_loop"]["outcome"] = outcomes[i]
        rows.append(row)
    return rows


def assemble(rows: list[dict], dataset: Path, split: str, scenes: str, radii: list[float], model: dict,
             checkpoint: str | None) -> dict:
    """The results dict (README: Results) with its aggregates, and the test set's provenance."""
    env = DatasetMeta.read(dataset).env_kwargs
    records = camera_records(env)
    seen = [c for c in (model.get("cameras") or DEFAULT_CAMERAS) if c in records]     # the views the model used
    result = {"format": RESULTS_FORMAT, "version": RESULTS_VERSION, "checkpoint": checkpoint,
              "dataset": str(dataset), "dataset_fingerprint": dataset_fingerprint(dataset), "split": split,
              "scenes": scenes, "radii_cm": radii, "model": model, "camera": env["camera"],
              "cameras": [records[c] for c in seen], "samples": rows,
              "overall": aggregate(rows, radii),
              "per_task": {t: aggregate([r for r in rows if r["task"] == t], radii)
                           for t in TASKS if any(r["task"] == t for r in rows)}}
    if rows and all("closed_loop" in r for r in rows):
        cl = [r | {"success": r["closed_loop"]["success"]} for r in rows]
        result["overall"]["closed_loop"] = aggregate(cl, radii)["pre_rate"]
        for t in result["per_task"]:
            result["per_task"][t]["closed_loop"] = aggregate([r for r in cl if r["task"] == t], radii)["pre_rate"]
    if rows and all("outcome" in r.get("closed_loop", {}) for r in rows):
        result["overall"]["task_done"] = task_done(rows)
        for t in result["per_task"]:
            result["per_task"][t]["task_done"] = task_done([r for r in rows if r["task"] == t])
    return result


def task_done(rows: list[dict]) -> dict:
    """The physical success rate of closed-loop rows ("task done (physics)"), over the rows the physics judged."""
    judged = [r["closed_loop"]["outcome"]["success"] for r in rows
              if r["closed_loop"]["outcome"].get("success") is not None]
    return rate(judged)


def check_radii(radii: list[float] | None) -> list[float]:
    radii = list(radii or PAPER_RADII_CM)
    if any(not math.isfinite(r) or r <= 0 for r in radii):
        raise WorkbenchError("--radii must be finite positive numbers (centimetres)")
    return radii
