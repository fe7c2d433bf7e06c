"""Paired comparisons of two models evaluated on the same test demos.

The design asks that a comparison be paired: both models scored on the same demos, reported as the
difference in rate with its 95% interval (Newcombe 1998, method 10) and an exact McNemar p-value,
naming the test set. Pairing removes the demo-to-demo variation that two unpaired Wilson intervals
would carry, so a real difference shows at the paper's small n; comparing across different test sets
would be meaningless, so it is refused.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

from workbench.analysis.report.markdown import md_table
from workbench.errors import WorkbenchError
from workbench.rates import Z95, wilson
from workbench.tasks import radius_key

# --- statistics ------------------------------------------------------------------------------------

def mcnemar_exact(b: int, c: int) -> float:
    """Two-sided exact McNemar p on the discordant counts: binomial(b + c, 1/2), doubled tail.

    Exact integer arithmetic (math.comb) because the project has no scipy and n is small.
    """
    if b < 0 or c < 0:
        raise ValueError(f"mcnemar_exact: counts must be >= 0, got b={b}, c={c}")
    n = b + c
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(min(b, c) + 1))
    return min(1.0, 2 * tail / 2 ** n)


def _phi(both: int, a_only: int, b_only: int, neither: int) -> float:
    """Newcombe's correlation estimate, its numerator continuity-corrected when positive; 0 on an empty margin."""
    n = both + a_only + b_only + neither
    margins = (both + a_only) * (b_only + neither) * (both + b_only) * (a_only + neither)
    if margins == 0:
        return 0.0
    num: float = both * neither - a_only * b_only
    if num > 0:
        num = max(num - n / 2, 0.0)
    return num / math.sqrt(margins)


def newcombe_paired(both: int, a_only: int, b_only: int, neither: int, z: float = Z95) -> tuple[float, float]:
    """Interval for p_A - p_B from the paired 2x2 counts (Newcombe 1998, method 10), clamped to [-1, 1].

    The Wilson limits of the two margins, combined with the phi correction for their correlation.
    (-1, 1) when there are no pairs: nothing is known.
    """
    n = both + a_only + b_only + neither
    if min(both, a_only, b_only, neither) < 0:
        raise ValueError("newcombe_paired: counts must be >= 0")
    if n == 0:
        return -1.0, 1.0
    p1, p2 = (both + a_only) / n, (both + b_only) / n
    l1, u1 = wilson(both + a_only, n, z)
    l2, u2 = wilson(both + b_only, n, z)
    phi = _phi(both, a_only, b_only, neither)
    d = p1 - p2
    down = math.sqrt(max(0.0, (p1 - l1) ** 2 - 2 * phi * (p1 - l1) * (u2 - p2) + (u2 - p2) ** 2))
    up = math.sqrt(max(0.0, (u1 - p1) ** 2 - 2 * phi * (u1 - p1) * (p2 - l2) + (p2 - l2) ** 2))
    return max(-1.0, d - down), min(1.0, d + up)


def paired_counts(a: list[bool], b: list[bool]) -> tuple[int, int, int, int]:
    """(both right, only A right, only B right, neither) of two paired outcome lists."""
    if len(a) != len(b):
        raise ValueError(f"paired outcomes differ in length: {len(a)} vs {len(b)}")
    pairs = [(bool(x), bool(y)) for x, y in zip(a, b)]
    return (pairs.count((True, True)), pairs.count((True, False)), pairs.count((False, True)),
            pairs.count((False, False)))


def paired_difference_ci(a: list[bool], b: list[bool]) -> tuple[float, float]:
    """95% interval for p_A - p_B of outcomes paired by position (Newcombe's hybrid score, method 10)."""
    return newcombe_paired(*paired_counts(a, b))


# --- test sets ---------------------------------------------------------------------------------------

def describe_test_set(results: dict) -> dict:
    """What a result was evaluated on: dataset (fingerprint when known), split and scenes."""
    return {"dataset": results.get("dataset"), "dataset_fingerprint": results.get("dataset_fingerprint"),
            "split": results.get("split"), "scenes": results.get("scenes")}


def _same_dataset(ta: dict, tb: dict) -> bool:
    """By fingerprint when both carry one (paths move between machines), else by normalised path."""
    if ta["dataset_fingerprint"] and tb["dataset_fingerprint"]:
        return ta["dataset_fingerprint"] == tb["dataset_fingerprint"]
    if ta["dataset"] is None or tb["dataset"] is None:
        return False
    return os.path.normpath(ta["dataset"]) == os.path.normpath(tb["dataset"])


def check_same_test_set(ta: dict, tb: dict, label_a: str, label_b: str) -> None:
    """Refuse, in one line, two results that were not evaluated on the same dataset, split and scenes."""
    if not _same_dataset(ta, tb):
        what = ("fingerprint", "dataset_fingerprint") if ta["dataset_fingerprint"] and tb["dataset_fingerprint"] \
            else ("dataset", "dataset")
        raise WorkbenchError(f"{label_a} and {label_b} were evaluated on different datasets "
                             f"({what[0]} {ta[what[1]]} vs {tb[what[1]]})")
    for key in ("split", "scenes"):
        if ta[key] != tb[key]:
            raise WorkbenchError(f"{label_a} and {label_b} were evaluated on different test sets "
                                 f"({key} {ta[key]} vs {tb[key]})")


def _by_demo(results: dict, label: str) -> dict[str, dict]:
    """Samples keyed by demo name, refusing a result that lists a demo twice."""
    out: dict[str, dict] = {}
    for s in results.get("samples") or []:
        if s["demo"] in out:
            raise WorkbenchError(f"{label}: demo {s['demo']} appears twice in its samples")
        out[s["demo"]] = s
    return out


def _check_same_demos(da: dict, db: dict, label_a: str, label_b: str) -> None:
    """Pairs need the same demos on both sides, each with the same task."""
    only_a, only_b = sorted(set(da) - set(db)), sorted(set(db) - set(da))
    if only_a or only_b:
        raise WorkbenchError(f"{label_a} and {label_b} were evaluated on different demos: "
                             f"{len(only_a)} only in {label_a}{_eg(only_a)}, "
                             f"{len(only_b)} only in {label_b}{_eg(only_b)}")
    for d in da:
        if da[d]["task"] != db[d]["task"]:
            raise WorkbenchError(f"demo {d} has task {da[d]['task']} in {label_a} but {db[d]['task']} in {label_b}")


def _eg(names: list[str]) -> str:
    return f" (e.g. {names[0]})" if names else ""


def _radius_key(radius, results: dict, label: str) -> str:
    """The success key for a radius ("4.5", 4.5 → "4.5"), refusing one the result was not scored at."""
    try:
        key = radius_key(radius)
    except (TypeError, ValueError):
        raise WorkbenchError(f"radius {radius!r} is not a number of centimetres") from None
    scored = [radius_key(r) for r in results.get("radii_cm") or []]
    if key not in scored:
        raise WorkbenchError(f"{label} was not scored at radius {key} cm (radii: {', '.join(scored) or 'none'})")
    return key


# --- comparison ---------------------------------------------------------------------------------------

def compare(results_a: dict, results_b: dict, radius: str, label_a: str = "A", label_b: str = "B",
            twins: bool = False) -> dict:
    """Paired comparison of two results at one radius: rates, difference with 95% CI, exact McNemar p.

    `twins`: the two test sets are different files holding the same scenes demo for demo (a perturbed set and its
    clean twin, which the caller has checked: analysis/robustness.py); the split, scenes and demos must still agree."""
    ta, tb = describe_test_set(results_a), describe_test_set(results_b)
    if twins:
        check_same_test_set(ta, ta | {k: tb[k] for k in ("split", "scenes")}, label_a, label_b)
    else:
        check_same_test_set(ta, tb, label_a, label_b)
    da, db = _by_demo(results_a, label_a), _by_demo(results_b, label_b)
    _check_same_demos(da, db, label_a, label_b)
    if not da:
        raise WorkbenchError(f"{label_a} and {label_b} have no samples to compare")
    key = _radius_key(radius, results_a, label_a)
    _radius_key(radius, results_b, label_b)
    demos = sorted(da)
    a = [bool(da[d]["success"][key]) for d in demos]
    b = [bool(db[d]["success"][key]) for d in demos]
    both, only_a, only_b, _ = paired_counts(a, b)
    n = len(demos)
    lo, hi = paired_difference_ci(a, b)
    return {"a": label_a, "b": label_b, "radius": key, "n": n,
            "rate_a": (both + only_a) / n, "rate_b": (both + only_b) / n, "diff": (only_a - only_b) / n,
            "ci95": [lo, hi], "b_only_a": only_a, "c_only_b": only_b, "p_mcnemar": mcnemar_exact(only_a, only_b),
            "test_set": ta | {"n_demos": n}}


# --- combining task-specific results -------------------------------------------------------------

def combine(results_list: list[dict]) -> dict:
    """One results dict from results on disjoint demos of one test set (the three task-specific models).

    So that "multi-task vs task-specific" is one paired comparison on all test demos; overall and
    per-task rates are recomputed from the pooled samples, never averaged.
    """
    if not results_list:
        raise WorkbenchError("combine: no results given")
    first = results_list[0]
    labels = [_label(r, i) for i, r in enumerate(results_list)]
    for r, label in zip(results_list[1:], labels[1:]):
        check_same_test_set(describe_test_set(first), describe_test_set(r), labels[0], label)
        if [radius_key(x) for x in r.get("radii_cm") or []] != [radius_key(x) for x in first.get("radii_cm") or []]:
            raise WorkbenchError(f"{labels[0]} and {label} were scored at different radii "
                                 f"({first.get('radii_cm')} vs {r.get('radii_cm')})")
    seen: dict[str, str] = {}
    samples: list[dict] = []
    for r, label in zip(results_list, labels):
        for demo, s in _by_demo(r, label).items():
            if demo in seen:
                raise WorkbenchError(f"combine: demo {demo} is in both {seen[demo]} and {label}")
            seen[demo] = label
            samples.append(s)
    return _pooled(first, results_list, samples)


def _label(results: dict, i: int) -> str:
    """A name for a result in messages: its checkpoint's folder, else its position."""
    ck = results.get("checkpoint")
    return f"{Path(ck).parent.name or ck}" if ck else f"results #{i + 1}"


def _pooled(first: dict, parts: list[dict], samples: list[dict]) -> dict:
    """The combined results dict, in the shape evaluate() writes, rates recomputed with rate()."""
    from workbench.analysis.eval.scoring import aggregate  # lazy: scoring pulls in torch, compare itself needs none

    radii = list(first["radii_cm"])
    tasks = list(dict.fromkeys(s["task"] for s in samples))
    out = {k: first[k] for k in ("format", "version", "dataset", "split", "scenes", "radii_cm", "camera") if k in first}
    fps = {p.get("dataset_fingerprint") for p in parts}
    if len(fps) == 1 and None not in fps:
        out["dataset_fingerprint"] = fps.pop()
    out |= {"checkpoint": None, "combined_from": [p.get("checkpoint") for p in parts],
            "model": {"variant": "combined", "parts": [p.get("model") for p in parts]},
            "samples": samples, "overall": aggregate(samples, radii),
            "per_task": {t: aggregate([s for s in samples if s["task"] == t], radii) for t in tasks}}
    if samples and all("closed_loop" in s for s in samples):
        cl = [s | {"success": s["closed_loop"]["success"]} for s in samples]
        out["overall"]["closed_loop"] = aggregate(cl, radii)["pre_rate"]
        for t in tasks:
            out["per_task"][t]["closed_loop"] = aggregate([s for s in cl if s["task"] == t], radii)["pre_rate"]
    return out


# --- report ----------------------------------------------------------------------------------------------

def format_p(p: float) -> str:
    """3 significant digits, '<0.001' below that, as journals print p."""
    return "<0.001" if p < 0.001 else f"{p:#.3g}"


def _pct(x: float, signed: bool = False) -> str:
    return f"{100 * x:+.1f}" if signed else f"{100 * x:.1f}"


def _test_set_name(ts: dict) -> str:
    """Dataset file name (with its fingerprint's first 8 characters when known), split/scenes."""
    name = Path(ts["dataset"]).name if ts.get("dataset") else "?"
    if ts.get("dataset_fingerprint"):
        name += f" [{str(ts['dataset_fingerprint'])[:8]}]"
    return f"{name} {ts.get('split')}/{ts.get('scenes')}"


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|")


def format_comparisons(rows: list[dict]) -> str:
    """Markdown table of compare() rows: rates in % with one decimal, difference in points with its CI."""
    head = ["comparison", "test set", "n", "rate A (%)", "rate B (%)", "difference (points) [95% CI]",
            "discordant b/c", "McNemar p"]
    body = []
    for r in rows:
        lo, hi = r["ci95"]
        cells = [f"{r['a']} vs {r['b']} (r = {r['radius']} cm)", _test_set_name(r["test_set"]), str(r["n"]),
                 _pct(r["rate_a"]), _pct(r["rate_b"]),
                 f"{_pct(r['diff'], True)} [{_pct(lo, True)}, {_pct(hi, True)}]",
                 f"{r['b_only_a']}/{r['c_only_b']}", format_p(r["p_mcnemar"])]
        body.append([_cell(c) for c in cells])
    return md_table(head, body, "llrrrrrr")
