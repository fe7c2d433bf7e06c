"""`workbench evaluate`: predictions on a split, scored through differentiable FK, written as results.json.

Predicted joint angles go through the arm's batched pytorch-kinematics chain to the `tcp`; the
paper's criteria decide success at each radius; with --closed-loop PyBullet also drives the arm to the
predicted joints from the stored first state and the TCP that physics reached is scored beside it.

A rate is only held-out when the model never saw the demos: a checkpoint records the demos it was trained
and selected on (`seen`), and scoring any of them is refused unless asked for, then labelled. Everything that
could fail (the checkpoint, the output folder) is checked before the work, so a closed-loop run is never lost.
"""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import cast

import numpy as np
import torch
from torch.utils.data import DataLoader

from workbench.analysis.rates import rate
from workbench.arm import load_arm
from workbench.cameras import DEFAULT_CAMERAS, camera_records
from workbench.device import fast_layout, pick_device
from workbench.errors import WorkbenchError, first_line
from workbench.jsonio import write_json
from workbench.metrics import pre_hits, rea_hits, score_joints, score_tcp
from workbench.models.bc import is_bc_config
from workbench.models.msrnet import ModelConfig, MSRnet
from workbench.paths import require_writable
from workbench.recorders.meta import DatasetMeta, collection_seed, data_resolution, dataset_fingerprint
from workbench.tasks import PAPER_RADII_CM, TASKS, radius_key
from workbench.train.checkpoint import SEEN, load_checkpoint
from workbench.train.data import CMDataset, Sample, require_views, select_demos
from workbench.train.loss import denormalise
from workbench.train.precision import resolve_precision
from workbench.train.predict import predict

RESULTS_FORMAT = "workbench-results"
RESULTS_VERSION = 1
SEEN_SPLITS = ("train", "valid")     # named as what the model learnt from or was selected on: labelled, never refused
INPUT_SIDE = (16, 4096)              # pixels, as `collect --resolution` bounds a frame


def model_from_checkpoint(ck: dict, path: Path) -> MSRnet:
    """Rebuild the model, refusing a checkpoint made for another arm or another task set, one whose weights are
    not finite, or one whose config was edited so that the model cannot take (or was not trained at) its input."""
    if is_bc_config(ck["config"].get("model", {})):
        raise WorkbenchError(f"{path}: a behaviour-cloning policy ({ck['config']['model'].get('variant')}) predicts no "
                             f"goal to score; roll it out: workbench rollout --policy bc --checkpoint {path}")
    check_input_size(ck, path)
    mcfg = ModelConfig.from_dict(ck["config"]["model"])
    check_arm_and_tasks(mcfg, path)
    check_finite_weights(ck["model"], path)
    try:
        model = MSRnet(mcfg)
    except (TypeError, ValueError) as exc:
        raise WorkbenchError(f"{path}: its config does not build a model ({first_line(exc)}); edited?") from None
    try:
        model.load_state_dict(ck["model"], strict=True)
    except RuntimeError:
        raise WorkbenchError(f"{path}: its weights do not fit its own config") from None
    model = cast(MSRnet, fast_layout(model)).eval()
    dry_run(model, path)
    return model


def check_arm_and_tasks(mcfg, path: Path) -> None:
    """A model's config (MSRnet's or a BC policy's) made for this arm, limits and all, and this task set."""
    arm = load_arm()
    if tuple(mcfg.joints) != arm.names or not np.allclose(mcfg.joint_low, arm.lower) \
            or not np.allclose(mcfg.joint_high, arm.upper):
        raise WorkbenchError(f"{path}: made for another arm (joints {list(mcfg.joints)})")
    unknown = [t for t in mcfg.tasks if t not in TASKS]
    if not mcfg.tasks or unknown:
        raise WorkbenchError(f"{path}: made for another task set ({list(mcfg.tasks)}): {unknown[0] if unknown else '(none)'!r} "
                             f"is no registered task (registered: {', '.join(TASKS)}; install the package that provides it)")


def check_input_size(ck: dict, path: Path) -> None:
    """The input size is in the config only, not in the weights (the backbones pool any size): an edited one would
    score resized frames the model never saw. It must be a width and height, and the one its profile trained at."""
    size = ck["config"]["model"].get("input_size")
    lo, hi = INPUT_SIDE
    if not (isinstance(size, (list, tuple)) and len(size) == 2
            and all(isinstance(v, int) and not isinstance(v, bool) and lo <= v <= hi for v in size)):
        raise WorkbenchError(f"{path}: its config input_size {size!r} is not a width and height of {lo} to {hi} pixels "
                             "(edited?)")
    profile = ck["config"].get("profile")
    trained = profile.get("input_size") if isinstance(profile, dict) else None
    if trained is not None and list(trained) != list(size):
        raise WorkbenchError(f"{path}: its config input_size {list(size)} is not the {list(trained)} its profile "
                             f"{profile.get('name', '?')!r} trained at (edited?); the model would see frames it never saw")


def check_finite_weights(state: dict, path: Path) -> None:
    """A diverged or damaged model predicts NaN for every demo: refused before the work, naming a tensor."""
    bad = [k for k, v in state.items() if torch.is_tensor(v) and v.is_floating_point() and not bool(torch.isfinite(v).all())]
    if bad:
        more = f" and {len(bad) - 1} more" if len(bad) > 1 else ""
        raise WorkbenchError(f"{path}: its weights hold NaN or infinity ({bad[0]}{more}); the training diverged or "
                             "the file was damaged: retrain, or evaluate another checkpoint")


def dry_run(model: MSRnet, path: Path) -> None:
    """One blank input through the model: a config whose input the backbone cannot take fails here, in one line,
    not in the middle of the evaluation."""
    cfg = model.cfg
    w, h = cfg.input_size
    shape = (1, cfg.in_channels, h, w) if cfg.views == 1 else (1, cfg.views, cfg.in_channels, h, w)
    try:
        with torch.no_grad():
            model(torch.zeros(shape))
    except RuntimeError:
        raise WorkbenchError(f"{path}: its {cfg.backbone} cannot take its config input_size {w}x{h} (edited?)") from None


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


def trained_precision(ck: dict) -> str:
    """The precision a checkpoint trained at; runs from before precisions were recorded trained at fp32."""
    return ck["config"].get("train", {}).get("precision") or "fp32"


def eval_precision(given: str | None, ck: dict, dev: torch.device) -> tuple[str, str | None]:
    """(the precision to predict at, a note where it is not the one asked for): `given` (already resolved), else
    the checkpoint's own, falling back to fp32 where `dev` cannot run it."""
    if given is not None:
        return given, None
    trained = trained_precision(ck)
    try:
        return resolve_precision(trained, dev), None
    except WorkbenchError:
        return "fp32", f"trained at {trained}, which {dev.type} cannot run: predicted at fp32"


def check_radii(radii: list[float] | None) -> list[float]:
    radii = list(radii or PAPER_RADII_CM)
    if any(not math.isfinite(r) or r <= 0 for r in radii):
        raise WorkbenchError("--radii must be finite positive numbers (centimetres)")
    return radii


def evaluate(checkpoint: Path, dataset: Path | None = None, split: str = "test", scenes: str = "all",
             radii: list[float] | None = None, closed_loop: bool = False, device: str = "auto",
             allow_seen: bool = False, out: Path | None = None, overwrite: bool = False,
             precision: str | None = None) -> dict:
    """The results dict of `checkpoint` on a split of `dataset` (default: the one it names).

    Before any prediction: `out` (where the caller will write) is checked, and demos the checkpoint was trained or
    selected on are refused unless `allow_seen` (or the split is named train/valid); scored, they are labelled.
    `precision` (default: the one the checkpoint trained at, fp32 where this device cannot run that) is the
    forward's arithmetic; the weights are fp32 whatever trained them."""
    radii = check_radii(radii)
    dev = pick_device(device)
    if precision is not None:
        precision = resolve_precision(precision, dev)     # a bad value is one line before the checkpoint is read
    ck = load_checkpoint(checkpoint)
    precision, precision_note = eval_precision(precision, ck, dev)
    model = model_from_checkpoint(ck, checkpoint)
    dataset = Path(dataset or ck["dataset"]["path"])
    if out is not None:
        check_out(Path(out), provenance(checkpoint, dataset, split, scenes, radii), overwrite)
    own_task = model.cfg.own_task
    require_views(dataset, model.cfg.cameras, model.cfg.depth)
    samples = [s for s in select_demos(dataset, split, scenes, own_task) if s.task in model.cfg.tasks]
    if not samples:
        raise WorkbenchError(f"{dataset}: no {split} demos for scenes={scenes} of the model's tasks "
                             f"({', '.join([own_task] if own_task else model.cfg.tasks)})")
    seen = seen_flags(ck, samples)
    if not allow_seen and split not in SEEN_SPLITS:
        refuse_seen(seen, ck, checkpoint, dataset)
    model.to(dev)
    w, h = model.cfg.input_size
    ds = CMDataset(dataset, samples, model.cfg.tasks, (w, h), cameras=tuple(model.cfg.cameras),
                   depth=model.cfg.depth)
    torch.manual_seed(0)
    pred = predict(model, DataLoader(ds, batch_size=16, shuffle=False), dev, precision)
    q = denormalise(torch.from_numpy(pred["joints"]).double()).numpy()
    check_finite_predictions(q, samples, checkpoint)
    pred_tasks: list[str | None] = ([model.cfg.tasks[int(i)] for i in pred["logits"].argmax(axis=1)] if pred["logits"] is not None
                                    else [None] * len(samples))
    reached = outcomes = None
    if closed_loop:
        from workbench.analysis.closed_loop import drive_to

        reached, outcomes = drive_to(dataset, [s.demo for s in samples], q, pred_tasks)
    rows = scored_rows(samples, q, pred_tasks, radii, reached, outcomes)
    info = {"variant": model.cfg.variant, "backbone": model.cfg.backbone, "task": model.cfg.task,
            "input_size": list(model.cfg.input_size), "width": model.cfg.width,
            "cameras": list(model.cfg.cameras), "depth": model.cfg.depth,
            "trained_on": ck["dataset"], "recipe": ck["config"].get("recipe"), "epoch": ck["epoch"],
            "precision": precision, "trained_precision": trained_precision(ck)}
    result = assemble(rows, dataset, split, scenes, radii, info, str(checkpoint))
    notes = label_seen(result, seen) + ([precision_note] if precision_note else [])
    trained_at, tested_at = ck["config"].get("train", {}).get("data_resolution"), data_resolution(dataset)
    if trained_at and tested_at and list(trained_at) != list(tested_at):
        notes.append(f"trained on frames of {trained_at[0]}x{trained_at[1]}, tested on {tested_at[0]}x"
                     f"{tested_at[1]}: both resized to the model's {info['input_size'][0]}x{info['input_size'][1]}")
    if notes:
        result["notes"] = notes
    return result


# --- what the model saw in training ------------------------------------------------------------------------------
def seen_flags(ck: dict, samples: list[Sample]) -> list[bool] | None:
    """Per sample, whether the checkpoint was trained or selected on that demo: the same bytes (its digest) or the
    same scene at any resolution (its "<seed>/<task>/<scene>" key). None for a checkpoint from before the record."""
    seen = ck.get(SEEN)
    if seen is None:
        return None
    digests, keys = {d for d in seen["digests"] if d}, {k for k in seen["keys"] if k}
    return [bool(s.digest and s.digest in digests) or bool(s.key and s.key in keys) for s in samples]


def refuse_seen(flags: list[bool] | None, ck: dict, checkpoint: Path, dataset: Path) -> None:
    """Training demos scored as held-out would report a rate the model has not earned: refused, in one line, with
    what to score instead."""
    if not flags or not any(flags):
        return
    n = sum(flags)
    seen = ck[SEEN]
    if dataset_fingerprint(dataset) == seen["fingerprint"]:
        why = " (this is its own training file)"
    elif seen["seed"] is not None and collection_seed(dataset) == seen["seed"]:
        why = f" (this file was collected with the training data's --seed {seen['seed']})"
    else:
        why = ""
    raise WorkbenchError(f"{dataset}: {n} of {len(flags)} demos to score were seen in training by {checkpoint}{why}; "
                         "score --split test of the training file, or a held-out file collected with another --seed "
                         "(`evaluate --allow-seen` scores them anyway, labelled as seen)")


def require_held_out(dataset: Path, test_dataset: Path) -> None:
    """A study's held-out set must hold no training demo: refused before any training, not found after it. The
    same file, or one collected with the training collection's --seed (whose demos are the same scenes), is not
    held out."""
    if dataset_fingerprint(test_dataset) == dataset_fingerprint(dataset):
        raise WorkbenchError(f"{test_dataset}: is the training collection itself, not a held-out set; give a file "
                             "collected with another --seed, or leave --test-dataset out and the study collects one")
    seed = collection_seed(dataset)
    if seed is not None and collection_seed(test_dataset) == seed:
        raise WorkbenchError(f"{test_dataset}: was collected with the training collection's --seed {seed}, so its "
                             "demos are training demos; collect the held-out set with another --seed")


def label_seen(result: dict, flags: list[bool] | None) -> list[str]:
    """Each sample's "seen" and the count, `seen_in_training` (None: cannot be told); returns the notes to print."""
    if flags is None:
        result["seen_in_training"] = None
        return ["this checkpoint predates the record of its training demos: whether any scored demo was seen in "
                "training cannot be checked"]
    for row, flag in zip(result["samples"], flags):
        row["seen"] = flag
    result["seen_in_training"] = sum(flags)
    return []


def check_finite_predictions(q: np.ndarray, samples: list[Sample], checkpoint: Path) -> None:
    """Finite weights can still overflow: a NaN joint has no TCP to score and no JSON to be written in."""
    bad = ~np.isfinite(q).all(axis=1)
    if bad.any():
        first = samples[int(np.flatnonzero(bad)[0])].demo
        raise WorkbenchError(f"{checkpoint}: predicts non-finite joints for {int(bad.sum())} of {len(q)} demos (first "
                             f"{first}); its weights overflow: retrain, or evaluate another checkpoint")


# --- where the results go -----------------------------------------------------------------------------------------
def provenance(checkpoint: Path, dataset: Path, split: str, scenes: str, radii: list[float]) -> dict:
    """What `check_overwrite` compares, known before the work: the results' PROVENANCE keys."""
    return {"checkpoint": str(checkpoint), "dataset_fingerprint": dataset_fingerprint(dataset), "split": split,
            "scenes": scenes, "radii_cm": radii}


def check_out(out: Path, prov: dict, overwrite: bool) -> None:
    """Refuse, before the work, an --out that could not take results.json and samples.csv, or holds another's."""
    check_out_folder(out)
    check_overwrite(out / "results.json", prov, overwrite)


def check_out_folder(out: Path) -> None:
    """A folder (or one to be made) this user can write in: not a file, not under a file, not refusing writes."""
    if out.exists() and not out.is_dir():
        raise WorkbenchError(f"{out}: is a file, not a folder (--out names the folder for results.json and samples.csv)")
    for name in ("results.json", "samples.csv"):
        if (out / name).is_dir():
            raise WorkbenchError(f"{out / name}: is a folder, where the results file goes; pass another --out")
    base = out
    while not base.exists() and base.parent != base:
        base = base.parent
    if not base.is_dir():
        raise WorkbenchError(f"{out}: {base} is a file, not a folder; pass another --out")
    require_writable(base, out)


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
    radii = [radius_key(r) for r in result["radii_cm"]]
    seen = result.get("seen_in_training") is not None          # a last column, 0/1, where it could be told
    with open(csv_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["demo", "task", "scene", "pred_task", "target_x", "target_y", "target_z", "pred_x", "pred_y",
                    "pred_z", "distance_xy", *[f"success_{r}" for r in radii],
                    *([f"closed_loop_success_{r}" for r in radii] if "closed_loop" in result["overall"] else []),
                    *(["seen_in_training"] if seen else [])])
        for s in result["samples"]:
            row = [s["demo"], s["task"], s["scene"], s["pred_task"] or "", *s["target_xyz"], *s["pred_tcp_xyz"],
                   s["distance_xy"], *[int(s["success"][r]) for r in radii]]
            if "closed_loop" in s:
                row += [int(s["closed_loop"]["success"][r]) for r in radii]
            if seen:
                row.append(int(s["seen"]))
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
    if not isinstance(d, dict) or d.get("format") != RESULTS_FORMAT:
        raise WorkbenchError(f"{path}: not workbench results (format {d.get('format') if isinstance(d, dict) else None!r})")
    if d.get("version") != RESULTS_VERSION:
        raise WorkbenchError(f"{path}: workbench results of version {d.get('version')!r}, and this workbench reads "
                             f"version {RESULTS_VERSION} only (written by another release?)")
    missing = _missing_keys(d)
    if missing:
        raise WorkbenchError(f"{path}: lacks {missing} (hand-edited or truncated?)")
    bad = _bad_value(d)
    if bad:
        raise WorkbenchError(f"{path}: {bad} (hand-edited?)")
    return d


SAMPLE_KEYS = ("demo", "task", "scene", "target_xyz", "pred_tcp_xyz", "distance_xy", "success")


def _missing_keys(d: dict) -> str | None:
    """The first key a reader needs that a results dict lacks, as a path ("overall.pre_rate"), or None."""
    for key in ("samples", "overall", "radii_cm", "dataset", "split", "scenes", "model"):
        if key not in d:
            return key
    if not isinstance(d["samples"], list) or not isinstance(d["overall"], dict):
        return "samples/overall of the right types"
    if not isinstance(d["radii_cm"], list) or not all(_finite_number(r) for r in d["radii_cm"]):
        return "radii_cm as a list of numbers"
    for key in ("n", "pre_rate", "rea_rate"):
        if key not in d["overall"]:
            return f"overall.{key}"
    radii = [radius_key(r) for r in d["radii_cm"]]
    for r in radii:
        if r not in d["overall"]["pre_rate"]:
            return f"overall.pre_rate.{r}"
    for i, smp in enumerate(d["samples"]):
        gone = [k for k in SAMPLE_KEYS if not isinstance(smp, dict) or k not in smp]
        if gone:
            return f"samples[{i}].{gone[0]}"
    return None


def _bad_value(d: dict) -> str | None:
    """The first sample value a reader cannot draw or count (JSON takes NaN and Infinity, which the workbench never
    writes), said as where and what, or None."""
    radii = [radius_key(r) for r in d["radii_cm"]]
    for i, smp in enumerate(d["samples"]):
        for key in ("target_xyz", "pred_tcp_xyz"):
            v = smp[key]
            if not (isinstance(v, list) and len(v) == 3 and all(_finite_number(x) for x in v)):
                return f"samples[{i}].{key} ({smp.get('demo')}) is {v!r}, not three finite numbers"
        if not _finite_number(smp["distance_xy"]):
            return f"samples[{i}].distance_xy ({smp.get('demo')}) is {smp['distance_xy']!r}, not a finite number"
        ok = smp["success"]
        if not isinstance(ok, dict) or any(not isinstance(ok.get(r), (bool, int)) for r in radii):
            return f"samples[{i}].success ({smp.get('demo')}) is {ok!r}, not true/false at each of radii_cm {radii}"
    return None


def _finite_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def summary_table(result: dict) -> str:
    radii = [radius_key(r) for r in result["radii_cm"]]
    head = f"{'':12}{'n':>4}" + "".join(f"  {'Pre-rate(' + r + ') %':>22}" for r in radii) + f"  {'Rea-rate %':>22}"
    lines = [head]

    def fmt(x):
        return "-" if x is None else f"{100 * x['rate']:.1f} [{100 * x['ci95'][0]:.1f}, {100 * x['ci95'][1]:.1f}]"

    for name, agg in [("overall", result["overall"]), *result["per_task"].items()]:
        lines.append(f"{name:12}{agg['n']:>4}" + "".join(f"  {fmt(agg['pre_rate'][r]):>22}" for r in radii)
                     + f"  {fmt(agg['rea_rate']):>22}")
        if "closed_loop" in agg:
            lines.append(f"{'  physics':12}{agg['n']:>4}" + "".join(f"  {fmt(agg['closed_loop'][r]):>22}" for r in radii)
                         + (f"  task done {fmt(agg['task_done'])}" if "task_done" in agg else ""))
    if result.get("seen_in_training"):
        lines.append(f"{result['seen_in_training']} of {result['overall']['n']} demos seen in training: these are not "
                     "held-out rates (each such sample is \"seen\": true in results.json)")
    return "\n".join(lines)
