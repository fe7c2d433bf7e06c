"""`workbench reproduce`: every training and evaluation that the paper's Tables I-III need (analysis/grid.py),
resumably, through the one study pipeline (analysis/study.py).

Every row is scored twice: on the dataset's own 80/10/10 test split (the paper's size: the faithful row) and on a
held-out test set collected with another seed, large enough for intervals of about +-5 points, on which the
paper's claims are tested as paired comparisons. Each table also carries its floor (the per-task-mean
predictor) and its ceiling (the labels in closed loop). A profile may train another backbone in a row (the cpu
profile's VGG16 row is pooled, with BatchNorm: `Profile.table_backbones`), recorded in the plan and in the row's
config.json. The data-scaling study, where the profile has one, runs inside the grid and shares its workers.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property, partial
from pathlib import Path

from workbench.analysis.eval.results import load_results
from workbench.analysis.report.tables import row_label
from workbench.analysis.stats.compare import combine, compare
from workbench.analysis.studies.grid import CLAIMS, ROWS, RUNS, training_cost
from workbench.analysis.studies.profile_collections import COLLECT, Collections, StudyData
from workbench.analysis.studies.scaling import ScalingStudy, check_counts
from workbench.analysis.studies.scheduler import Job, Resources, run_jobs
from workbench.analysis.studies.study import Evaluation, Plan, StudyRun, checkpoint_evaluation, run_study, start_study
from workbench.jsonio import write_json
from workbench.tasks import PAPER_RADIUS_KEYS

SCENES = ("simple", "complex")


def grid_data(c: Collections) -> StudyData:
    """What the grid collects at a profile, when not given: cm.hdf5 and test.hdf5, the paper's camera."""
    return StudyData(c.grid, c.grid_test, c.resolution)


def grid_size(dataset: Path, profile: str) -> int | None:
    """Simple demos per task the grid trains on: the profile's, or all of a smaller given collection."""
    from workbench.train.data import slots_per_stratum

    want = COLLECT[profile].grid_simple
    held = [n for (_, scene), n in slots_per_stratum(dataset, "simple").items()]
    return want if want is not None and held and min(held) >= want else None


def grid_jobs(runs: Path, dataset: Path, profile: str, seed: int, epochs: int | None,
              pretrained: dict[str, Path]) -> list[Job]:
    """The grid's eight trainings, each with its estimated cost (side by side, the longest start first)."""
    from workbench.train.config import TrainConfig
    from workbench.train.data import slots_per_stratum
    from workbench.train.profiles import finetune_overrides, get_profile

    prof = get_profile(profile)
    grid_simple = grid_size(dataset, profile)
    tune = finetune_overrides(prof.recipe)
    held = {scenes: min(slots_per_stratum(dataset, scenes).values() or [0]) for scenes in SCENES}
    jobs = []
    for run in RUNS:
        backbone = prof.table_backbone(run.backbone)
        cfg = TrainConfig(dataset=str(dataset), out=str(runs / run.name), variant=run.variant, backbone=backbone,
                          **(tune if run.init_from else {}), task=run.task, scenes=run.scenes, profile=profile,
                          epochs=epochs, seed=seed,
                          init_from=str(runs / run.init_from / "best.pt") if run.init_from else None,
                          pretrained=None if run.init_from or backbone not in pretrained
                          else str(pretrained[backbone]),
                          demos_per_task=grid_simple if run.scenes == "simple" else None)
        what = f"{run.name} ({run.variant}, {backbone}, scenes={run.scenes}" + (f", task={run.task}" if run.task else "")
        per_task = (grid_simple or held["simple"]) if run.scenes == "simple" else held["complex"]
        jobs.append(Job(run.name, cfg, after=run.init_from, what=what + ")", cost=training_cost(run, backbone, per_task)))
    return jobs


def _train_grid(runs: Path, dataset: Path, profile: str, seed: int, epochs: int | None, pretrained: dict[str, Path],
                progress: bool, log, resources: Resources) -> dict[str, float]:
    """The grid's trainings alone, in one pool (benchmarks/grid_parallel.py times them); name -> wall time (s)."""
    return run_jobs(grid_jobs(runs, dataset, profile, seed, epochs, pretrained), resources, progress, log)


@dataclass
class GridStudy:
    """Tables I-III as a study: its plan, its trainings (and the scaling study's), every row on both test sets
    with the floor and the ceiling, and the report (reproduce.json, tables.md, the figures)."""
    ctx: StudyRun
    pretrained: dict[str, Path] = field(default_factory=dict)   # backbone -> its ImageNet file
    closed_loop: bool = False
    scaling_counts: tuple[int, ...] | None = None                # None: the profile's, as far as the collection reaches
    tag = "reproduce"

    @cached_property
    def grid_simple(self) -> int | None:
        return grid_size(self.ctx.dataset, self.ctx.profile)

    @cached_property
    def counts(self) -> tuple[int, ...]:
        """The scaling study's demos per task (empty: none)."""
        if self.scaling_counts is not None:
            return tuple(self.scaling_counts)
        from workbench.train.data import slots_per_stratum

        held = min([n for (_, scene), n in slots_per_stratum(self.ctx.dataset, "simple").items()] or [0])
        return tuple(n for n in COLLECT[self.ctx.profile].scaling if n <= held)

    @cached_property
    def scaling(self) -> ScalingStudy | None:
        """The data-scaling study in runs/scaling; the count the grid trains on reuses the grid's MSRnet."""
        if not self.counts:
            return None
        reuse = {self.grid_simple: self.ctx.runs / "msrnet"} if self.grid_simple else None
        return ScalingStudy(replace(self.ctx, runs=self.ctx.runs / "scaling"), list(self.counts), reuse=reuse)

    def plans(self) -> list[Plan]:
        """The grid's plan, then the scaling study's (in runs/scaling), which checks its own."""
        from workbench.train.profiles import finetune_overrides, get_profile

        ctx, prof = self.ctx, get_profile(self.ctx.profile)
        if self.counts:
            check_counts(ctx.dataset, list(self.counts))       # as asked, before any plan is recorded
        settings = ctx.plan_settings() | {"pretrained": {k: str(v) for k, v in sorted(self.pretrained.items())},
                                         "grid_simple": self.grid_simple, "finetune": finetune_overrides(prof.recipe),
                                         **({"backbones": subs} if (subs := prof.table_backbones) else {})}
        owned = [ctx.runs / r.name for r in RUNS] + [ctx.runs / n for n in ("scaling", "floor", "ceiling")]
        return [Plan(ctx.runs, settings, owned)] + (self.scaling.plans() if self.scaling else [])

    def jobs(self) -> list[Job]:
        """The scaling study's trainings and the grid's in one pool."""
        ctx = self.ctx
        grid = grid_jobs(ctx.runs, ctx.dataset, ctx.profile, ctx.seed, ctx.epochs, self.pretrained)
        return (self.scaling.jobs() if self.scaling else []) + grid

    @cached_property
    def scored(self) -> dict[str, dict[str, Evaluation]]:
        """Test set -> row key (run/scenes, floor/scenes, ceiling/scenes) -> its evaluation, in the order made."""
        from workbench.analysis.eval.closed_loop import label_ceiling

        ctx = self.ctx
        sets = {"heldout": (ctx.test_dataset, "all"), "cm": (ctx.dataset, "test")}    # the held-out set, the own split
        wanted = sorted({(run, scenes) for rows in ROWS.values() for run, scenes in rows.values()})
        out: dict[str, dict[str, Evaluation]] = {}
        for key, (path, split) in sets.items():
            rows: dict[str, Evaluation] = {}
            out[key] = rows
            for run, scenes in wanted:
                rows[f"{run}/{scenes}"] = checkpoint_evaluation(
                    ctx.runs / run, path, split, scenes, f"eval_{key}_{scenes}",
                    f"[reproduce] evaluating {run} on {key} {split}/{scenes}", self.closed_loop)
            for scenes in SCENES:
                rows[f"floor/{scenes}"] = ctx.floor_evaluation(path, split, scenes, ctx.runs / "floor" / f"eval_{key}_{scenes}",
                                                               self.grid_simple, self.closed_loop)
                rows[f"ceiling/{scenes}"] = Evaluation(
                    ctx.runs / "ceiling" / f"eval_{key}_{scenes}", partial(label_ceiling, path, split, scenes),
                    f"[reproduce] ceiling: the labels in closed loop on {key} {split}/{scenes}")
        return out

    def evaluations(self) -> list[Evaluation]:
        grid = [e for rows in self.scored.values() for e in rows.values()]
        return grid + (self.scaling.evaluations() if self.scaling else [])

    def report(self, trained: dict[str, float]) -> dict:
        """reproduce.json (the tables' index), the scaling study's files, tables.md and the figures."""
        ctx = self.ctx
        evals = {key: {row: str(e.path.relative_to(ctx.runs)) for row, e in rows.items()} for key, rows in self.scored.items()}
        index: dict = {"profile": ctx.profile, "dataset": str(ctx.dataset), "test_dataset": str(ctx.test_dataset),
                       "tables": {t: {label: {k: evals[k][f"{run}/{scenes}"] for k in evals}
                                      for label, (run, scenes) in rows.items()} for t, rows in ROWS.items()},
                       "floor": {k: {s: evals[k][f"floor/{s}"] for s in SCENES} for k in evals},
                       "ceiling": {k: {s: evals[k][f"ceiling/{s}"] for s in SCENES} for k in evals},
                       "comparisons": paired_claims(ctx.runs, evals), "train_wall_s": trained}
        if self.scaling:
            sc = self.scaling.report(trained)
            index["scaling"] = "scaling/scaling.json"
            index["train_wall_s"] |= {f"scaling_{r['demos_per_task']}": r["train_wall_s"] for r in sc["rows"]}
        index["wall_s_this_call"] = ctx.elapsed()
        write_json(ctx.runs / "reproduce.json", index)
        index["wrote"] = write_report(ctx.runs, index)
        return index


def paired_claims(runs: Path, evals: dict, key: str = "heldout") -> list[dict]:
    """The paper's claims as paired comparisons on one test set, at both radii."""
    rows = []
    for label_a, runs_a, label_b, runs_b, scenes in CLAIMS:
        def results(names):
            parts = [load_results(runs / evals[key][f"{n}/{scenes}"]) for n in names]
            return parts[0] if len(parts) == 1 else combine(parts)

        a, b = results(runs_a), results(runs_b)
        for radius in PAPER_RADIUS_KEYS:
            rows.append(compare(a, b, radius, row_label(label_a, a), row_label(label_b, b)))
    return rows


def reproduce(runs: Path, profile: str, dataset: Path | None = None, workers: int = 1, seed: int = 0,
              epochs: int | None = None, closed_loop: bool = False, progress: bool = True,
              pretrained: dict[str, Path] | None = None, log=print, test_dataset: Path | None = None,
              scaling: tuple[int, ...] | None = None, force: bool = False,
              resources: Resources | None = None) -> dict:
    """Train and evaluate the grid into `runs/`; writes `runs/reproduce.json` (the tables' index). A finished run
    (its `done.json`) and a written evaluation are not repeated; a runs folder of another plan is refused.

    `pretrained` maps a backbone name to its ImageNet file, used by every run of that backbone that does
    not start from another run (the paper initialises from ImageNet)."""
    resources = resources or Resources()
    ctx = start_study(runs, profile, grid_data, dataset, test_dataset, seed, epochs, workers, progress, log, force,
                      resources)
    return run_study(GridStudy(ctx, pretrained or {}, closed_loop, None if scaling is None else tuple(scaling)), resources)


def report(index: dict, runs: Path) -> str:
    """What `reproduce --study grid` prints: the tables it wrote."""
    return (runs / "tables.md").read_text()


def write_report(runs: Path, index: dict) -> list[str]:
    """tables.md (tables, paired claims, scaling), a figure per table and MSRnet's heatmap on the held-out set."""
    from workbench.analysis.report.heatmap import heatmap
    from workbench.analysis.report.tables import collect_rows, format_report, plot_tables

    (runs / "tables.md").write_text(format_report(runs, "md"))
    figures = plot_tables(collect_rows(runs), runs)
    hm = heatmap(runs / index["tables"]["table_1"]["MSRnet"]["heldout"], runs / "heatmap_msrnet.png")
    out = [runs / "tables.md", *figures, hm] + ([runs / "scaling" / "scaling.png"] if index.get("scaling") else [])
    return [str(p) for p in out]
