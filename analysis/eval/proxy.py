"""The proxy question: how well does the paper's criterion (the FK TCP within r of the target, and the height
rule) say whether the task was physically done?

From a closed-loop results.json (`evaluate --closed-loop`): per task, the 2x2 table of Pre-rate(r) success against
physical success at the paper's radii, their agreement and Cohen's kappa, and the radius (0.5..10 cm) at which the
criterion agrees best with physics (highest kappa).
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from workbench.analysis.report.style import PALETTE
from workbench.errors import WorkbenchError
from workbench.tasks import PAPER_RADII_CM, TASKS

SWEEP_CM = tuple(float(r) for r in np.round(np.arange(0.5, 10.001, 0.25), 2))


def agreement(criterion: list[bool], physics: list[bool]) -> dict:
    """2x2 counts, the share that agree, and Cohen's kappa (None where chance agreement is total)."""
    c, p = np.asarray(criterion, bool), np.asarray(physics, bool)
    n = len(c)
    table = {"both": int((c & p).sum()), "criterion_only": int((c & ~p).sum()),
             "physics_only": int((~c & p).sum()), "neither": int((~c & ~p).sum())}
    po = (table["both"] + table["neither"]) / n if n else float("nan")
    pe = (c.mean() * p.mean() + (1 - c.mean()) * (1 - p.mean())) if n else float("nan")
    kappa = None if not n or pe >= 1 else float((po - pe) / (1 - pe))
    return {"n": n, **table, "agreement": float(po), "kappa": kappa}


def _fk_tcp(row: dict) -> list[float]:
    """The prediction's FK TCP (a ceiling row keeps it under "fk": its own TCP is physics')."""
    return row.get("fk", {}).get("tcp_xyz", row["pred_tcp_xyz"])


def proxy_report(result: dict, sweep_cm=SWEEP_CM) -> dict:
    rows = [r for r in result["samples"] if r.get("closed_loop", {}).get("outcome", {}).get("success") is not None]
    if not rows:
        raise WorkbenchError("these results have no physical outcomes: evaluate with --closed-loop")
    out: dict = {"checkpoint": result.get("checkpoint"), "dataset": result["dataset"], "per_task": {}}
    for name in [t for t in TASKS if any(r["task"] == t for r in rows)]:
        mine = [r for r in rows if r["task"] == name]
        task = TASKS[name]
        physics = [bool(r["closed_loop"]["outcome"]["success"]) for r in mine]

        def crit(radius_cm: float) -> list[bool]:
            return [bool(task.success(_fk_tcp(r), r["target_xyz"], r["height_ref"], radius_cm / 100)) for r in mine]
        sweep = {f"{r:g}": agreement(crit(r), physics) for r in sweep_cm}
        scored = [(v["kappa"] if v["kappa"] is not None else -2.0, v["agreement"], -float(k)) for k, v in sweep.items()]
        best = f"{-max(scored)[2]:g}"
        out["per_task"][name] = {"physics_rate": float(np.mean(physics)),
                                 "paper": {f"{r:g}": agreement(crit(r), physics) for r in PAPER_RADII_CM},
                                 "best_radius_cm": float(best), "best": sweep[best], "sweep": sweep}
    return out


def format_proxy(rep: dict) -> str:
    lines = [f"Criterion against physics: {rep['dataset']}", "",
             "| task | radius cm | both | criterion only | physics only | neither | agreement | kappa |",
             "|---|---|---|---|---|---|---|---|"]
    for name, t in rep["per_task"].items():
        for key, a in [*t["paper"].items(), (f"{t['best_radius_cm']:g} (best)", t["best"])]:
            kappa = "-" if a["kappa"] is None else f"{a['kappa']:.2f}"
            lines.append(f"| {name} | {key} | {a['both']} | {a['criterion_only']} | {a['physics_only']} | "
                         f"{a['neither']} | {100 * a['agreement']:.1f}% | {kappa} |")
    return "\n".join(lines) + "\n"


TASK_COLOURS = PALETTE


def _kappa_curve(sweep: dict) -> tuple[np.ndarray, np.ndarray]:
    """A task's sweep as radii (cm) and kappas (NaN where kappa is undefined: chance agreement total)."""
    radii = np.array([float(k) for k in sweep])
    kappa = np.array([np.nan if v["kappa"] is None else v["kappa"] for v in sweep.values()])
    order = np.argsort(radii)
    return radii[order], kappa[order]


def plot_proxy_kappa(rep: dict, out: Path) -> Path:
    """Cohen's kappa of the criterion against physics over the radius sweep, a line a task, its best radius starred
    and the paper's radii as vertical lines: where the paper's criterion is a fair proxy, and where not."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.6, 4.4), layout="constrained")
    lowest = 0.0
    for (name, t), colour in zip(rep["per_task"].items(), TASK_COLOURS * 4):
        radii, kappa = _kappa_curve(t["sweep"])
        lowest = min(lowest, float(np.nanmin(kappa))) if np.isfinite(kappa).any() else lowest
        n = t["best"]["n"]
        ax.plot(radii, kappa, color=colour, lw=1.5, label=f"{name} (n = {n}; best {t['best_radius_cm']:g} cm)")
        if t["best"]["kappa"] is not None:
            ax.plot([t["best_radius_cm"]], [t["best"]["kappa"]], marker="*", ms=12, color=colour, ls="none")
    for r in PAPER_RADII_CM:
        ax.axvline(r, color="#999", ls="--", lw=0.9)
        ax.annotate(f"paper: {r:g} cm", (r, 1.0), xycoords=("data", "axes fraction"), xytext=(2, -2),
                    textcoords="offset points", ha="left", va="top", fontsize=7, color="#555")
    ax.axhline(0, color="k", lw=0.6)
    ax.set_xlabel("radius r of the criterion (cm)")
    ax.set_ylabel("Cohen's kappa, criterion against physics")
    ax.set_ylim(min(-0.1, lowest - 0.05), 1.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    model = "/".join(Path(str(rep.get("checkpoint") or "?")).parts[-3:])
    ax.set_title(f"Does Pre-rate(r) say the task was done? Cohen's kappa by radius\n{model} on "
                 f"{Path(str(rep['dataset'])).name} in closed loop (star: each task's best radius)", fontsize=9)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def add_proxy_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--results", type=Path, required=True, help="a results.json of evaluate --closed-loop")
    p.add_argument("--out", type=Path, help="also write the report here (.md) and its data beside it (.json) (default: "
                                           "print it only)")


def cmd_proxy(args) -> int:
    from workbench.analysis.eval.results import load_results
    from workbench.jsonio import write_json

    rep = proxy_report(load_results(args.results))
    text = format_proxy(rep)
    print(text, end="")
    if args.out:
        Path(args.out).write_text(text)
        write_json(Path(args.out).with_suffix(".json"), rep)
        plot_proxy_kappa(rep, Path(args.out).with_suffix(".png"))
    return 0
