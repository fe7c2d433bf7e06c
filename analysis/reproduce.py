"""`workbench reproduce`: every training and evaluation that the paper's Tables I-III need, resumably.

    Table I   task-specific models 1-3 (own task), MSRnet without SSP, MSRnet         (simple scenes)
    Table II  MSRnet trained on simple scenes: tested on simple, on complex, and fine-tuned on complex
    Table III VGG16, Darknet53, Inception V3 without SSP, Inception V3 with SSP        (simple scenes)

VGG16 and Darknet53 are MSRnet without SSP on that backbone (Table III's Inception row without SSP
is Table I's MSRnet without SSP); a profile may train another backbone in a row (the cpu profile's VGG16 row
is pooled, with BatchNorm: `Profile.table_backbones`), recorded in the plan and in the row's config.json. Every row is
scored twice: on the dataset's own 80/10/10 test split (the paper's size: the faithful row) and on a held-out
test set collected with another seed, large enough for intervals of about +-5 points, on which the paper's
claims are tested as paired comparisons. Each table also carries its floor (the per-task-mean predictor) and
its ceiling (the labels in closed loop).
A finished run (its `done.json`) and a written evaluation are not repeated, so an interrupted reproduce
run continues where it stopped; one whose plan differs from what is asked is refused.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from workbench.analysis.compare import combine, compare
from workbench.analysis.evaluate import evaluate, load_results, write_results
from workbench.analysis.floor import per_task_mean_results
from workbench.analysis.plan import check_plan
from workbench.analysis.scheduler import Job, Resources, run_jobs
from workbench.analysis.tables import row_label
from workbench.errors import WorkbenchError
from workbench.jsonio import write_json

TEST_SEED_OFFSET = 1000        # the held-out test set's seed: the training collection's seed + this

# Training time per demo and epoch relative to MSRnet on Inception V3 (one thread each, channels-last, the cpu
# grid of 2026-12-14: vgg16 46 s an epoch, vgg16_bn 41-44, darknet53 26, MSRnet 13.5 on 726 demos). Only the
# order side by side uses it: the costliest runs start first.
BACKBONE_COST = {"inception_v3": 1.0, "darknet53": 1.9, "vgg16": 3.4, "vgg16_bn": 3.4}
VARIANT_COST = {"msrnet": 1.0, "msrnet-nossp": 1.15, "task-specific": 0.7}


@dataclass(frozen=True)
class Run:
    name: str
    variant: str = "msrnet"
    backbone: str = "inception_v3"
    task: str | None = None
    scenes: str = "simple"
    init_from: str | None = None       # another run's name


RUNS = (
    Run("task_specific_pour", "task-specific", task="pour"),
    Run("task_specific_take_spoon", "task-specific", task="take_spoon"),
    Run("task_specific_stir", "task-specific", task="stir"),
    Run("msrnet_nossp", "msrnet-nossp"),
    Run("msrnet"),
    Run("msrnet_finetune_complex", scenes="complex", init_from="msrnet"),
    Run("vgg16", "msrnet-nossp", backbone="vgg16"),
    Run("darknet53", "msrnet-nossp", backbone="darknet53"),
)

# table -> row label (the paper's) -> (run, test scenes)
ROWS = {
    "table_1": {"task-specific model 1": ("task_specific_pour", "simple"),
                "task-specific model 2": ("task_specific_take_spoon", "simple"),
                "task-specific model 3": ("task_specific_stir", "simple"),
                "MSRnet without SSP": ("msrnet_nossp", "simple"),
                "MSRnet": ("msrnet", "simple")},
    "table_2": {"Simple scenes": ("msrnet", "simple"),
                "Complex scenes": ("msrnet", "complex"),
                "Complex scenes + fine-tune": ("msrnet_finetune_complex", "complex")},
    "table_3": {"Vgg16": ("vgg16", "simple"),
                "Darknet53": ("darknet53", "simple"),
                "InceptionV3": ("msrnet_nossp", "simple"),
                "InceptionV3 + SSP": ("msrnet", "simple")},
}

TASK_SPECIFIC = ("task_specific_pour", "task_specific_take_spoon", "task_specific_stir")

# the paper's claims, tested paired on the held-out set: (label A, runs A, label B, runs B, test scenes)
CLAIMS = (
    ("MSRnet", ("msrnet",), "without SSP", ("msrnet_nossp",), "simple"),
    ("multi-task MSRnet", ("msrnet",), "task-specific 1-3", TASK_SPECIFIC, "simple"),
    ("InceptionV3", ("msrnet_nossp",), "Vgg16", ("vgg16",), "simple"),
    ("InceptionV3", ("msrnet_nossp",), "Darknet53", ("darknet53",), "simple"),
    ("complex + fine-tune", ("msrnet_finetune_complex",), "complex", ("msrnet",), "complex"),
    ("MSRnet", ("msrnet",), "per-task-mean floor", ("floor",), "simple"),
)


@dataclass(frozen=True)
class Collection:
    """What `reproduce` collects for a profile: the training collection and the held-out test set."""
    simple: int                    # demos per task
    complex: int
    resolution: tuple[int, int]
    grid_simple: int | None        # simple demos per task the grid trains on (the first slots; None: all)
    test_simple: int
    test_complex: int
    scaling: tuple[int, ...] = ()  # demos per task of the data-scaling study (empty: none)


COLLECT = {
    "smoke": Collection(simple=6, complex=3, resolution=(160, 120), grid_simple=None, test_simple=2, test_complex=2,
                        scaling=()),
    "cpu": Collection(simple=1000, complex=100, resolution=(160, 120), grid_simple=300, test_simple=100,
                      test_complex=100, scaling=(100, 300, 1000)),
    "paper": Collection(simple=100, complex=40, resolution=(640, 480), grid_simple=None, test_simple=100,
                        test_complex=100, scaling=()),
}


def ensure_datasets(runs: Path, dataset: Path | None, test_dataset: Path | None, profile: str, seed: int,
                    workers: int, progress: bool) -> tuple[Path, Path]:
    """The training collection and the held-out test set: the given ones, or collected into `runs/`."""
    from workbench.collect import CollectConfig, collect

    c = COLLECT[profile]
    for given in (dataset, test_dataset):
        if given is not None and not given.exists():
            raise WorkbenchError(f"{given}: no such file")
    if dataset is None:
        dataset = runs / "cm.hdf5"
        collect(CollectConfig(counts=(("simple", c.simple), ("complex", c.complex)), seed=seed,
                              resolution=c.resolution), dataset, workers, progress=progress)
    if test_dataset is None:
        test_dataset = runs / "test.hdf5"
        collect(CollectConfig(counts=(("simple", c.test_simple), ("complex", c.test_complex)),
                              seed=seed + TEST_SEED_OFFSET, resolution=c.resolution), test_dataset, workers,
                progress=progress)
    from workbench.analysis.evaluate import require_held_out

    require_held_out(dataset, test_dataset)
    return dataset, test_dataset


def grid_size(dataset: Path, profile: str) -> int | None:
    """Simple demos per task the grid trains on: the profile's, or all of a smaller given collection."""
    from workbench.train.data import slots_per_stratum

    want = COLLECT[profile].grid_simple
    held = [n for (_, scene), n in slots_per_stratum(dataset, "simple").items()]
    return want if want is not None and held and min(held) >= want else None


def _train_grid(runs: Path, dataset: Path, profile: str, seed: int, epochs: int | None,
                pretrained: dict[str, Path], progress: bool, log, resources: Resources,
                study: list[Job] | None = None) -> dict[str, float]:
    """The grid's eight trainings and any `study` jobs (the scaling study's) in one pool, each with its
    estimated cost so that side by side the longest start first; returns name -> training wall time (s)."""
    from workbench.train.data import slots_per_stratum
    from workbench.train.profiles import finetune_overrides, get_profile
    from workbench.train.trainer import TrainConfig

    prof = get_profile(profile)
    grid_simple = grid_size(dataset, profile)
    tune = finetune_overrides(prof.recipe)
    held = {scenes: min(slots_per_stratum(dataset, scenes).values() or [0]) for scenes in ("simple", "complex")}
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
        demos = (grid_simple or held["simple"] if run.scenes == "simple" else held["complex"]) * (1 if run.task else 3)
        cost = demos * BACKBONE_COST.get(backbone, 1.0) * VARIANT_COST.get(run.variant, 1.0)
        jobs.append(Job(run.name, cfg, after=run.init_from, what=what + ")", cost=cost))
    return run_jobs(list(study or []) + jobs, resources, progress, log)


def _evaluations(runs: Path, dataset: Path, test_dataset: Path, closed_loop: bool, grid_n: int | None, log) -> dict:
    """Every row on both test sets, the floor and the ceiling; returns test set -> row key -> results path."""
    from workbench.analysis.closed_loop import label_ceiling

    sets = {"heldout": (test_dataset, "all"), "cm": (dataset, "test")}
    out: dict = {k: {} for k in sets}
    wanted = sorted({(run, scenes) for rows in ROWS.values() for run, scenes in rows.values()})
    for key, (path, split) in sets.items():
        for run, scenes in wanted:
            folder = runs / run / f"eval_{key}_{scenes}"
            if not _have(folder, closed_loop):
                log(f"[reproduce] evaluating {run} on {key} {split}/{scenes}")
                write_results(evaluate(runs / run / "best.pt", path, split, scenes, closed_loop=closed_loop), folder)
            out[key][f"{run}/{scenes}"] = str((folder / "results.json").relative_to(runs))
        for scenes in ("simple", "complex"):
            folder = runs / "floor" / f"eval_{key}_{scenes}"
            if not (folder / "results.json").exists():
                write_results(per_task_mean_results(dataset, "simple", path, split, scenes,
                                                    demos_per_task=grid_n), folder)
            out[key][f"floor/{scenes}"] = str((folder / "results.json").relative_to(runs))
            folder = runs / "ceiling" / f"eval_{key}_{scenes}"
            if not (folder / "results.json").exists():
                log(f"[reproduce] ceiling: the labels in closed loop on {key} {split}/{scenes}")
                write_results(label_ceiling(path, split, scenes), folder)
            out[key][f"ceiling/{scenes}"] = str((folder / "results.json").relative_to(runs))
    return out


def _have(folder: Path, closed_loop: bool) -> bool:
    """An evaluation is done when written, and (if asked) scored in closed loop too."""
    path = folder / "results.json"
    return path.exists() and (not closed_loop or "closed_loop" in load_results(path)["overall"])


def paired_claims(runs: Path, evals: dict, key: str = "heldout") -> list[dict]:
    """The paper's claims as paired comparisons on one test set, at both radii."""
    rows = []
    for label_a, runs_a, label_b, runs_b, scenes in CLAIMS:
        def results(names):
            parts = [load_results(runs / evals[key][f"{n}/{scenes}"]) for n in names]
            return parts[0] if len(parts) == 1 else combine(parts)

        a, b = results(runs_a), results(runs_b)
        for radius in ("4.5", "2.25"):
            rows.append(compare(a, b, radius, row_label(label_a, a), row_label(label_b, b)))
    return rows


def reproduce(runs: Path, profile: str, dataset: Path | None = None, workers: int = 1, seed: int = 0,
              epochs: int | None = None, closed_loop: bool = False, progress: bool = True,
              pretrained: dict[str, Path] | None = None, log=print, test_dataset: Path | None = None,
              scaling: tuple[int, ...] | None = None, force: bool = False,
              resources: Resources | None = None) -> dict:
    """Train and evaluate the grid into `runs/`; writes `runs/reproduce.json` (the tables' index).

    `pretrained` maps a backbone name to its ImageNet file, used by every run of that backbone that does
    not start from another run (the paper initialises from ImageNet)."""
    from workbench.train.profiles import finetune_overrides, get_profile
    from workbench.train.trainer import dataset_fingerprint

    epochs = get_profile(profile).epochs_for_study(epochs)
    pretrained = pretrained or {}
    resources = resources or Resources()
    resources.validate()                # a missing Ray extra is said before any work is done
    runs.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    dataset, test_dataset = ensure_datasets(runs, dataset, test_dataset, profile, seed, workers, progress)
    if scaling is None:                 # the profile's study, as far as the collection reaches
        from workbench.train.data import slots_per_stratum

        held = min([n for (_, scene), n in slots_per_stratum(dataset, "simple").items()] or [0])
        scaling = tuple(n for n in COLLECT[profile].scaling if n <= held)
    scaling = tuple(scaling)
    if scaling:
        from workbench.analysis.scaling import check_counts

        check_counts(dataset, list(scaling))
    plan = {"profile": profile, "recipe": get_profile(profile).recipe.to_dict(), "epochs": epochs, "seed": seed,
            "dataset": dataset_fingerprint(dataset), "test_dataset": dataset_fingerprint(test_dataset),
            "pretrained": {k: str(v) for k, v in sorted(pretrained.items())},
            "grid_simple": grid_size(dataset, profile),       # the scaling study checks its own plan
            "finetune": finetune_overrides(get_profile(profile).recipe),
            **({"backbones": subs} if (subs := get_profile(profile).table_backbones) else {})}
    check_plan(runs, plan, force, [runs / r.name for r in RUNS] + [runs / n for n in ("scaling", "floor", "ceiling")])
    grid_n = grid_size(dataset, profile)
    reuse = {grid_n: runs / "msrnet"} if grid_n else None
    study = []                          # the scaling study's trainings share the grid's workers
    if scaling:
        from workbench.analysis.scaling import prepare_scaling, scaling_jobs

        study = scaling_jobs(prepare_scaling(runs / "scaling", dataset, test_dataset, list(scaling), profile, seed,
                                             epochs, force=force), reuse)
    timings = _train_grid(runs, dataset, profile, seed, epochs, pretrained, progress, log, resources, study)
    evals = _evaluations(runs, dataset, test_dataset, closed_loop, grid_size(dataset, profile), log)
    comparisons = paired_claims(runs, evals)
    index: dict = {"profile": profile, "dataset": str(dataset), "test_dataset": str(test_dataset),
                   "tables": {t: {label: {k: evals[k][f"{run}/{scenes}"] for k in evals}
                                  for label, (run, scenes) in rows.items()} for t, rows in ROWS.items()},
                   "floor": {k: {s: evals[k][f"floor/{s}"] for s in ("simple", "complex")} for k in evals},
                   "ceiling": {k: {s: evals[k][f"ceiling/{s}"] for s in ("simple", "complex")} for k in evals},
                   "comparisons": comparisons, "train_wall_s": timings}
    if scaling:
        from workbench.analysis.scaling import run_scaling

        sc = run_scaling(runs / "scaling", dataset, test_dataset, list(scaling), profile, seed, epochs, progress,
                         log, reuse=reuse)
        index["scaling"] = "scaling/scaling.json"
        index["train_wall_s"] |= {f"scaling_{r['demos_per_task']}": r["train_wall_s"] for r in sc["rows"]}
    index["wall_s_this_call"] = time.perf_counter() - t0
    write_json(runs / "reproduce.json", index)
    index["wrote"] = write_report(runs, index)
    return index


def write_report(runs: Path, index: dict) -> list[str]:
    """tables.md (tables, paired claims, scaling), a figure per table and MSRnet's heatmap on the held-out set."""
    from workbench.analysis.heatmap import heatmap
    from workbench.analysis.tables import collect_rows, format_report, plot_tables

    (runs / "tables.md").write_text(format_report(runs, "md"))
    figures = plot_tables(collect_rows(runs), runs)
    hm = heatmap(runs / index["tables"]["table_1"]["MSRnet"]["heldout"], runs / "heatmap_msrnet.png")
    out = [runs / "tables.md", *figures, hm] + ([runs / "scaling" / "scaling.png"] if index.get("scaling") else [])
    return [str(p) for p in out]
