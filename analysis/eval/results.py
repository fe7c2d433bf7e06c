"""The results file (README: Results): where it goes (checked before the work), how it is written (results.json
atomically, samples.csv beside it), how it is read back and checked, and its summary table. Reading one needs no
torch and no simulator: `compare`, `tables` and `heatmap` read results files only."""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

from workbench.errors import WorkbenchError
from workbench.jsonio import write_json
from workbench.machine import machine_record
from workbench.paths import require_writable
from workbench.recorders.meta import dataset_fingerprint
from workbench.tasks import radius_key

RESULTS_FORMAT = "workbench-results"
RESULTS_VERSION = 1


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
    """results.json (atomically) and a per-sample CSV beside it; the results record the machine (workbench/machine.py)
    unless whoever made them already did."""
    if "machine" not in result:                # evaluate records its own, with the device and precision
        result["machine"] = machine_record()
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
    if isinstance(d.get("version"), bool) or d.get("version") != RESULTS_VERSION:     # True == 1 in Python
        raise WorkbenchError(f"{path}: workbench results of version {d.get('version')!r}, and this workbench reads "
                             f"version {RESULTS_VERSION} only (written by another release?)")
    missing = _missing_keys(d)
    if missing:
        raise WorkbenchError(f"{path}: lacks {missing} (hand-edited or truncated?)")
    bad = _bad_value(d)
    if bad:
        raise WorkbenchError(f"{path}: {bad} (hand-edited?)")
    n = d["overall"]["n"]
    if d["samples"] and (isinstance(n, bool) or n != len(d["samples"])):    # none at all: its readers say so
        raise WorkbenchError(f"{path}: overall.n is {n!r} but it holds {len(d['samples'])} samples (hand-edited?)")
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
