"""`workbench reproduce --study views`: which cameras, and does depth, remove the region where one view fails?

The paper's failure analysis (IV, Fig. 5) finds table cells where the one camera cannot place the cup: two
positions along its line of sight look alike. Here MSRnet is trained, on the same demos, with agentview
alone, agentview + its depth, agentview + sideview (looking across agentview's line of sight) and all three
cameras (late fusion, msrnet.py); each is scored on one held-out test set, compared paired with agentview
alone (difference, 95% interval, exact McNemar p), and drawn on one heatmap grid with its cameras. "Where
agentview fails most" is measured, not eyeballed: the cells of that grid (with enough test demos) where
agentview-only misses most often at 2.25 cm, and every model's misses counted in the same cells.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from workbench.analysis.compare import compare, format_comparisons
from workbench.analysis.evaluate import evaluate, load_results, write_results
from workbench.analysis.floor import per_task_mean_results
from workbench.analysis.heatmap import cell_of, heatmap, heatmap_panels
from workbench.analysis.plan import DONE, check_plan
from workbench.analysis.rates import percent_with_interval as pct
from workbench.analysis.scheduler import Job, Resources, run_jobs
from workbench.errors import WorkbenchError
from workbench.jsonio import write_json

RADII = ("4.5", "2.25")
BASE = "agentview"
CELLS = 5                      # the heatmap grid (5 x 5 over the table)
WORST_CELLS = 3                # how many of agentview-only's worst cells are scored
MIN_CELL_N = 5                 # a cell needs this many test demos to be called a worst cell


@dataclass(frozen=True)
class ViewModel:
    name: str
    cameras: tuple[str, ...]
    depth: bool = False

    @property
    def label(self) -> str:
        return "+".join(self.cameras) + (" + depth" if self.depth else "")


MODELS = (
    ViewModel(BASE, ("agentview",)),
    ViewModel("agentview_depth", ("agentview",), depth=True),
    ViewModel("agentview_sideview", ("agentview", "sideview")),
    ViewModel("all_three", ("agentview", "sideview", "topview")),
)
STUDY_CAMERAS = ("agentview", "sideview", "topview")


@dataclass(frozen=True)
class ViewsCollection:
    simple: int                    # demos per task (80/10/10 train/valid/test)
    test_simple: int               # demos per task of the held-out test set


COLLECT = {"smoke": ViewsCollection(6, 2), "cpu": ViewsCollection(300, 100), "paper": ViewsCollection(100, 100)}


def ensure_view_datasets(runs: Path, dataset: Path | None, test_dataset: Path | None, profile: str, seed: int,
                         workers: int, progress: bool) -> tuple[Path, Path]:
    """The training collection and the held-out test set, every camera and depth recorded: given, or collected."""
    from workbench.analysis.reproduce import TEST_SEED_OFFSET
    from workbench.collect import CollectConfig, collect
    from workbench.train.profiles import get_profile

    c = COLLECT[profile]
    res = get_profile(profile).collect_resolution
    for given in (dataset, test_dataset):
        if given is not None and not given.exists():
            raise WorkbenchError(f"{given}: no such file")
    views = {"cameras": STUDY_CAMERAS, "depth": True, "resolution": res}
    if dataset is None:
        dataset = runs / "views.hdf5"
        collect(CollectConfig(counts=(("simple", c.simple),), seed=seed, **views), dataset, workers, progress=progress)
    if test_dataset is None:
        test_dataset = runs / "views-test.hdf5"
        collect(CollectConfig(counts=(("simple", c.test_simple),), seed=seed + TEST_SEED_OFFSET, **views),
                test_dataset, workers, progress=progress)
    return dataset, test_dataset


def worst_cells(results: dict, radius: str = "2.25", k: int = WORST_CELLS, min_n: int = MIN_CELL_N,
                cells: int = CELLS) -> list[tuple[int, int]]:
    """The `k` cells where this model misses most often (ties: more misses first), of those with `min_n` demos."""
    samples = results["samples"]
    where = cell_of(np.array([s["target_xyz"] for s in samples]), cells)
    stats = []
    for cell in {(int(w[0]), int(w[1])) for w in where if w[0] >= 0}:      # plain ints: they go into JSON
        m = (where[:, 0] == cell[0]) & (where[:, 1] == cell[1])
        if m.sum() >= min_n:
            miss = int(sum(not samples[i]["success"][radius] for i in np.flatnonzero(m)))
            stats.append((-miss / m.sum(), -miss, cell))
    return [c for _, _, c in sorted(stats)[:k]]


def misses_in(results: dict, chosen: list[tuple[int, int]], radius: str = "2.25", cells: int = CELLS) -> tuple[int, int]:
    """(misses, demos) of a model in the given cells."""
    samples = results["samples"]
    where = cell_of(np.array([s["target_xyz"] for s in samples]), cells)
    inside = [i for i, w in enumerate(where) if tuple(w) in set(chosen)]
    return sum(not samples[i]["success"][radius] for i in inside), len(inside)


def run_views(runs: Path, profile: str, dataset: Path | None = None, test_dataset: Path | None = None,
              seed: int = 0, epochs: int | None = None, workers: int = 1, progress: bool = True, log=print,
              force: bool = False, resources: Resources | None = None) -> dict:
    """Train (resumably) and evaluate the four view models; writes views.json, views.md and the heatmaps."""
    from workbench.train.profiles import get_profile
    from workbench.train.trainer import TrainConfig, dataset_fingerprint

    resources = resources or Resources()
    resources.validate()
    runs.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    dataset, test_dataset = ensure_view_datasets(runs, dataset, test_dataset, profile, seed, workers, progress)
    plan = {"study": "views", "profile": profile, "recipe": get_profile(profile).recipe.to_dict(), "epochs": epochs,
            "seed": seed, "dataset": dataset_fingerprint(dataset), "test_dataset": dataset_fingerprint(test_dataset),
            "models": [[m.name, list(m.cameras), m.depth] for m in MODELS]}
    check_plan(runs, plan, force, [runs / m.name for m in MODELS] + [runs / "floor"])
    jobs = [Job(m.name, TrainConfig(dataset=str(dataset), out=str(runs / m.name), cameras=m.cameras, depth=m.depth,
                                    scenes="simple", profile=profile, seed=seed, epochs=epochs),
                what=f"{m.name} (MSRnet on {m.label}, simple scenes)") for m in MODELS]
    run_jobs(jobs, resources, progress, log)
    results = {}
    for m in MODELS:
        folder = runs / m.name / "eval_heldout_simple"
        if not (folder / "results.json").exists():
            log(f"[views] evaluating {m.name} on the held-out test set")
            write_results(evaluate(runs / m.name / "best.pt", test_dataset, "all", "simple"), folder)
        results[m.name] = load_results(folder / "results.json")
    floor_dir = runs / "floor" / "eval_heldout_simple"
    if not (floor_dir / "results.json").exists():
        write_results(per_task_mean_results(dataset, "simple", test_dataset, "all", "simple"), floor_dir)
    floor = load_results(floor_dir / "results.json")
    index = summarise(runs, results, floor, profile, dataset, test_dataset)
    index["wall_s_this_call"] = time.perf_counter() - t0
    write_json(runs / "views.json", index)
    (runs / "views.md").write_text(format_views(index))
    index["wrote"] = write_figures(runs, results)
    return index


def summarise(runs: Path, results: dict[str, dict], floor: dict, profile: str, dataset: Path,
              test_dataset: Path) -> dict:
    """Rates, paired differences against agentview alone, and misses in agentview's worst cells."""
    import json

    base = results[BASE]
    chosen = worst_cells(base)
    base_miss, _ = misses_in(base, chosen)
    rows = []
    for m in MODELS:
        res = results[m.name]
        done = json.loads((runs / m.name / DONE).read_text()) if (runs / m.name / DONE).exists() else {}
        epochs = (res["model"].get("recipe") or {}).get("epochs")
        miss, n = misses_in(res, chosen)
        rows.append({"model": m.name, "label": m.label, "cameras": list(m.cameras), "depth": m.depth,
                     "pre_rate": {r: res["overall"]["pre_rate"][r] for r in RADII}, "rea_rate": res["overall"]["rea_rate"],
                     "worst_cells": {"misses": miss, "n": n,
                                     "share_of_agentview": (miss / base_miss) if base_miss else None},
                     "train_wall_s": done.get("wall_s"), "train_demos": done.get("train_demos"),
                     "train_samples_per_s": (epochs * done["train_demos"] / done["wall_s"])
                     if done.get("wall_s") and epochs else None,
                     "results": str((runs / m.name / "eval_heldout_simple" / "results.json").relative_to(runs))})
    comparisons = [compare(results[m.name], base, r, m.label, "agentview only") for m in MODELS[1:] for r in RADII]
    return {"study": "views", "profile": profile, "dataset": str(dataset), "test_dataset": str(test_dataset),
            "worst_cells": {"radius": "2.25", "cells": [list(c) for c in chosen], "grid": CELLS,
                            "agentview_misses": base_miss},
            "rows": rows, "floor": {r: floor["overall"]["pre_rate"][r] for r in RADII}, "comparisons": comparisons}


def format_views(index: dict) -> str:
    n = index["rows"][0]["pre_rate"]["4.5"]["n"] if index["rows"] else 0
    wc = index["worst_cells"]
    cells = ", ".join(f"({i},{j})" for i, j in wc["cells"])
    lines = [f"### Views: MSRnet ({index['profile']} profile) by camera and depth, simple scenes, held-out test set "
             f"{Path(index['test_dataset']).name} (n = {n})", "",
             f"Worst cells: the {len(wc['cells'])} cells of the {wc['grid']}x{wc['grid']} heatmap grid (x index, "
             f"y index) where agentview alone misses most at 2.25 cm: {cells or 'none'}.", "",
             "| model | Pre-rate(4.5) % | Pre-rate(2.25) % | Rea-rate % | misses in the worst cells (2.25) | "
             "vs agentview's | training (s) | training samples/s |", "|---|---|---|---|---|---|---|---|"]
    for r in index["rows"]:
        w = r["worst_cells"]
        share = "-" if w["share_of_agentview"] is None else f"{w['share_of_agentview']:.2f}x"
        ips = "-" if r["train_samples_per_s"] is None else f"{r['train_samples_per_s']:.1f}"
        wall = "-" if r["train_wall_s"] is None else f"{r['train_wall_s']:.0f}"
        lines.append(f"| {r['label']} | {pct(r['pre_rate']['4.5'])} | {pct(r['pre_rate']['2.25'])} | "
                     f"{pct(r['rea_rate'])} | {w['misses']}/{w['n']} | {share} | {wall} | {ips} |")
    fl = index["floor"]
    lines.append(f"| per-task-mean floor | {pct(fl['4.5'])} | {pct(fl['2.25'])} | - | - | - | - | - |")
    lines += ["", "Paired against agentview alone, on the same test demos:", "", format_comparisons(index["comparisons"])]
    return "\n".join(lines) + "\n"


def write_figures(runs: Path, results: dict[str, dict]) -> list[str]:
    """One heatmap per model (both radii) and the side-by-side panels on one grid."""
    out = []
    for m in MODELS:
        out.append(heatmap(runs / m.name / "eval_heldout_simple" / "results.json", runs / f"heatmap_{m.name}.png"))
    out.append(heatmap_panels([results[m.name] for m in MODELS], [m.label for m in MODELS], runs / "views_heatmaps.png"))
    return [str(p) for p in out]
