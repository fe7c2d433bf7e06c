"""`workbench evaluate`: predictions on a split, scored through differentiable FK, written as results.json.

Predicted joint angles go through the arm's batched pytorch-kinematics chain to the `tcp`; the
paper's criteria decide success at each radius; with --closed-loop PyBullet also drives the arm to the
predicted joints from the stored first state and the TCP that physics reached is scored beside it.
"""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import DataLoader

from workbench.analysis.criteria import DEFAULT_RADII_CM, score
from workbench.analysis.rates import rate
from workbench.arm import load_arm, tcp_positions
from workbench.cameras import camera_records
from workbench.device import fast_layout, pick_device
from workbench.errors import WorkbenchError
from workbench.jsonio import write_json
from workbench.models.msrnet import ModelConfig, MSRnet
from workbench.recorders.hdf5 import open_dataset
from workbench.train.checkpoint import load_checkpoint
from workbench.train.data import CMDataset, require_views, select_demos
from workbench.train.loss import denormalise
from workbench.train.predict import predict
from workbench.train.trainer import TASKS, data_resolution, dataset_fingerprint

RESULTS_FORMAT = "workbench-results"
RESULTS_VERSION = 1


def model_from_checkpoint(ck: dict, path: Path) -> MSRnet:
    """Rebuild the model, refusing a checkpoint made for another arm or another task set."""
    mcfg = ModelConfig.from_dict(ck["config"]["model"])
    arm = load_arm()
    if tuple(mcfg.joints) != arm.names or not np.allclose(mcfg.joint_low, arm.lower) \
            or not np.allclose(mcfg.joint_high, arm.upper):
        raise WorkbenchError(f"{path}: made for another arm (joints {list(mcfg.joints)})")
    if tuple(mcfg.tasks) != TASKS:
        raise WorkbenchError(f"{path}: made for another task set ({list(mcfg.tasks)})")
    model = MSRnet(mcfg)
    try:
        model.load_state_dict(ck["model"], strict=True)
    except RuntimeError:
        raise WorkbenchError(f"{path}: its weights do not fit its own config") from None
    return fast_layout(model).eval()


def aggregate(rows: list[dict], radii: list[float]) -> dict:
    out = {"n": len(rows), "pre_rate": {f"{r:g}": rate(x["success"][f"{r:g}"] for x in rows) for r in radii}}
    with_task = [x for x in rows if x["pred_task"] is not None]
    out["rea_rate"] = rate(x["pred_task"] == x["task"] for x in with_task) if with_task and len(with_task) == len(rows) else None
    return out


def scored_rows(samples, q: np.ndarray, pred_tasks: list[str | None], radii: list[float],
                reached: np.ndarray | None = None) -> list[dict]:
    """One results row per sample: predicted joints (rad) through FK, scored by the task's criterion."""
    tcp = tcp_positions(torch.as_tensor(q, dtype=torch.float64)).numpy()
    rows = []
    for i, s in enumerate(samples):
        dist, ok = score(s.task, tcp[i], s.target_xyz, s.height_ref, radii)
        row = {"demo": s.demo, "task": s.task, "scene": s.scene, "target_xyz": list(s.target_xyz),
               "height_ref": s.height_ref, "pred_joints": [float(v) for v in q[i]], "pred_tcp_xyz": tcp[i].tolist(),
               "distance_xy": dist, "pred_task": pred_tasks[i], "success": ok}
        if reached is not None:
            dist, ok = score(s.task, reached[i], s.target_xyz, s.height_ref, radii)
            row["closed_loop"] = {"tcp_xyz": reached[i].tolist(), "distance_xy": dist, "success": ok}
        rows.append(row)
    return rows


def assemble(rows: list[dict], dataset: Path, split: str, scenes: str, radii: list[float], model: dict,
             checkpoint: str | None) -> dict:
    """The results dict (README: Results) with its aggregates, and the test set's provenance."""
    with open_dataset(dataset) as f:
        env = json.loads(f["data"].attrs["env_args"])["env_kwargs"]
    records = camera_records(env)
    seen = [c for c in (model.get("cameras") or ["agentview"]) if c in records]     # the views the model used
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
    return result


def check_radii(radii: list[float] | None) -> list[float]:
    radii = list(radii or DEFAULT_RADII_CM)
    if any(not math.isfinite(r) or r <= 0 for r in radii):
        raise WorkbenchError("--radii must be finite positive numbers (centimetres)")
    return radii


def evaluate(checkpoint: Path, dataset: Path | None = None, split: str = "test", scenes: str = "all",
             radii: list[float] | None = None, closed_loop: bool = False, device: str = "auto") -> dict:
    radii = check_radii(radii)
    ck = load_checkpoint(checkpoint)
    model = model_from_checkpoint(ck, checkpoint)
    dataset = Path(dataset or ck["dataset"]["path"])
    own_task = model.cfg.task if model.cfg.variant == "task-specific" else None
    require_views(dataset, model.cfg.cameras, model.cfg.depth)
    samples = select_demos(dataset, split, scenes, own_task)
    if not samples:
        raise WorkbenchError(f"{dataset}: no {split} demos for scenes={scenes}" + (f" task={own_task}" if own_task else ""))
    dev = pick_device(device)
    model.to(dev)
    ds = CMDataset(dataset, samples, TASKS, tuple(model.cfg.input_size), cameras=tuple(model.cfg.cameras),
                   depth=model.cfg.depth)
    torch.manual_seed(0)
    pred = predict(model, DataLoader(ds, batch_size=16, shuffle=False), dev)
    q = denormalise(torch.from_numpy(pred["joints"]).double()).numpy()
    reached = None
    if closed_loop:
        from workbench.analysis.closed_loop import drive_to

        reached = drive_to(dataset, [s.demo for s in samples], q)
    pred_tasks = ([TASKS[int(i)] for i in pred["logits"].argmax(axis=1)] if pred["logits"] is not None
                  else [None] * len(samples))
    rows = scored_rows(samples, q, pred_tasks, radii, reached)
    info = {"variant": model.cfg.variant, "backbone": model.cfg.backbone, "task": model.cfg.task,
            "input_size": list(model.cfg.input_size), "width": model.cfg.width,
            "cameras": list(model.cfg.cameras), "depth": model.cfg.depth,
            "trained_on": ck["dataset"], "recipe": ck["config"].get("recipe"), "epoch": ck["epoch"]}
    result = assemble(rows, dataset, split, scenes, radii, info, str(checkpoint))
    trained_at, tested_at = ck["config"].get("train", {}).get("data_resolution"), data_resolution(dataset)
    if trained_at and tested_at and list(trained_at) != list(tested_at):
        result["notes"] = [f"trained on frames of {trained_at[0]}x{trained_at[1]}, tested on {tested_at[0]}x"
                           f"{tested_at[1]}: both resized to the model's {info['input_size'][0]}x{info['input_size'][1]}"]
    return result


PROVENANCE = ("checkpoint", "dataset_fingerprint", "split", "scenes", "radii_cm")


def check_overwrite(path: Path, result: dict, overwrite: bool) -> None:
    """Never replace, unasked, a results file that another checkpoint, test set or set of radii made (a
    reproduce run's tables read it)."""
    if overwrite or not path.exists():
        return
    try:
        old = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise WorkbenchError(f"{path}: exists and is not JSON; pass --overwrite or another --out") from None
    diff = [k for k in PROVENANCE if old.get(k) != result.get(k)] if isinstance(old, dict) else ["format"]
    if diff:
        raise WorkbenchError(f"{path}: holds results of another {diff[0].replace('_', ' ')} "
                             f"({old.get(diff[0]) if isinstance(old, dict) else '?'}); pass --overwrite or another --out")


def write_results(result: dict, out: Path) -> tuple[Path, Path]:
    """results.json (atomically) and a per-sample CSV beside it."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / "results.json"
    write_json(path, result)
    csv_path = out / "samples.csv"
    radii = [f"{r:g}" for r in result["radii_cm"]]
    with open(csv_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["demo", "task", "scene", "pred_task", "target_x", "target_y", "target_z", "pred_x", "pred_y",
                    "pred_z", "distance_xy", *[f"success_{r}" for r in radii],
                    *([f"closed_loop_success_{r}" for r in radii] if "closed_loop" in result["overall"] else [])])
        for s in result["samples"]:
            row = [s["demo"], s["task"], s["scene"], s["pred_task"] or "", *s["target_xyz"], *s["pred_tcp_xyz"],
                   s["distance_xy"], *[int(s["success"][r]) for r in radii]]
            if "closed_loop" in s:
                row += [int(s["closed_loop"]["success"][r]) for r in radii]
            w.writerow(row)
    return path, csv_path


def load_results(path: Path) -> dict:
    try:
        d = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise WorkbenchError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise WorkbenchError(f"{path}: is a folder; give its results.json") from None
    except PermissionError:
        raise WorkbenchError(f"{path}: not readable") from None
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise WorkbenchError(f"{path}: not JSON (corrupt?)") from None
    if not isinstance(d, dict) or d.get("format") != RESULTS_FORMAT or d.get("version") != RESULTS_VERSION:
        raise WorkbenchError(f"{path}: not workbench results (format {d.get('format') if isinstance(d, dict) else None!r})")
    missing = _missing_keys(d)
    if missing:
        raise WorkbenchError(f"{path}: lacks {missing} (hand-edited or truncated?)")
    return d


SAMPLE_KEYS = ("demo", "task", "scene", "target_xyz", "pred_tcp_xyz", "distance_xy", "success")


def _missing_keys(d: dict) -> str | None:
    """The first key a reader needs that a results dict lacks, as a path ("overall.pre_rate"), or None."""
    for key in ("samples", "overall", "radii_cm", "dataset", "split", "scenes", "model"):
        if key not in d:
            return key
    if not isinstance(d["samples"], list) or not isinstance(d["overall"], dict):
        return "samples/overall of the right types"
    for key in ("n", "pre_rate", "rea_rate"):
        if key not in d["overall"]:
            return f"overall.{key}"
    radii = [f"{r:g}" for r in d["radii_cm"]] if isinstance(d["radii_cm"], list) else []
    for r in radii:
        if r not in d["overall"]["pre_rate"]:
            return f"overall.pre_rate.{r}"
    for i, smp in enumerate(d["samples"]):
        gone = [k for k in SAMPLE_KEYS if not isinstance(smp, dict) or k not in smp]
        if gone:
            return f"samples[{i}].{gone[0]}"
    return None


def summary_table(result: dict) -> str:
    radii = [f"{r:g}" for r in result["radii_cm"]]
    head = f"{'':12}{'n':>4}" + "".join(f"  {'Pre-rate(' + r + ') %':>22}" for r in radii) + f"  {'Rea-rate %':>22}"
    lines = [head]

    def fmt(x):
        return "-" if x is None else f"{100 * x['rate']:.1f} [{100 * x['ci95'][0]:.1f}, {100 * x['ci95'][1]:.1f}]"

    for name, agg in [("overall", result["overall"]), *result["per_task"].items()]:
        lines.append(f"{name:12}{agg['n']:>4}" + "".join(f"  {fmt(agg['pre_rate'][r]):>22}" for r in radii)
                     + f"  {fmt(agg['rea_rate']):>22}")
        if "closed_loop" in agg:
            lines.append(f"{'  physics':12}{agg['n']:>4}" + "".join(f"  {fmt(agg['closed_loop'][r]):>22}" for r in radii))
    return "\n".join(lines)
