"""`workbench reproduce --study views`: which cameras, and does depth, remove the region where one view fails?

The paper's failure analysis (IV, Fig. 5) finds table cells where the one camera cannot place the cup: two
positions along its line of sight look alike. Here MSRnet is trained, on the same demos, with agentview
alone, agentview + its depth, agentview + sideview (looking across agentview's line of sight) and all three
cameras (late fusion, msrnet.py; with `--fusion attention` the two multi-view models again with attention
across their views, models/fusion.py); each is scored on one held-out test set, compared paired with agentview
alone (difference, 95% interval, exact McNemar p), and drawn on one heatmap grid with its cameras. "Where
agentview fails most" is measured, not eyeballed: the cells of that grid (with enough test demos) where
agentview-only misses most often at 2.25 cm, and every model's misses counted in the same cells.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, cast

import numpy as np

from workbench.analysis.compare import compare, format_comparisons
from workbench.analysis.evaluate import evaluate, load_results, write_results
from workbench.analysis.floor import per_task_mean_results
from workbench.analysis.heatmap import cell_of, heatmap, heatmap_panels, result_cameras
from workbench.analysis.plan import DONE, check_plan
from workbench.analysis.rates import percent_with_interval as pct
from workbench.analysis.scheduler import Job, Resources, run_jobs
from workbench.analysis.seeds import format_seed_differences, pooled, seed_difference, seed_rate, seed_rea_rate
from workbench.errors import WorkbenchError
from workbench.jsonio import write_json

RADII = ("4.5", "2.25")
BASE = "agentview"
CELLS = 5                      # the heatmap grid (5 x 5 over the table)
WORST_CELLS = 3                # how many of agentview-only's worst cells are scored
MIN_CELL_N = 5                 # a cell needs this many test demos to be called a worst cell
AGREEMENT_MIN_N = 20           # cells of at least this many demos enter the seeds' agreement on where misses are


@dataclass(frozen=True)
class ViewModel:
    name: str
    cameras: tuple[str, ...]
    depth: bool = False
    cost: float = 1.0          # training time relative to agentview alone: side by side, the costliest starts first
    fusion: str = "concat"

    @property
    def label(self) -> str:
        return "+".join(self.cameras) + (" + depth" if self.depth else "") + (
            f" ({self.fusion})" if self.fusion != "concat" else "")

    @property
    def planned(self) -> list:
        """Its entry in plan.json (a concatenation model's as it was before fusions had a choice)."""
        return [self.name, list(self.cameras), self.depth] + ([self.fusion] if self.fusion != "concat" else [])


# costs: the cpu profile's measured training times, 545 / 549 / 842 / 1132 s (docs/results.md, views)
MODELS = (
    ViewModel(BASE, ("agentview",)),
    ViewModel("agentview_depth", ("agentview",), depth=True),
    ViewModel("agentview_sideview", ("agentview", "sideview"), cost=1.55),
    ViewModel("all_three", ("agentview", "sideview", "topview"), cost=2.1),
)
STUDY_CAMERAS = ("agentview", "sideview", "topview")


def study_models(fusions: tuple[str, ...] = ()) -> tuple[ViewModel, ...]:
    """The four models, then each multi-view one again with every other fusion asked for (one view has
    nothing to fuse), named <model>_<fusion>."""
    extra = [replace(m, name=f"{m.name}_{f}", fusion=f) for f in dict.fromkeys(fusions) if f != "concat"
             for m in MODELS if len(m.cameras) > 1]
    return MODELS + tuple(extra)


def fusion_partner(model: ViewModel, models: tuple[ViewModel, ...]) -> ViewModel | None:
    """The concatenation model with the same cameras as a model of another fusion."""
    if model.fusion == "concat":
        return None
    return next(m for m in models if m.fusion == "concat" and (m.cameras, m.depth) == (model.cameras, model.depth))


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
    views: dict[str, Any] = {"cameras": STUDY_CAMERAS, "depth": True, "resolution": res}
    if dataset is None:
        dataset = runs / "views.hdf5"
        collect(CollectConfig(counts=(("simple", c.simple),), seed=seed, **views), dataset, workers, progress=progress)
    if test_dataset is None:
        test_dataset = runs / "views-test.hdf5"
        collect(CollectConfig(counts=(("simple", c.test_simple),), seed=seed + TEST_SEED_OFFSET, **views),
                test_dataset, workers, progress=progress)
    from workbench.analysis.evaluate import require_held_out

    require_held_out(dataset, test_dataset)
    return dataset, test_dataset


def cell_misses(results: dict, radius: str = "2.25", min_n: int = MIN_CELL_N,
                cells: int = CELLS) -> dict[tuple[int, int], tuple[int, int]]:
    """(misses, demos) of each cell of the grid that holds at least `min_n` test demos."""
    samples = results["samples"]
    where = cell_of(np.array([s["target_xyz"] for s in samples]), cells)
    miss = np.array([not s["success"][radius] for s in samples])
    out = {}
    for cell in sorted({(int(w[0]), int(w[1])) for w in where if w[0] >= 0}):      # plain ints: they go into JSON
        m = (where[:, 0] == cell[0]) & (where[:, 1] == cell[1])
        if m.sum() >= min_n:
            out[cell] = (int(miss[m].sum()), int(m.sum()))
    return out


def worst_cells(results: dict, radius: str = "2.25", k: int = WORST_CELLS, min_n: int = MIN_CELL_N,
                cells: int = CELLS) -> list[tuple[int, int]]:
    """The `k` cells where this model misses most often (ties: more misses first), of those with `min_n` demos."""
    stats = sorted((-miss / n, -miss, cell) for cell, (miss, n) in cell_misses(results, radius, min_n, cells).items())
    return [c for _, _, c in stats[:k]]


def misses_in(results: dict, chosen: list[tuple[int, int]], radius: str = "2.25", cells: int = CELLS) -> tuple[int, int]:
    """(misses, demos) of a model in the given cells."""
    counts = cell_misses(results, radius, 1, cells)
    # tuple(): cells given as lists (as JSON holds them) count too; cast: mypy's tuple() of a pair loses its length
    inside = [counts.get(cast("tuple[int, int]", c), (0, 0)) for c in set(map(tuple, chosen))]
    return sum(m for m, _ in inside), sum(n for _, n in inside)


def seed_agreement(runs_m: list[dict], radius: str = "2.25") -> float | None:
    """Whether a model's failures have a place: the mean, over pairs of training seeds, of the correlation
    between their cells' miss rates (the same test demos). Near 1, every seed fails in the same cells (a
    failure region); near 0, where a run misses is its own draw, and "its worst cells" name no region."""
    if len(runs_m) < 2:
        return None
    grids = [{c: miss / n for c, (miss, n) in cell_misses(r, radius, AGREEMENT_MIN_N).items()} for r in runs_m]
    shared = sorted(set.intersection(*(set(g) for g in grids)))
    rs = []
    for a in range(len(grids)):
        for b in range(a + 1, len(grids)):
            x, y = np.array([grids[a][c] for c in shared]), np.array([grids[b][c] for c in shared])
            if len(shared) > 2 and x.std() > 0 and y.std() > 0:
                rs.append(float(np.corrcoef(x, y)[0, 1]))
    return float(np.mean(rs)) if rs else None


def sight_errors(results: dict, eye_xy: np.ndarray) -> dict[str, float]:
    """The paper's account of one camera's failure, measured: the RMS of each prediction's table-plane error
    (cm) along the line of sight from the camera (its eye's ground point to the target) and across it. Two cup
    positions that look alike from a camera lie along its line of sight, so a model that fails that way errs
    along it more than across; a crossing view should shrink the along part most."""
    t = np.array([s["target_xyz"][:2] for s in results["samples"]], dtype=float)
    e = np.array([s["pred_tcp_xyz"][:2] for s in results["samples"]], dtype=float) - t
    u = (t - eye_xy) / np.linalg.norm(t - eye_xy, axis=1, keepdims=True)
    along, across = (e * u).sum(1), e[:, 0] * -u[:, 1] + e[:, 1] * u[:, 0]
    return {"along_cm": float(100 * np.sqrt((along ** 2).mean())), "across_cm": float(100 * np.sqrt((across ** 2).mean()))}


def run_folder(runs: Path, model: ViewModel, seed: int, k: int) -> Path:
    """Where training seed `seed + k` of a model lives: the first seed in runs/<model>, as before there were seeds."""
    return runs / (model.name if k == 0 else f"{model.name}-seed{seed + k}")


def run_views(runs: Path, profile: str, dataset: Path | None = None, test_dataset: Path | None = None,
              seed: int = 0, epochs: int | None = None, workers: int = 1, progress: bool = True, log=print,
              force: bool = False, resources: Resources | None = None, train_seeds: int = 1,
              fusions: tuple[str, ...] = ()) -> dict:
    """Train (resumably) and evaluate the four view models (and the multi-view ones with each of `fusions`),
    each with `train_seeds` training seeds (seed, seed + 1, ...; the data are the same); writes views.json,
    views.md and the heatmaps. Asking for more seeds or fusions than a finished study has trains only the new
    runs."""
    from workbench.train.profiles import get_profile
    from workbench.train.trainer import TrainConfig, dataset_fingerprint

    epochs = get_profile(profile).epochs_for_study(epochs)
    if train_seeds < 1:
        raise WorkbenchError(f"--train-seeds must be at least 1, got {train_seeds}")
    from workbench.models.fusion import check_fusion

    for f in fusions:
        check_fusion(f)
    models = study_models(fusions)
    resources = resources or Resources()
    resources.validate()
    runs.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    dataset, test_dataset = ensure_view_datasets(runs, dataset, test_dataset, profile, seed, workers, progress)
    plan = {"study": "views", "profile": profile, "recipe": get_profile(profile).recipe.to_dict(), "epochs": epochs,
            "seed": seed, "dataset": dataset_fingerprint(dataset), "test_dataset": dataset_fingerprint(test_dataset),
            "models": [m.planned for m in models]}
    owned = [runs / m.name for m in models] + [p for m in models for p in runs.glob(f"{m.name}-seed*")]
    check_plan(runs, plan, force, owned + [runs / "floor"], grows=("models",))
    folders = {(m.name, k): run_folder(runs, m, seed, k) for m in models for k in range(train_seeds)}
    jobs = [Job(folders[m.name, k].name,
                TrainConfig(dataset=str(dataset), out=str(folders[m.name, k]), cameras=m.cameras, depth=m.depth,
                            fusion=m.fusion, scenes="simple", profile=profile, seed=seed + k, epochs=epochs),
                what=f"{m.name} (MSRnet on {m.label}, simple scenes, seed {seed + k})", cost=m.cost)
            for k in range(train_seeds) for m in models]
    run_jobs(jobs, resources, progress, log)
    results: dict[str, list[dict]] = {m.name: [] for m in models}
    for m in models:
        for k in range(train_seeds):
            folder = folders[m.name, k] / "eval_heldout_simple"
            if not (folder / "results.json").exists():
                log(f"[views] evaluating {folders[m.name, k].name} on the held-out test set")
                write_results(evaluate(folders[m.name, k] / "best.pt", test_dataset, "all", "simple"), folder)
            results[m.name].append(load_results(folder / "results.json"))
    floor_dir = runs / "floor" / "eval_heldout_simple"
    if not (floor_dir / "results.json").exists():
        write_results(per_task_mean_results(dataset, "simple", test_dataset, "all", "simple"), floor_dir)
    floor = load_results(floor_dir / "results.json")
    index = summarise(runs, results, floor, profile, dataset, test_dataset, folders, models)
    index["wall_s_this_call"] = time.perf_counter() - t0
    write_json(runs / "views.json", index)
    (runs / "views.md").write_text(format_views(index))
    index["wrote"] = write_figures(runs, results, models)
    return index


def _share(miss: int, seeds: int, base_miss: int, base_seeds: int) -> float | None:
    """A model's misses per run in the chosen cells, as a fraction of agentview alone's misses per run."""
    return (miss / seeds) / (base_miss / base_seeds) if base_miss else None


def summarise(runs: Path, results: dict[str, list[dict]], floor: dict, profile: str, dataset: Path,
              test_dataset: Path, folders: dict[tuple[str, int], Path], models: tuple[ViewModel, ...] = MODELS) -> dict:
    """Rates (over the training seeds), paired differences against agentview alone, and misses in agentview's
    worst cells: chosen from and counted over all seeds, and (with several seeds) chosen on the first seed and
    counted on the others, which the choice has not seen (the pooled count favours every other model a little:
    agentview's worst cells are partly its bad luck). A model of another fusion is also compared with the
    concatenation model of its cameras, seed against seed: at a seed both start from the same weights."""
    import json

    seeds = len(results[BASE])
    base_all = pooled(results[BASE])
    chosen = worst_cells(base_all)
    base_miss, _ = misses_in(base_all, chosen)
    held = worst_cells(results[BASE][0]) if seeds > 1 else []
    eye = np.array(next(c for c in result_cameras(results[BASE][0]) if c["name"] == BASE)["eye"][:2], dtype=float)
    base_held = misses_in(pooled(results[BASE][1:]), held)[0] if seeds > 1 else 0
    rows = []
    for m in models:
        runs_m = results[m.name]
        dones = [json.loads((folders[m.name, k] / DONE).read_text()) for k in range(len(runs_m))
                 if (folders[m.name, k] / DONE).exists()]
        epochs = (runs_m[0]["model"].get("recipe") or {}).get("epochs")
        all_m = pooled(runs_m)
        miss, n = misses_in(all_m, chosen)
        walls = [d["wall_s"] for d in dones if d.get("wall_s")]
        wall = float(np.mean(walls)) if walls else None
        demos = dones[0].get("train_demos") if dones else None
        row = {"model": m.name, "label": m.label, "cameras": list(m.cameras), "depth": m.depth, "seeds": len(runs_m),
               "pre_rate": {r: (runs_m[0]["overall"]["pre_rate"][r] if seeds == 1 else seed_rate(runs_m, r))
                            for r in RADII},
               "rea_rate": runs_m[0]["overall"]["rea_rate"] if seeds == 1 else seed_rea_rate(runs_m),
               "worst_cells": {"misses": miss, "n": n, "share_of_agentview": _share(miss, len(runs_m), base_miss, seeds)},
               "fusion": m.fusion, "sight_errors": sight_errors(all_m, eye), "train_wall_s": wall, "train_demos": demos,
               "train_samples_per_s": (epochs * demos / wall) if wall and epochs and demos else None,
               "results": [str((folders[m.name, k] / "eval_heldout_simple" / "results.json").relative_to(runs))
                           for k in range(len(runs_m))]}
        if seeds > 1:
            hm, hn = misses_in(pooled(runs_m[1:]), held)
            row["worst_cells_held_out"] = {"misses": hm, "n": hn,
                                           "share_of_agentview": _share(hm, len(runs_m) - 1, base_held, seeds - 1)}
            row["seed_agreement"] = seed_agreement(runs_m)
        rows.append(row)
    pairs = [(m.name, m.label, BASE, "agentview only") for m in models[1:]]
    pairs += [(m.name, m.label, p.name, p.label) for m in models if (p := fusion_partner(m, models))]
    first = [compare(results[a][0], results[b][0], r, la, lb) for a, la, b, lb in pairs for r in RADII]
    index = {"study": "views", "profile": profile, "dataset": str(dataset), "test_dataset": str(test_dataset),
             "train_seeds": seeds,
             "worst_cells": {"radius": "2.25", "cells": [list(c) for c in chosen], "grid": CELLS,
                             "agentview_misses": base_miss},
             "rows": rows, "floor": {r: floor["overall"]["pre_rate"][r] for r in RADII}, "comparisons": first}
    if seeds > 1:
        index["worst_cells_held_out"] = {"cells": [list(c) for c in held], "agentview_misses": base_held}
        index["seed_comparisons"] = [seed_difference(results[a], results[b], r, la, lb)
                                     for a, la, b, lb in pairs for r in RADII]
    return index


_AND_FUSIONS = " (and each model of another fusion against the concatenation of its cameras, seed against seed)"


def format_views(index: dict) -> str:
    n = index["rows"][0]["pre_rate"]["4.5"]["n"] if index["rows"] else 0
    seeds = index.get("train_seeds", 1)
    fused = any(r.get("fusion", "concat") != "concat" for r in index["rows"])
    wc = index["worst_cells"]
    cells = ", ".join(f"({i},{j})" for i, j in wc["cells"])
    over = (f", each model trained with {seeds} seeds: rates are the mean over seeds, intervals resample the runs "
            "and the test demos" if seeds > 1 else "")
    lines = [f"### Views: MSRnet ({index['profile']} profile) by camera and depth, simple scenes, held-out test set "
             f"{Path(index['test_dataset']).name} (n = {n}{over})", "",
             f"Worst cells: the {len(wc['cells'])} cells of the {wc['grid']}x{wc['grid']} heatmap grid (x index, "
             f"y index) where agentview alone misses most at 2.25 cm{' over its seeds' if seeds > 1 else ''}: "
             f"{cells or 'none'}."]
    held = index.get("worst_cells_held_out")
    if held:
        lines.append(f"Held-out cells: chosen on agentview's first seed alone, "
                     f"{', '.join(f'({i},{j})' for i, j in held['cells'])}, and counted on the other seeds only.")
        lines.append(f"Seeds agree on where: the mean correlation, over pairs of seeds, of the miss rates (2.25 cm) "
                     f"of the cells with at least {AGREEMENT_MIN_N} test demos; near 0, a run's worst cells are its "
                     "own draw, not a failure region.")
    lines.append("Error along / across agentview's sight: the RMS of the predictions' table-plane error along the line "
                 "from agentview's eye to each target and across it (the paper's failure, two cup positions on one "
                 "line of sight, is error along it).")
    head = "| model | Pre-rate(4.5) % | Pre-rate(2.25) % | Rea-rate % | misses in the worst cells (2.25) | vs agentview's |"
    rule = "|---|---|---|---|---|---|"
    if held:
        head, rule = head + " held-out cells | vs agentview's | seeds agree on where (r) |", rule + "---|---|---:|"
    lines += ["", head + " error along / across agentview's sight (RMS cm) | training (s) | training samples/s |",
              rule + "---|---|---|"]
    for r in index["rows"]:
        cols = [r["label"], pct(r["pre_rate"]["4.5"]), pct(r["pre_rate"]["2.25"]), pct(r["rea_rate"])]
        for key in ("worst_cells", "worst_cells_held_out")[:2 if held else 1]:
            w = r[key]
            cols += [f"{w['misses']}/{w['n']}",
                     "-" if w["share_of_agentview"] is None else f"{w['share_of_agentview']:.2f}x"]
        if held:
            cols.append("-" if r.get("seed_agreement") is None else f"{r['seed_agreement']:+.2f}")
        se = r.get("sight_errors")
        cols += ["-" if not se else f"{se['along_cm']:.2f} / {se['across_cm']:.2f}",
                 "-" if r["train_wall_s"] is None else f"{r['train_wall_s']:.0f}",
                 "-" if r["train_samples_per_s"] is None else f"{r['train_samples_per_s']:.1f}"]
        lines.append("| " + " | ".join(cols) + " |")
    fl = index["floor"]
    lines.append(f"| per-task-mean floor | {pct(fl['4.5'])} | {pct(fl['2.25'])} | " + " | ".join(
        ["-"] * (len(cols) - 3)) + " |")
    if seeds > 1:
        lines += ["", f"Against agentview alone{_AND_FUSIONS if fused else ''} over the {seeds} training seeds (the "
                  "same test demos; the interval resamples each model's runs and the demos, so it holds for the "
                  "recipe, not one run):", "",
                  format_seed_differences(index["seed_comparisons"]), "",
                  "The first seed alone, paired on the same test demos (McNemar counts the demos' chance only):"]
    else:
        lines += ["", f"Paired against agentview alone{_AND_FUSIONS if fused else ''}, on the same test demos:"]
    lines += ["", format_comparisons(index["comparisons"])]
    if seeds > 1:
        lines += ["", "Per seed, Pre-rate(2.25) %: " + "; ".join(
            f"{r['label']} " + ", ".join(f"{100 * x:.1f}" for x in r["pre_rate"]["2.25"]["per_seed"])
            for r in index["rows"])]
    return "\n".join(lines) + "\n"


def write_figures(runs: Path, results: dict[str, list[dict]], models: tuple[ViewModel, ...] = MODELS) -> list[str]:
    """One heatmap per model (both radii; its first seed) and the side-by-side panels on one grid (all seeds'
    tries pooled in each cell)."""
    out = []
    for m in models:
        out.append(heatmap(runs / m.name / "eval_heldout_simple" / "results.json", runs / f"heatmap_{m.name}.png"))
    seeds = len(results[BASE])
    labels = [m.label + (f" ({seeds} seeds)" if seeds > 1 else "") for m in models]
    out.append(heatmap_panels([pooled(results[m.name]) for m in models], labels, runs / "views_heatmaps.png"))
    return [str(p) for p in out]
