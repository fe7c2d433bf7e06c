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

from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path

import numpy as np

from workbench.analysis.eval.results import load_results
from workbench.analysis.report.heatmap import heatmap, heatmap_panels, result_cameras
from workbench.analysis.report.markdown import md_table
from workbench.analysis.stats.compare import compare, format_comparisons
from workbench.analysis.stats.seeds import format_seed_differences, pooled, seed_difference, seed_rate, seed_rea_rate
from workbench.analysis.studies.cells import AGREEMENT_MIN_N, CELLS, RADIUS, misses_in, seed_agreement, sight_errors, worst_cells
from workbench.analysis.studies.plan import DONE, done_record
from workbench.analysis.studies.profile_collections import Collections, StudyData
from workbench.analysis.studies.scheduler import Job, Resources
from workbench.analysis.studies.study import Evaluation, Plan, StudyRun, checkpoint_evaluation, run_study, start_study
from workbench.errors import WorkbenchError
from workbench.jsonio import write_json
from workbench.rates import percent_with_interval as pct
from workbench.scenes.catalogue import PAPER_CAMERA
from workbench.tasks import PAPER_RADIUS_KEYS

BASE = PAPER_CAMERA            # the model every other is compared with: the paper's one camera alone
EVAL = "eval_heldout_simple"   # each run's folder of its results on the held-out set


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


# costs: the training times of the cpu profile's runs, relative to agentview alone (docs/views-study.md); the
# names are the run folders' (and plan.json's), which name the cameras
MODELS = (
    ViewModel(BASE, (PAPER_CAMERA,)),
    ViewModel("agentview_depth", (PAPER_CAMERA,), depth=True),
    ViewModel("agentview_sideview", (PAPER_CAMERA, "sideview"), cost=1.55),
    ViewModel("all_three", (PAPER_CAMERA, "sideview", "topview"), cost=2.1),
)
STUDY_CAMERAS = (PAPER_CAMERA, "sideview", "topview")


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


def views_data(c: Collections) -> StudyData:
    """What the views study collects at a profile, when not given: every study camera, with depth."""
    return StudyData(c.views, c.views_test, c.resolution, ("views.hdf5", "views-test.hdf5"), STUDY_CAMERAS, depth=True)


def run_folder(runs: Path, model: ViewModel, seed: int, k: int) -> Path:
    """Where training seed `seed + k` of a model lives: the first seed in runs/<model>, as before there were seeds."""
    return runs / (model.name if k == 0 else f"{model.name}-seed{seed + k}")


@dataclass
class ViewsStudy:
    """The view models, each with `train_seeds` training seeds on the same data, scored on one held-out set."""
    ctx: StudyRun
    models: tuple[ViewModel, ...] = MODELS
    train_seeds: int = 1
    tag = "reproduce"

    @cached_property
    def folders(self) -> dict[tuple[str, int], Path]:
        return {(m.name, k): run_folder(self.ctx.runs, m, self.ctx.seed, k) for m in self.models
                for k in range(self.train_seeds)}

    def plans(self) -> list[Plan]:
        ctx, runs = self.ctx, self.ctx.runs
        settings = {"study": "views", **ctx.plan_settings(), "models": [m.planned for m in self.models]}
        owned = [runs / m.name for m in self.models] + [p for m in self.models for p in runs.glob(f"{m.name}-seed*")]
        return [Plan(runs, settings, owned + [runs / "floor"], grows=("models",))]

    def jobs(self) -> list[Job]:
        from workbench.train.config import TrainConfig

        ctx = self.ctx
        return [Job(self.folders[m.name, k].name,
                    TrainConfig(dataset=str(ctx.dataset), out=str(self.folders[m.name, k]), cameras=m.cameras,
                                depth=m.depth, fusion=m.fusion, scenes="simple", profile=ctx.profile, seed=ctx.seed + k,
                                epochs=ctx.epochs),
                    what=f"{m.name} (MSRnet on {m.label}, simple scenes, seed {ctx.seed + k})", cost=m.cost)
                for k in range(self.train_seeds) for m in self.models]

    def evaluations(self) -> list[Evaluation]:
        """Every run on the held-out set, then the per-task-mean floor on it."""
        ctx = self.ctx
        runs = [checkpoint_evaluation(self.folders[m.name, k], ctx.test_dataset, "all", "simple", EVAL,
                                      f"[views] evaluating {self.folders[m.name, k].name} on the held-out test set")
                for m in self.models for k in range(self.train_seeds)]
        return runs + [ctx.floor_evaluation(ctx.test_dataset, "all", "simple", ctx.runs / "floor" / EVAL)]

    def report(self, trained: dict[str, float]) -> dict:
        """views.json, views.md and the heatmaps."""
        ctx = self.ctx
        results = {m.name: [load_results(self.folders[m.name, k] / EVAL / "results.json") for k in range(self.train_seeds)]
                   for m in self.models}
        floor = load_results(ctx.runs / "floor" / EVAL / "results.json")
        index = summarise(ctx.runs, results, floor, ctx.profile, ctx.dataset, ctx.test_dataset, self.folders, self.models)
        index["wall_s_this_call"] = ctx.elapsed()
        write_json(ctx.runs / "views.json", index)
        (ctx.runs / "views.md").write_text(format_views(index))
        index["wrote"] = write_figures(ctx.runs, results, self.models)
        return index


def run_views(runs: Path, profile: str, dataset: Path | None = None, test_dataset: Path | None = None,
              seed: int = 0, epochs: int | None = None, workers: int = 1, progress: bool = True, log=print,
              force: bool = False, resources: Resources | None = None, train_seeds: int = 1,
              fusions: tuple[str, ...] = ()) -> dict:
    """Train (resumably) and evaluate the four view models (and the multi-view ones with each of `fusions`),
    each with `train_seeds` training seeds (seed, seed + 1, ...; the data are the same); writes views.json,
    views.md and the heatmaps. Asking for more seeds or fusions than a finished study has trains only the new
    runs."""
    from workbench.models.fusion import check_fusion

    if train_seeds < 1:
        raise WorkbenchError(f"--train-seeds must be at least 1, got {train_seeds}")
    for f in fusions:
        check_fusion(f)
    resources = resources or Resources()
    ctx = start_study(runs, profile, views_data, dataset, test_dataset, seed, epochs, workers, progress, log, force,
                      resources)
    return run_study(ViewsStudy(ctx, study_models(fusions), train_seeds), resources)


def _share(miss: int, seeds: int, base_miss: int, base_seeds: int) -> float | None:
    """A model's misses per run in the chosen cells, as a fraction of agentview alone's misses per run."""
    return (miss / seeds) / (base_miss / base_seeds) if base_miss else None


def _row(m: ViewModel, runs_m: list[dict], folders: list[Path], runs: Path, chosen: list[tuple[int, int]],
         base_miss: int, seeds: int, eye: np.ndarray) -> dict:
    """One model's row: its rates, its misses in agentview's worst cells, its sight errors and training time."""
    dones = [done_record(f) for f in folders if (f / DONE).exists()]
    epochs = (runs_m[0]["model"].get("recipe") or {}).get("epochs")
    all_m = pooled(runs_m)
    miss, n = misses_in(all_m, chosen)
    walls = [d["wall_s"] for d in dones if d.get("wall_s")]
    wall = float(np.mean(walls)) if walls else None
    demos = dones[0].get("train_demos") if dones else None
    return {"model": m.name, "label": m.label, "cameras": list(m.cameras), "depth": m.depth, "seeds": len(runs_m),
            "pre_rate": {r: (runs_m[0]["overall"]["pre_rate"][r] if seeds == 1 else seed_rate(runs_m, r))
                         for r in PAPER_RADIUS_KEYS},
            "rea_rate": runs_m[0]["overall"]["rea_rate"] if seeds == 1 else seed_rea_rate(runs_m),
            "worst_cells": {"misses": miss, "n": n, "share_of_agentview": _share(miss, len(runs_m), base_miss, seeds)},
            "fusion": m.fusion, "sight_errors": sight_errors(all_m, eye), "train_wall_s": wall, "train_demos": demos,
            "train_samples_per_s": (epochs * demos / wall) if wall and epochs and demos else None,
            "results": [str((f / EVAL / "results.json").relative_to(runs)) for f in folders]}


def summarise(runs: Path, results: dict[str, list[dict]], floor: dict, profile: str, dataset: Path,
              test_dataset: Path, folders: dict[tuple[str, int], Path], models: tuple[ViewModel, ...] = MODELS) -> dict:
    """Rates (over the training seeds), paired differences against agentview alone, and misses in agentview's
    worst cells: chosen from and counted over all seeds, and (with several seeds) chosen on the first seed and
    counted on the others, which the choice has not seen (the pooled count favours every other model a little:
    agentview's worst cells are partly its bad luck). A model of another fusion is also compared with the
    concatenation model of its cameras, seed against seed: at a seed both start from the same weights."""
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
        row = _row(m, runs_m, [folders[m.name, k] for k in range(len(runs_m))], runs, chosen, base_miss, seeds, eye)
        if seeds > 1:
            hm, hn = misses_in(pooled(runs_m[1:]), held)
            row["worst_cells_held_out"] = {"misses": hm, "n": hn,
                                           "share_of_agentview": _share(hm, len(runs_m) - 1, base_held, seeds - 1)}
            row["seed_agreement"] = seed_agreement(runs_m)
        rows.append(row)
    pairs = [(m.name, m.label, BASE, f"{BASE} only") for m in models[1:]]
    pairs += [(m.name, m.label, p.name, p.label) for m in models if (p := fusion_partner(m, models))]
    first = [compare(results[a][0], results[b][0], r, la, lb) for a, la, b, lb in pairs for r in PAPER_RADIUS_KEYS]
    index = {"study": "views", "profile": profile, "dataset": str(dataset), "test_dataset": str(test_dataset),
             "train_seeds": seeds,
             "worst_cells": {"radius": RADIUS, "cells": [list(c) for c in chosen], "grid": CELLS,
                             "agentview_misses": base_miss},
             "rows": rows, "floor": {r: floor["overall"]["pre_rate"][r] for r in PAPER_RADIUS_KEYS}, "comparisons": first}
    if seeds > 1:
        index["worst_cells_held_out"] = {"cells": [list(c) for c in held], "agentview_misses": base_held}
        index["seed_comparisons"] = [seed_difference(results[a], results[b], r, la, lb)
                                     for a, la, b, lb in pairs for r in PAPER_RADIUS_KEYS]
    return index


_AND_FUSIONS = " (and each model of another fusion against the concatenation of its cameras, seed against seed)"


def _views_table(index: dict, held: bool) -> str:
    """The models' table: rates, misses in the worst cells (and the held-out cells), sight errors, training."""
    head = ["model", *(f"Pre-rate({r}) %" for r in PAPER_RADIUS_KEYS), "Rea-rate %",
            f"misses in the worst cells ({RADIUS})", "vs agentview's"]
    align = "l" * len(head)
    if held:
        head += ["held-out cells", "vs agentview's", "seeds agree on where (r)"]
        align += "llr"
    head += ["error along / across agentview's sight (RMS cm)", "training (s)", "training samples/s"]
    body = []
    for r in index["rows"]:
        cols = [r["label"], *(pct(r["pre_rate"][k]) for k in PAPER_RADIUS_KEYS), pct(r["rea_rate"])]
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
        body.append(cols)
    fl = index["floor"]
    floor = ["per-task-mean floor", *(pct(fl[k]) for k in PAPER_RADIUS_KEYS)]
    body.append(floor + ["-"] * (len(head) - len(floor)))
    return md_table(head, body, align)


def format_views(index: dict) -> str:
    n = index["rows"][0]["pre_rate"][PAPER_RADIUS_KEYS[0]]["n"] if index["rows"] else 0
    seeds = index.get("train_seeds", 1)
    fused = any(r.get("fusion", "concat") != "concat" for r in index["rows"])
    wc = index["worst_cells"]
    cells = ", ".join(f"({i},{j})" for i, j in wc["cells"])
    over = (f", each model trained with {seeds} seeds: rates are the mean over seeds, intervals resample the runs "
            "and the test demos" if seeds > 1 else "")
    lines = [f"### Views: MSRnet ({index['profile']} profile) by camera and depth, simple scenes, held-out test set "
             f"{Path(index['test_dataset']).name} (n = {n}{over})", "",
             f"Worst cells: the {len(wc['cells'])} cells of the {wc['grid']}x{wc['grid']} heatmap grid (x index, "
             f"y index) where agentview alone misses most at {RADIUS} cm{' over its seeds' if seeds > 1 else ''}: "
             f"{cells or 'none'}."]
    held = index.get("worst_cells_held_out")
    if held:
        lines.append(f"Held-out cells: chosen on agentview's first seed alone, "
                     f"{', '.join(f'({i},{j})' for i, j in held['cells'])}, and counted on the other seeds only.")
        lines.append(f"Seeds agree on where: the mean correlation, over pairs of seeds, of the miss rates ({RADIUS} cm) "
                     f"of the cells with at least {AGREEMENT_MIN_N} test demos; near 0, a run's worst cells are its "
                     "own draw, not a failure region.")
    lines.append("Error along / across agentview's sight: the RMS of the predictions' table-plane error along the line "
                 "from agentview's eye to each target and across it (the paper's failure, two cup positions on one "
                 "line of sight, is error along it).")
    lines += ["", _views_table(index, bool(held))]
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
        strict = PAPER_RADIUS_KEYS[-1]
        lines += ["", f"Per seed, Pre-rate({strict}) %: " + "; ".join(
            f"{r['label']} " + ", ".join(f"{100 * x:.1f}" for x in r["pre_rate"][strict]["per_seed"])
            for r in index["rows"])]
    return "\n".join(lines) + "\n"


def write_figures(runs: Path, results: dict[str, list[dict]], models: tuple[ViewModel, ...] = MODELS) -> list[str]:
    """One heatmap per model (both radii; its first seed) and the side-by-side panels on one grid (all seeds'
    tries pooled in each cell)."""
    out = []
    for m in models:
        out.append(heatmap(runs / m.name / EVAL / "results.json", runs / f"heatmap_{m.name}.png"))
    seeds = len(results[BASE])
    labels = [m.label + (f" ({seeds} seeds)" if seeds > 1 else "") for m in models]
    out.append(heatmap_panels([pooled(results[m.name]) for m in models], labels, runs / "views_heatmaps.png"))
    return [str(p) for p in out]
