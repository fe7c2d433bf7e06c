"""`workbench scaling`: MSRnet trained at several demos per task, Pre-rate against data scale.

The paper's own future work is "a larger dataset": a simulator can make one. Each size N trains on the
first N slots of every simple-scene (task, scene) stratum of one collection (a demo depends only on its
seed, task, scene and slot, so these are exactly the demos a collection of N per task would hold),
selects on the collection's whole validation split (one yardstick for every size) and is scored on one
held-out test set, beside the per-task-mean floor, with 95% Wilson intervals.
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from workbench.analysis.evaluate import evaluate, load_results, require_held_out, write_results
from workbench.analysis.floor import per_task_mean_results
from workbench.analysis.plan import check_plan, train_once
from workbench.analysis.rates import percent_with_interval as pct
from workbench.errors import WorkbenchError
from workbench.jsonio import write_json

if TYPE_CHECKING:
    from workbench.analysis.scheduler import Job
    from workbench.train.trainer import TrainConfig

RADII = ("4.5", "2.25")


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


def prepare_scaling(runs: Path, dataset: Path, test_dataset: Path, counts: list[int], profile: str, seed: int = 0,
                    epochs: int | None = None, test_split: str = "all", force: bool = False) -> dict[int, TrainConfig]:
    """Check the counts and the runs folder's plan (recording it); returns count -> the TrainConfig of its run.
    `reproduce` calls this first, so that the study's trainings share its pool of workers with the grid's."""
    from workbench.train.profiles import get_profile
    from workbench.train.trainer import TrainConfig, dataset_fingerprint

    epochs = get_profile(profile).epochs_for_study(epochs)
    counts = sorted(set(counts))
    check_counts(dataset, counts)
    require_held_out(dataset, test_dataset)
    plan = {"profile": profile, "recipe": get_profile(profile).recipe.to_dict(), "epochs": epochs, "seed": seed,
            "dataset": dataset_fingerprint(dataset), "test_dataset": dataset_fingerprint(test_dataset),
            "test_split": test_split}
    check_plan(runs, plan, force, [runs / f"msrnet_{n}" for n in counts])
    return {n: TrainConfig(dataset=str(dataset), out=str(runs / f"msrnet_{n}"), scenes="simple", profile=profile,
                           seed=seed, epochs=epochs, demos_per_task=n) for n in counts}


def scaling_jobs(configs: dict[int, TrainConfig], reuse: dict[int, Path] | None = None) -> list[Job]:
    """The study's trainings as the scheduler's jobs, each costing its demos (the scheduler starts the costliest
    first); a count that reuses another run (the grid's MSRnet) has none."""
    from workbench.analysis.scheduler import Job

    return [Job(f"scaling_{n}", cfg, what=f"MSRnet on {n} simple demos per task (scaling)", cost=3 * n)
            for n, cfg in configs.items() if n not in (reuse or {})]


def run_scaling(runs: Path, dataset: Path, test_dataset: Path, counts: list[int], profile: str, seed: int = 0,
                epochs: int | None = None, progress: bool = True, log=print, test_split: str = "all",
                reuse: dict[int, Path] | None = None, force: bool = False) -> dict:
    """Train (resumably; a finished run is kept) and evaluate one MSRnet per count; writes scaling.json,
    scaling.md, scaling.png.

    `reuse` maps a count to a finished run folder of the same configuration (the grid's MSRnet), so it is
    not trained twice."""
    configs = prepare_scaling(runs, dataset, test_dataset, counts, profile, seed, epochs, test_split, force)
    rows = []
    for n, cfg in configs.items():
        out = (reuse or {}).get(n) or Path(cfg.out)
        cfg.out = str(out)
        info = train_once(cfg, progress, log, starting=f"[scaling] training MSRnet on {n} simple demos per task")
        ev = out / "eval_heldout_simple" / "results.json"
        if not ev.exists():
            write_results(evaluate(out / "best.pt", test_dataset, test_split, "simple"), ev.parent)
        res = load_results(ev)
        floor = per_task_mean_results(dataset, "simple", test_dataset, test_split, "simple", demos_per_task=n)
        rows.append({"demos_per_task": n, "train_demos": info.get("train_demos"), "train_wall_s": info["wall_s"],
                     "pre_rate": {r: res["overall"]["pre_rate"][r] for r in RADII},
                     "rea_rate": res["overall"]["rea_rate"],
                     "floor": {r: floor["overall"]["pre_rate"][r] for r in RADII}, "results": str(ev)})
    index = {"profile": profile, "dataset": str(dataset), "test_dataset": str(test_dataset),
             "test_split": test_split, "rows": rows}
    write_json(runs / "scaling.json", index)
    (runs / "scaling.md").write_text(format_scaling(index))
    plot_scaling(index, runs / "scaling.png")
    return index


def format_scaling(index: dict) -> str:
    n = index["rows"][0]["pre_rate"]["4.5"]["n"] if index["rows"] else 0
    lines = [f"### Data scaling: MSRnet ({index['profile']} profile), simple scenes, held-out test set "
             f"{Path(index['test_dataset']).name} (n = {n})", "",
             "| demos per task | train demos | Pre-rate(4.5) % | Pre-rate(2.25) % | Rea-rate % | "
             "floor Pre-rate(4.5) % | floor Pre-rate(2.25) % | training (s) |", "|---|---|---|---|---|---|---|---|"]
    for r in index["rows"]:
        lines.append(f"| {r['demos_per_task']} | {r['train_demos']} | {pct(r['pre_rate']['4.5'])} | "
                     f"{pct(r['pre_rate']['2.25'])} | {pct(r['rea_rate'])} | {pct(r['floor']['4.5'])} | "
                     f"{pct(r['floor']['2.25'])} | {r['train_wall_s']:.0f} |")
    return "\n".join(lines) + "\n"


def plot_scaling(index: dict, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker
    import numpy as np

    x = np.array([r["demos_per_task"] for r in index["rows"]], dtype=float)
    fig, ax = plt.subplots(figsize=(6, 4))
    for radius, colour in zip(RADII, ("#d9730d", "#2c6fbb")):
        y = np.array([100 * r["pre_rate"][radius]["rate"] for r in index["rows"]])
        lo = np.array([100 * r["pre_rate"][radius]["ci95"][0] for r in index["rows"]])
        hi = np.array([100 * r["pre_rate"][radius]["ci95"][1] for r in index["rows"]])
        ax.errorbar(x, y, yerr=np.clip([y - lo, hi - y], 0, None), marker="o", capsize=3, color=colour,
                    label=f"Pre-rate({radius})")
        fl = [100 * r["floor"][radius]["rate"] for r in index["rows"]]
        ax.plot(x, fl, ls=":", color=colour, label=f"per-task-mean floor ({radius})")
    ax.axvline(100, color="#999", lw=0.8)
    ax.text(100, 2, " paper's size", fontsize=8, color="#666")
    ax.set_xscale("log")
    ax.set_xticks(x, [str(int(v)) for v in x])
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("demos per task (simple scenes; 80% of them train)")
    ax.set_ylabel("rate on the held-out test set (%)")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title(f"MSRnet data scaling ({index['profile']} profile)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
