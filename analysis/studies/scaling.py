"""`workbench scaling`: MSRnet trained at several demos per task, Pre-rate against data scale.

The paper's own future work is "a larger dataset": a simulator can make one. Each size N trains on the
first N slots of every simple-scene (task, scene) stratum of one collection (a demo depends only on its
seed, task, scene and slot, so these are exactly the demos a collection of N per task would hold),
selects on the collection's whole validation split (one yardstick for every size) and is scored on one
held-out test set, beside the per-task-mean floor, with 95% Wilson intervals.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from workbench.analysis.eval.floor import per_task_mean_results
from workbench.analysis.eval.results import load_results
from workbench.analysis.report.markdown import md_table
from workbench.analysis.report.style import PALETTE, percent_bars
from workbench.analysis.studies.plan import done_record
from workbench.analysis.studies.scheduler import Job, Resources
from workbench.analysis.studies.study import Evaluation, Plan, StudyRun, checkpoint_evaluation, run_study, start_study
from workbench.errors import WorkbenchError
from workbench.jsonio import write_json
from workbench.rates import percent_with_interval as pct
from workbench.tasks import PAPER_RADIUS_KEYS

if TYPE_CHECKING:
    from workbench.train.config import TrainConfig

EVAL = "eval_heldout_simple"           # each run's folder of its results on the held-out set


def check_counts(dataset: Path, counts: list[int], scenes: str = "simple") -> None:
    """Refuse, in one line, a size the dataset cannot provide."""
    from workbench.train.data import slots_per_stratum

    held = slots_per_stratum(dataset, scenes)
    if not held:
        raise WorkbenchError(f"{dataset}: holds no {scenes} demos")
    have = min(held.values())
    bad = [n for n in counts if n > have]
    if bad:
        raise WorkbenchError(f"{dataset}: holds {have} {scenes} demos per task, fewer than the asked {bad[0]}")
    if any(n < 2 for n in counts):
        raise WorkbenchError("scaling counts must be at least 2 demos per task")


@dataclass
class ScalingStudy:
    """One MSRnet per count, scored on the held-out set: on its own (`workbench scaling`) or inside the grid
    (`reproduce`), whose workers train it and whose MSRnet is the run of the count the grid trains on (`reuse`)."""
    ctx: StudyRun
    counts: list[int]
    test_split: str = "all"
    reuse: dict[int, Path] | None = None       # count -> a finished run of the same configuration
    tag = "scaling"

    def __post_init__(self) -> None:
        self.counts = sorted(set(self.counts))

    def folder(self, n: int) -> Path:
        return (self.reuse or {}).get(n) or self.ctx.runs / f"msrnet_{n}"

    @cached_property
    def configs(self) -> dict[int, TrainConfig]:
        from workbench.train.config import TrainConfig

        ctx = self.ctx
        return {n: TrainConfig(dataset=str(ctx.dataset), out=str(ctx.runs / f"msrnet_{n}"), scenes="simple",
                               profile=ctx.profile, seed=ctx.seed, epochs=ctx.epochs, demos_per_task=n)
                for n in self.counts}

    def plans(self) -> list[Plan]:
        ctx = self.ctx
        check_counts(ctx.dataset, self.counts)
        settings = ctx.plan_settings() | {"test_split": self.test_split}
        return [Plan(ctx.runs, settings, [ctx.runs / f"msrnet_{n}" for n in self.counts])]

    def jobs(self) -> list[Job]:
        """Each count's training, costing its demos (the scheduler starts the costliest first); a reused one has none."""
        return [Job(f"scaling_{n}", cfg, what=f"MSRnet on {n} simple demos per task (scaling)", cost=3 * n)
                for n, cfg in self.configs.items() if n not in (self.reuse or {})]

    def evaluations(self) -> list[Evaluation]:
        return [checkpoint_evaluation(self.folder(n), self.ctx.test_dataset, self.test_split, "simple", EVAL)
                for n in self.counts]

    def report(self, trained: dict[str, float]) -> dict:
        """scaling.json, scaling.md and scaling.png: each count's rates beside the floor of its own demos."""
        ctx, rows = self.ctx, []
        for n in self.counts:
            info, ev = done_record(self.folder(n)), self.folder(n) / EVAL / "results.json"
            res = load_results(ev)
            floor = per_task_mean_results(ctx.dataset, "simple", ctx.test_dataset, self.test_split, "simple",
                                          demos_per_task=n)
            rows.append({"demos_per_task": n, "train_demos": info.get("train_demos"), "train_wall_s": info["wall_s"],
                         "pre_rate": {r: res["overall"]["pre_rate"][r] for r in PAPER_RADIUS_KEYS},
                         "rea_rate": res["overall"]["rea_rate"],
                         "floor": {r: floor["overall"]["pre_rate"][r] for r in PAPER_RADIUS_KEYS}, "results": str(ev)})
        index = {"profile": ctx.profile, "dataset": str(ctx.dataset), "test_dataset": str(ctx.test_dataset),
                 "test_split": self.test_split, "rows": rows}
        write_json(ctx.runs / "scaling.json", index)
        (ctx.runs / "scaling.md").write_text(format_scaling(index))
        plot_scaling(index, ctx.runs / "scaling.png")
        return index


def run_scaling(runs: Path, dataset: Path, test_dataset: Path, counts: list[int], profile: str, seed: int = 0,
                epochs: int | None = None, progress: bool = True, log=print, test_split: str = "all",
                reuse: dict[int, Path] | None = None, force: bool = False) -> dict:
    """Train (resumably; a finished run is kept) and evaluate one MSRnet per count; writes scaling.json,
    scaling.md, scaling.png.

    `reuse` maps a count to a finished run folder of the same configuration (the grid's MSRnet), so it is
    not trained twice."""
    resources = Resources()
    ctx = start_study(runs, profile, None, dataset, test_dataset, seed, epochs, 1, progress, log, force, resources)
    return run_study(ScalingStudy(ctx, counts, test_split, reuse), resources)


def format_scaling(index: dict) -> str:
    n = index["rows"][0]["pre_rate"][PAPER_RADIUS_KEYS[0]]["n"] if index["rows"] else 0
    head = ["demos per task", "train demos", *(f"Pre-rate({r}) %" for r in PAPER_RADIUS_KEYS), "Rea-rate %",
            *(f"floor Pre-rate({r}) %" for r in PAPER_RADIUS_KEYS), "training (s)"]
    body = [[str(r["demos_per_task"]), str(r["train_demos"]), *(pct(r["pre_rate"][k]) for k in PAPER_RADIUS_KEYS),
             pct(r["rea_rate"]), *(pct(r["floor"][k]) for k in PAPER_RADIUS_KEYS), f"{r['train_wall_s']:.0f}"]
            for r in index["rows"]]
    return "\n".join([f"### Data scaling: MSRnet ({index['profile']} profile), simple scenes, held-out test set "
                      f"{Path(index['test_dataset']).name} (n = {n})", "", md_table(head, body)]) + "\n"


PAPER_SIZE = 100                       # demos per task in the paper's collection: the plot's reference line


def free_y(occupied: list[tuple[float, float]], lo: float, hi: float) -> float:
    """The centre of the widest gap in [lo, hi] between the occupied (low, high) spans (lines, intervals): a label
    put there keeps as far from all of them as the plot allows."""
    spans = sorted((max(lo, a), min(hi, b)) for a, b in occupied if b >= lo and a <= hi)
    edges, top = [], lo
    for a, b in spans:
        if a > top:
            edges.append((top, a))
        top = max(top, b)
    if hi > top:
        edges.append((top, hi))
    if not edges:
        return (lo + hi) / 2
    a, b = max(edges, key=lambda e: e[1] - e[0])
    return (a + b) / 2


def _near(x: np.ndarray, y: np.ndarray, at: float, to: float) -> tuple[float, float]:
    """The low and high of a series over [at, to] on the log x axis (linear between its points)."""
    xs = np.log(np.clip(x, 1e-9, None))
    ends = np.interp(np.log([at, to]), xs, y)
    inside = y[(x >= at) & (x <= to)]
    vals = np.concatenate([ends, inside])
    return float(np.nanmin(vals)), float(np.nanmax(vals))


def _series(index: dict, radius: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One radius's rates, interval bounds and floor in %, a value a count."""
    rows = index["rows"]
    y, below, above = percent_bars([r["pre_rate"][radius] for r in rows])
    floor = percent_bars([r["floor"][radius] for r in rows])[0]
    return y, y - below, y + above, floor


def plot_scaling(index: dict, path: Path) -> Path:
    """Pre-rate against demos per task with 95% intervals, each beside the floor of its own demos; the paper's size
    a vertical line whose label sits in the widest free gap beside it (not on a floor or a curve); legend outside."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    x = np.array([r["demos_per_task"] for r in index["rows"]], dtype=float)
    fig, ax = plt.subplots(figsize=(7.6, 4.4), layout="constrained")
    occupied: list[tuple[float, float]] = []
    span = (PAPER_SIZE, PAPER_SIZE * 1.4)                   # the label's width beside the line, in demos (log axis)
    for radius, colour in zip(PAPER_RADIUS_KEYS, (PALETTE[1], PALETTE[0])):
        y, lo, hi, floor = _series(index, radius)
        ax.errorbar(x, y, yerr=[y - lo, hi - y], marker="o", capsize=3, color=colour,
                    label=f"Pre-rate({radius} cm), 95% interval")
        ax.plot(x, floor, ls=":", color=colour, label=f"per-task-mean floor ({radius} cm)")
        occupied += [(_near(x, lo, *span)[0], _near(x, hi, *span)[1]), _near(x, floor, *span)]
    ax.axvline(PAPER_SIZE, color="#999", lw=0.8)
    y_label = free_y(occupied, 0, 100)
    ax.text(PAPER_SIZE, y_label, " paper's size\n (100 a task)", fontsize=8, color="#555", ha="left", va="center",
            gid="paper-size")
    ax.set_xscale("log")
    ax.set_xticks(x, [str(int(v)) for v in x])
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("demos per task (simple scenes; 80% of them train)")
    ax.set_ylabel("Pre-rate on the held-out test set (%)")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    n = index["rows"][0]["pre_rate"][PAPER_RADIUS_KEYS[0]]["n"] if index["rows"] else 0
    ax.set_title(f"MSRnet data scaling ({index['profile']} profile): held-out "
                 f"{Path(index['test_dataset']).name}, simple scenes, n = {n}", fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
