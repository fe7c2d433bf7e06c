"""The analysis subcommands of `workbench`: evaluate, reproduce, scaling, compare, tables, heatmap.

They are registered into the CLI through the `workbench.commands` entry point (pyproject), so that imports
run one way: analysis uses workbench, and workbench's own CLI never imports analysis.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from workbench.cli_args import Command, add_commands, add_precision_arg, bounded, image_path, listing, nonneg_float, positive, seed
from workbench.collect.backends import BACKENDS
from workbench.errors import WorkbenchError
from workbench.paths import require_folder
from workbench.render import MISMATCH_HELP


def register(sub, command: str | None = None) -> dict:
    """Add the analysis subparsers to `sub`; returns name -> command function. Given the `command` being run (the
    CLI passes it), only its flags are built: evaluate's and reproduce's import torch, seconds that `heatmap`,
    `compare`, `tables` and `proxy` do not need."""
    from workbench.analysis.eval.proxy import add_proxy_args, cmd_proxy

    commands: dict[str, Command] = {
        "evaluate": ("score a checkpoint the paper's way; writes results.json", add_evaluate_args, cmd_evaluate),
        "reproduce": ("train and evaluate every model of Tables I-III (or another study)", add_reproduce_args,
                      cmd_reproduce),
        "scaling": ("MSRnet at several demos per task: Pre-rate against data scale", add_scaling_args, cmd_scaling),
        "compare": ("paired comparison of two results on the same test demos (McNemar)", add_compare_args,
                    cmd_compare),
        "tables": ("Tables I-III beside the paper's numbers, and their figures", add_tables_args, cmd_tables),
        "heatmap": ("failure heatmap over the table from a results.json", add_heatmap_args, cmd_heatmap),
        "proxy": ("the paper's criterion against physical success, from a closed-loop results.json: 2x2 tables, "
                  "kappa, the best-agreeing radius", add_proxy_args, cmd_proxy),
    }
    return add_commands(sub, commands, command)


def add_evaluate_args(e: argparse.ArgumentParser) -> None:
    from workbench.recorders.hdf5 import READ_SPLITS
    from workbench.tasks import PAPER_RADII_CM, SCENE_CHOICES

    e.add_argument("--checkpoint", type=Path, required=True)
    e.add_argument("--dataset", type=Path, help="the collection to score on (default: the dataset the checkpoint names)")
    e.add_argument("--split", default="test", choices=READ_SPLITS,
                   help="a mask of the dataset, or all (a held-out test file, e.g. from `collect --seed 1000`)")
    e.add_argument("--scenes", choices=SCENE_CHOICES, default="all", help="the scene types scored")
    e.add_argument("--radii", type=positive(float), nargs="+", default=list(PAPER_RADII_CM), metavar="CM",
                   help="the radii of the Pre-rates, in cm")
    e.add_argument("--out", type=Path, help="folder for results.json and samples.csv (default: beside the checkpoint)")
    e.add_argument("--closed-loop", action="store_true",
                   help="also perform each task in PyBullet from the prediction to its end: the TCP physics reached "
                        "and whether the task was done (its physical outcome)")
    e.add_argument("--device", default="auto", help="cpu, cuda, cuda:N or auto")
    add_precision_arg(e, "the checkpoint's; fp32 where this device cannot run it")
    e.add_argument("--overwrite", action="store_true",
                   help="replace a results.json in --out that another checkpoint or test set made")
    e.add_argument("--allow-seen", action="store_true",
                   help="score demos the checkpoint was trained or selected on (refused otherwise, except in --split "
                        "train or valid), each labelled \"seen\" and counted in results.json and the table")
    e.add_argument("--floor", action="store_true",
                   help="also score the per-task-mean predictor of the checkpoint's training data on the same demos")
    e.add_argument("--allow-renderer-mismatch", action="store_true", help=MISMATCH_HELP)


def add_reproduce_args(r: argparse.ArgumentParser) -> None:
    from workbench.models.backbones import BACKBONES
    from workbench.models.fusion import FUSIONS
    from workbench.tasks import SCENE_TYPES
    from workbench.train.profiles import PROFILE_NAMES, get_profile

    files = " ".join(f"{n}={BACKBONES.get(n).imagenet_file}" for n in BACKBONES if BACKBONES.get(n).imagenet_file)
    r.add_argument("--profile", default="smoke", choices=PROFILE_NAMES)
    from workbench.analysis.studies.registry import STUDIES

    r.add_argument("--study", choices=list(STUDIES), default="grid",
                   help="; ".join(f"{s.name}: {s.about}" for s in STUDIES.values()))
    r.add_argument("--runs", type=Path, help="default: runs/STUDY-PROFILE (" + ", ".join(
        f"{s.name}: {s.default_runs('PROFILE')}" for s in STUDIES.values()) + ")")
    r.add_argument("--dataset", type=Path, help="training collection (default: collect one into the runs folder)")
    r.add_argument("--test-dataset", type=Path,
                   help="held-out test set, used whole (default: collect one with seed + 1000 into the runs folder)")
    r.add_argument("--scaling", type=positive(int), nargs="*", metavar="N",
                   help="demos per task of the data-scaling study (default: the profile's; none to skip)")
    r.add_argument("--epochs", type=positive(int),
                   help="of every training (default: the profile's study epochs: cpu "
                        f"{get_profile('cpu').study_epochs}, where one `train` runs {get_profile('cpu').recipe.epochs})")
    r.add_argument("--seed", type=seed, default=0)
    r.add_argument("--train-seeds", type=positive(int), default=1, metavar="K",
                   help="views: train every model K times (seeds SEED .. SEED+K-1, the same data) and compare the "
                        "means, with intervals over runs and demos; a larger K later trains only the new seeds")
    r.add_argument("--fusion", default="concat", metavar="NAMES",
                   help="views: also train the multi-view models with these fusions, comma-separated, beside "
                        f"concatenation ({listing(FUSIONS)}; README: views)")
    r.add_argument("--workers", type=positive(int), help="collection workers (default: all cores)")
    r.add_argument("--closed-loop", action="store_true")
    r.add_argument("--randomise", nargs="+", metavar="FACTOR[=LEVEL]", default=None,
                   help="robustness: the factors the randomised model's training collection draws (default: all); "
                        "another set wants its own --runs")
    r.add_argument("--counts", type=positive(int), nargs="+", metavar="N",
                   help="bc: demos per task of each training (default: the profile's, cpu 100 300)")
    r.add_argument("--scenes", nargs="+", choices=SCENE_TYPES, metavar="SCENES",
                   help=f"bc: the scene types trained on and rolled out in ({' '.join(SCENE_TYPES)}; default: both)")
    r.add_argument("--force", action="store_true", help="retrain a runs folder made with other settings")
    r.add_argument("--pretrained", nargs="+", default=[], metavar="BACKBONE=PATH",
                   help=f"ImageNet files, e.g. {files}")
    g = r.add_argument_group("where the grid's trainings run (README: cluster)")
    g.add_argument("--backend", choices=BACKENDS, default="local",
                   help="local: this machine; ray: each training a Ray task")
    g.add_argument("--parallel", type=positive(int),
                   help="trainings side by side, each in its own process (local default 1: one after another; "
                        "a local Ray's default: all cores / --cpus-per-run)")
    g.add_argument("--cpus-per-run", type=positive(int), help="torch threads of each training (and its Ray CPU "
                   "request); default 1 side by side, torch's own one after another")
    g.add_argument("--gpus-per-run", type=nonneg_float, default=0.0, help="Ray GPU request of each training")
    g.add_argument("--address", metavar="ADDR", help="the Ray cluster (host:port or auto; default: a local Ray)")
    r.add_argument("--quiet", action="store_true")


def add_scaling_args(sc: argparse.ArgumentParser) -> None:
    from workbench.train.profiles import PROFILE_NAMES

    sc.add_argument("--dataset", type=Path, required=True, help="a collection with at least max(N) simple demos per task")
    sc.add_argument("--test-dataset", type=Path, required=True, help="held-out test set, used whole")
    sc.add_argument("--counts", type=positive(int), nargs="+", default=[100, 300, 1000], metavar="N")
    sc.add_argument("--profile", default="cpu", choices=PROFILE_NAMES)
    sc.add_argument("--runs", type=Path, default=Path("runs/scaling"))
    sc.add_argument("--epochs", type=positive(int), help="of every training (default: the profile's study epochs)")
    sc.add_argument("--seed", type=seed, default=0)
    sc.add_argument("--force", action="store_true", help="retrain a runs folder made with other settings")
    sc.add_argument("--quiet", action="store_true")


def add_compare_args(cp: argparse.ArgumentParser) -> None:
    from workbench.tasks import PAPER_RADIUS_KEYS

    cp.add_argument("a", type=Path, help="results.json of model A")
    cp.add_argument("b", type=Path, help="results.json of model B")
    cp.add_argument("--labels", nargs=2, metavar=("A", "B"), help="names for the two models (default: their variants)")
    cp.add_argument("--radii", nargs="+", default=list(PAPER_RADIUS_KEYS), metavar="CM")
    cp.add_argument("--a-seeds", nargs="+", type=Path, default=[], metavar="RESULTS",
                    help="results of A trained with other seeds, on the same test demos: also compare the means over "
                         "seeds, with an interval that resamples the runs and the demos")
    cp.add_argument("--b-seeds", nargs="+", type=Path, default=[], metavar="RESULTS", help="the same for B")
    cp.add_argument("--json", action="store_true")


def add_tables_args(tb: argparse.ArgumentParser) -> None:
    tb.add_argument("--runs", type=Path, required=True)
    tb.add_argument("--format", choices=("md", "csv", "tex"), default="md")
    tb.add_argument("--no-figures", action="store_true")


def add_heatmap_args(h: argparse.ArgumentParser) -> None:
    h.add_argument("--results", type=Path, required=True)
    h.add_argument("--out", type=image_path(".png"), help="PNG path (default: beside the results)")
    h.add_argument("--cells", type=bounded(int, 1, 100), default=5, help="cells along each side of the table")


def cmd_evaluate(args) -> int:
    from workbench.analysis.eval.evaluate import evaluate
    from workbench.analysis.eval.results import check_out_folder, summary_table, write_results
    from workbench.train.checkpoint import load_checkpoint

    out = args.out or args.checkpoint.parent / f"eval_{args.split}_{args.scenes}"
    if args.floor:
        check_out_folder(out / "floor")                  # evaluate() checks `out` itself, before its work
    result = evaluate(args.checkpoint, args.dataset, args.split, args.scenes, args.radii, args.closed_loop, args.device,
                      allow_seen=args.allow_seen, out=out, overwrite=args.overwrite, precision=args.precision,
                      allow_renderer_mismatch=args.allow_renderer_mismatch)
    path, csv_path = write_results(result, out)
    m = result["model"]
    print(f"{m['variant']}/{m['backbone']} on {args.split} ({args.scenes} scenes) of {result['dataset']}")
    print(summary_table(result))
    for note in result.get("notes", []):
        print(f"note: {note}")
    print(f"wrote {path} and {csv_path}")
    if args.floor:
        from workbench.analysis.eval.floor import per_task_mean_results

        trained = load_checkpoint(args.checkpoint)["config"]["train"]
        floor = per_task_mean_results(Path(trained["dataset"]), trained["scenes"], Path(result["dataset"]),
                                      args.split, args.scenes, args.radii, m["task"],
                                      demos_per_task=trained.get("demos_per_task"), closed_loop=args.closed_loop)
        fpath, _ = write_results(floor, out / "floor")
        print(f"the floor: per-task mean joints of {Path(trained['dataset']).name} (train/{trained['scenes']}), "
              "told the true task")
        print(summary_table(floor))
        print(f"wrote {fpath}")
    return 0


def cmd_reproduce(args) -> int:
    """Every study, one way: its flags checked against the study's own (studies/registry.py), run, reported."""
    from workbench.analysis.studies.registry import STUDIES, study_options
    from workbench.analysis.studies.scheduler import Resources
    from workbench.collect import default_workers

    spec = STUDIES[args.study]
    cpus = args.cpus_per_run or 1
    parallel = args.parallel or (1 if args.backend == "local" else max(1, default_workers() // cpus))
    resources = Resources(args.backend, parallel, args.cpus_per_run, args.gpus_per_run, args.address)
    options = study_options(spec, args)
    runs = args.runs or spec.default_runs(args.profile)
    require_folder(Path(runs), "--runs")
    index = spec.run(runs=runs, profile=args.profile, dataset=args.dataset, test_dataset=args.test_dataset, seed=args.seed,
                     epochs=args.epochs, workers=args.workers or default_workers(), progress=not args.quiet,
                     force=args.force, resources=resources, **options)
    print(spec.report(index, runs), end="" if spec.outputs else "\n")
    wrote = [str(runs / o) for o in spec.outputs] + list(index["wrote"])
    print(f"wrote {', '.join(wrote)} ({index['wall_s_this_call']:.0f} s this call)")
    return 0


def cmd_scaling(args) -> int:
    from workbench.analysis.studies.scaling import run_scaling

    for p in (args.dataset, args.test_dataset):
        if not p.exists():
            raise WorkbenchError(f"{p}: no such file")
    require_folder(Path(args.runs), "--runs")
    index = run_scaling(args.runs, args.dataset, args.test_dataset, args.counts, args.profile, args.seed,
                        args.epochs, progress=not args.quiet, force=args.force)
    from workbench.analysis.studies.scaling import format_scaling

    print(format_scaling(index), end="")
    print(f"wrote {args.runs / 'scaling.json'}, {args.runs / 'scaling.md'} and {args.runs / 'scaling.png'}")
    return 0


def cmd_compare(args) -> int:
    from workbench.analysis.eval.results import load_results
    from workbench.analysis.stats.compare import compare, format_comparisons

    a, b = load_results(args.a), load_results(args.b)
    la, lb = args.labels or ((a.get("model") or {}).get("variant") or "A", (b.get("model") or {}).get("variant") or "B")
    rows = [compare(a, b, r, la, lb) for r in args.radii]
    if not (args.a_seeds or args.b_seeds):
        print(json.dumps(rows, indent=1) if args.json else format_comparisons(rows))
        return 0
    from workbench.analysis.stats.seeds import format_seed_differences, seed_difference

    runs_a = [a] + [load_results(p) for p in args.a_seeds]
    runs_b = [b] + [load_results(p) for p in args.b_seeds]
    seeds = [seed_difference(runs_a, runs_b, row["radius"], la, lb) for row in rows]
    if args.json:
        print(json.dumps({"first_seed": rows, "over_seeds": seeds}, indent=1))
    else:
        print(f"Over the training seeds ({len(runs_a)} of {la}, {len(runs_b)} of {lb}):\n\n"
              f"{format_seed_differences(seeds)}\n\nThe first results of each alone (McNemar):\n\n"
              f"{format_comparisons(rows)}")
    return 0


def cmd_tables(args) -> int:
    from workbench.analysis.report.tables import collect_rows, format_report, plot_tables

    print(format_report(args.runs, args.format), end="")
    if not args.no_figures:
        for f in plot_tables(collect_rows(args.runs), args.runs):
            print(f"wrote {f}")
    return 0


def cmd_heatmap(args) -> int:
    from workbench.analysis.report.heatmap import heatmap

    out = args.out or args.results.with_name("heatmap.png")
    print(f"wrote {heatmap(args.results, out, args.cells)}")
    return 0
