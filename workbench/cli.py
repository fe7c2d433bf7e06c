"""The `workbench` console script: one subcommand per job.

collect, merge, info, show (data); train (models); evaluate, reproduce, tables, heatmap (analysis).
"""
from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path

from workbench.errors import WorkbenchError


class _Parser(argparse.ArgumentParser):
    """argparse that reports bad arguments in one line (exit 2) instead of usage plus error."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _resolution(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"(\d+)x(\d+)", text)
    if not m or not (16 <= int(m[1]) <= 4096 and 16 <= int(m[2]) <= 4096):
        raise argparse.ArgumentTypeError(f"expected WxH between 16 and 4096, got {text!r}")
    return int(m[1]), int(m[2])


def _shard(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"(\d+)/(\d+)", text)
    if not m or int(m[2]) < 1 or int(m[1]) >= int(m[2]):
        raise argparse.ArgumentTypeError(f"expected K/N with 0 <= K < N, got {text!r}")
    return int(m[1]), int(m[2])


def _positive(kind):
    def parse(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not math.isfinite(v) or v <= 0:
            raise argparse.ArgumentTypeError(f"must be a finite positive number, got {text!r}")
        return v
    return parse


def _nonneg_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(v) or v < 0:
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text!r}")
    return v


def _finite(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return v


def _nonneg_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return v


def build_parser() -> argparse.ArgumentParser:
    from workbench.tasks import TASK_NAMES
    from workbench.train.data import SPLITS
    from workbench.train.profiles import OPTIMIZERS, PROFILE_NAMES, SCHEDULES

    top = _Parser(prog="workbench", description=__doc__)
    sub = top.add_subparsers(dest="command", required=True, parser_class=_Parser)

    c = sub.add_parser("collect", help="record IK-scripted demonstrations to HDF5")
    c.add_argument("--scenes", choices=("simple", "complex", "all"), default="all")
    c.add_argument("--tasks", nargs="+", choices=TASK_NAMES, default=list(TASK_NAMES))
    c.add_argument("--demos-per-task", type=_nonneg_int, help="demos per task in each chosen scene type")
    c.add_argument("--simple", type=_nonneg_int, help="simple-scene demos per task (default 100)")
    c.add_argument("--complex", type=_nonneg_int, help="complex-scene demos per task (default 40)")
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--out", type=Path, default=Path("data/cm.hdf5"))
    c.add_argument("--workers", type=_positive(int), help="worker processes (default: all cores)")
    c.add_argument("--resolution", type=_resolution, default=(640, 480), metavar="WxH")
    c.add_argument("--record-hz", type=_positive(float), default=10.0)
    c.add_argument("--depth", action="store_true", help="also record depth (obs/agentview_depth, metres)")
    c.add_argument("--shard", type=_shard, metavar="K/N", help="make only part K (0-based) of N; see `merge`")
    c.add_argument("--quiet", action="store_true")

    t = sub.add_parser("train", help="train MSRnet or a baseline on a dataset")
    t.add_argument("--dataset", type=Path, required=True)
    t.add_argument("--variant", default="msrnet", help="msrnet | msrnet-nossp | task-specific")
    t.add_argument("--backbone", default="inception_v3", help="inception_v3 | vgg16 | darknet53")
    t.add_argument("--task", choices=TASK_NAMES, help="the task of a task-specific model")
    t.add_argument("--scenes", choices=("simple", "complex", "all"), default="all")
    t.add_argument("--profile", default="cpu", choices=PROFILE_NAMES,
                   help="input size, width and training recipe (README: profiles)")
    rec = t.add_argument_group("recipe (default: the profile's)")
    rec.add_argument("--epochs", type=_positive(int))
    rec.add_argument("--batch-size", type=_positive(int))
    rec.add_argument("--lr", type=_positive(float), help="peak learning rate of the new layers")
    rec.add_argument("--optimizer", choices=OPTIMIZERS)
    rec.add_argument("--schedule", choices=SCHEDULES, help="per-batch learning-rate schedule")
    rec.add_argument("--warmup", type=_nonneg_float, help="share of all steps spent warming up (one-cycle: rising)")
    rec.add_argument("--momentum", type=_nonneg_float, help="SGD momentum / AdamW beta1")
    rec.add_argument("--weight-decay", type=_nonneg_float)
    rec.add_argument("--backbone-lr-scale", type=_positive(float),
                     help="backbones' learning rate relative to the new layers' (e.g. 0.1 to fine-tune)")
    rec.add_argument("--init-std", type=_positive(float), help="std of new layers' N(0, std) init (paper: 0.01)")
    rec.add_argument("--bn-recalibrate", action=argparse.BooleanOptionalAction, default=None,
                     help="recompute BatchNorm statistics on the training set before each validation")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--pretrained", type=Path, help="torchvision ImageNet checkpoint file for the backbone")
    t.add_argument("--init-from", type=Path, help="workbench checkpoint to fine-tune from")
    t.add_argument("--out", type=Path, default=Path("runs/msrnet"))
    t.add_argument("--resume", action="store_true", help="continue the run in --out from its last.pt")
    t.add_argument("--device", default="auto")
    t.add_argument("--loader-workers", type=_nonneg_int, default=0)
    t.add_argument("--demos-per-task", type=_positive(int), metavar="N",
                   help="train on the first N demos of each (task, scene) only (data scaling; validation stays whole)")
    t.add_argument("--stop-after", type=_positive(int), metavar="N",
                   help="end after N more epochs (for time-sliced jobs; --resume continues)")
    t.add_argument("--l1", type=_nonneg_float, default=1.0, help="weight of the reasoning loss")
    t.add_argument("--l2", type=_nonneg_float, default=10.0, help="weight of the prediction loss")
    t.add_argument("--l-aux", type=_nonneg_float, default=0.4, help="weight of the auxiliary loss")
    t.add_argument("--fk-loss", type=_nonneg_float, default=0.0, metavar="WEIGHT", help="weight of the FK (TCP) loss")
    t.add_argument("--mu", type=_finite, nargs=6, help="per-joint weights of the prediction loss (sum 1)")
    t.add_argument("--quiet", action="store_true")

    e = sub.add_parser("evaluate", help="score a checkpoint the paper's way; writes results.json")
    e.add_argument("--checkpoint", type=Path, required=True)
    e.add_argument("--dataset", type=Path, help="default: the dataset the checkpoint names")
    e.add_argument("--split", default="test", choices=SPLITS,
                   help="a mask of the dataset, or all (a held-out test file, e.g. from `collect --seed 1000`)")
    e.add_argument("--scenes", choices=("simple", "complex", "all"), default="all")
    e.add_argument("--radii", type=_positive(float), nargs="+", default=[4.5, 2.25], metavar="CM")
    e.add_argument("--out", type=Path, help="folder for results.json and samples.csv (default: beside the checkpoint)")
    e.add_argument("--closed-loop", action="store_true", help="also drive the arm in PyBullet and score that TCP")
    e.add_argument("--device", default="auto")
    e.add_argument("--floor", action="store_true",
                   help="also score the per-task-mean predictor of the checkpoint's training data on the same demos")

    r = sub.add_parser("reproduce", help="train and evaluate every model of Tables I-III")
    r.add_argument("--profile", default="smoke", choices=PROFILE_NAMES)
    r.add_argument("--runs", type=Path, help="default: runs/reproduce-PROFILE")
    r.add_argument("--dataset", type=Path, help="training collection (default: collect one into the runs folder)")
    r.add_argument("--test-dataset", type=Path,
                   help="held-out test set, used whole (default: collect one with seed + 1000 into the runs folder)")
    r.add_argument("--scaling", type=_positive(int), nargs="*", metavar="N",
                   help="demos per task of the data-scaling study (default: the profile's; none to skip)")
    r.add_argument("--epochs", type=_positive(int), help="override the profile's epochs")
    r.add_argument("--seed", type=_nonneg_int, default=0)
    r.add_argument("--workers", type=_positive(int), help="collection workers (default: all cores)")
    r.add_argument("--closed-loop", action="store_true")
    r.add_argument("--force", action="store_true", help="retrain a runs folder made with other settings")
    r.add_argument("--pretrained", nargs="+", default=[], metavar="BACKBONE=PATH",
                   help="ImageNet files, e.g. inception_v3=inception_v3_google-0cc3c7bd.pth vgg16=vgg16-397923af.pth")
    r.add_argument("--quiet", action="store_true")

    sc = sub.add_parser("scaling", help="MSRnet at several demos per task: Pre-rate against data scale")
    sc.add_argument("--dataset", type=Path, required=True, help="a collection with at least max(N) simple demos per task")
    sc.add_argument("--test-dataset", type=Path, required=True, help="held-out test set, used whole")
    sc.add_argument("--counts", type=_positive(int), nargs="+", default=[100, 300, 1000], metavar="N")
    sc.add_argument("--profile", default="cpu", choices=PROFILE_NAMES)
    sc.add_argument("--runs", type=Path, default=Path("runs/scaling"))
    sc.add_argument("--epochs", type=_positive(int))
    sc.add_argument("--seed", type=_nonneg_int, default=0)
    sc.add_argument("--force", action="store_true", help="retrain a runs folder made with other settings")
    sc.add_argument("--quiet", action="store_true")

    cp = sub.add_parser("compare", help="paired comparison of two results on the same test demos (McNemar)")
    cp.add_argument("a", type=Path, help="results.json of model A")
    cp.add_argument("b", type=Path, help="results.json of model B")
    cp.add_argument("--labels", nargs=2, metavar=("A", "B"), help="names for the two models")
    cp.add_argument("--radii", nargs="+", default=["4.5", "2.25"], metavar="CM")
    cp.add_argument("--json", action="store_true")

    tb = sub.add_parser("tables", help="Tables I-III beside the paper's numbers, and their figures")
    tb.add_argument("--runs", type=Path, required=True)
    tb.add_argument("--format", choices=("md", "csv", "tex"), default="md")
    tb.add_argument("--no-figures", action="store_true")

    h = sub.add_parser("heatmap", help="failure heatmap over the table from a results.json")
    h.add_argument("--results", type=Path, required=True)
    h.add_argument("--out", type=Path, help="PNG path (default: beside the results)")
    h.add_argument("--cells", type=_positive(int), default=5)

    m = sub.add_parser("merge", help="merge shard files of one collection into a single dataset")
    m.add_argument("shards", nargs="+", type=Path)
    m.add_argument("--out", type=Path, required=True)

    i = sub.add_parser("info", help="summarise a dataset")
    i.add_argument("file", type=Path)
    i.add_argument("--json", action="store_true")

    s = sub.add_parser("show", help="contact sheet PNG of initial frames (and a GIF of one demo)")
    s.add_argument("file", type=Path)
    s.add_argument("--out", type=Path, help="PNG path (default: next to the file)")
    s.add_argument("--per-group", type=_positive(int), default=6, help="initial frames per (task, scene)")
    s.add_argument("--gif", type=Path, help="also write this demo's frames as a GIF")
    s.add_argument("--demo", default=None, help="demo for --gif (default: the first)")
    return top


def _counts(args) -> tuple[tuple[str, int], ...]:
    from workbench.collect import PAPER_COUNTS

    scenes = ("simple", "complex") if args.scenes == "all" else (args.scenes,)
    if args.demos_per_task is not None and (args.simple is not None or args.complex is not None):
        raise WorkbenchError("give --demos-per-task or --simple/--complex, not both")
    out = []
    for scene in scenes:
        given = getattr(args, scene)
        n = args.demos_per_task if args.demos_per_task is not None else (
            given if given is not None else PAPER_COUNTS[scene])
        if n > 0:
            out.append((scene, n))
    if not out:
        raise WorkbenchError("nothing to collect: every demo count is 0")
    return tuple(out)


def cmd_collect(args) -> int:
    from workbench.collect import CollectConfig, collect, default_workers

    from workbench.tasks import TASK_NAMES

    cfg = CollectConfig(tasks=tuple(t for t in TASK_NAMES if t in args.tasks), counts=_counts(args),
                        seed=args.seed, resolution=args.resolution, record_hz=args.record_hz, depth=args.depth)
    workers = args.workers or default_workers()
    summary = collect(cfg, args.out, workers, args.shard, progress=not args.quiet)
    if summary["status"] != "written":
        print(f"{args.out}: {summary['status']} (same configuration); nothing to do")
        return 0
    size = summary["size_bytes"] / 2**20
    rate = summary["made_now"] / summary["collect_s"] if summary["collect_s"] > 0 else float("nan")
    sr = summary["expert_success_rate"]
    print(f"wrote {summary['out']}: {summary['demos']} demos ({summary['resumed_from']} resumed), "
          f"{size:.1f} MiB, {summary['total_s']:.1f} s, {rate:.2f} demos/s, "
          f"expert success {'n/a' if sr is None else f'{sr:.1%}'} over {summary['attempts']} attempts")
    return 0


def cmd_train(args) -> int:
    from workbench.train.loss import LossConfig
    from workbench.train.trainer import TrainConfig, train

    loss = LossConfig(l1=args.l1, l2=args.l2, l_aux=args.l_aux, l_fk=args.fk_loss,
                      **({"mu": tuple(args.mu)} if args.mu else {}))
    cfg = TrainConfig(dataset=str(args.dataset), out=str(args.out), variant=args.variant, backbone=args.backbone,
                      task=args.task, scenes=args.scenes, profile=args.profile, epochs=args.epochs,
                      batch_size=args.batch_size, lr=args.lr, optimizer=args.optimizer, schedule=args.schedule,
                      warmup=args.warmup, momentum=args.momentum, weight_decay=args.weight_decay,
                      backbone_lr_scale=args.backbone_lr_scale, init_std=args.init_std,
                      bn_recalibrate=args.bn_recalibrate, seed=args.seed,
                      pretrained=str(args.pretrained) if args.pretrained else None,
                      init_from=str(args.init_from) if args.init_from else None, resume=args.resume,
                      device=args.device, loader_workers=args.loader_workers,
                      stop_after=args.stop_after, demos_per_task=args.demos_per_task, loss=loss)
    result = train(cfg, progress=not args.quiet)
    b = result["best"]
    rea = "n/a" if b["rea_rate"] is None else f"{b['rea_rate']:.3f}"
    print(f"trained {cfg.variant}/{cfg.backbone} in {result['wall_s']:.1f} s ({result['epochs']} epochs, "
          f"{result['train_demos']} train demos): best valid Pre-rate(4.5) {b['pre_rate_4.5']:.3f}, "
          f"Pre-rate(2.25) {b['pre_rate_2.25']:.3f}, Rea-rate {rea} (n={b['n']}); wrote {args.out}/best.pt")
    return 0


def cmd_evaluate(args) -> int:
    from analysis.evaluate import evaluate, summary_table, write_results
    from workbench.train.checkpoint import load_checkpoint

    result = evaluate(args.checkpoint, args.dataset, args.split, args.scenes, args.radii, args.closed_loop, args.device)
    out = args.out or args.checkpoint.parent / f"eval_{args.split}_{args.scenes}"
    path, csv_path = write_results(result, out)
    m = result["model"]
    print(f"{m['variant']}/{m['backbone']} on {args.split} ({args.scenes} scenes) of {result['dataset']}")
    print(summary_table(result))
    print(f"wrote {path} and {csv_path}")
    if args.floor:
        from analysis.floor import per_task_mean_results

        trained = load_checkpoint(args.checkpoint)["config"]["train"]
        floor = per_task_mean_results(Path(trained["dataset"]), trained["scenes"], Path(result["dataset"]),
                                      args.split, args.scenes, args.radii, m["task"],
                                      demos_per_task=trained.get("demos_per_task"))
        fpath, _ = write_results(floor, out / "floor")
        print(f"the floor: per-task mean joints of {Path(trained['dataset']).name} (train/{trained['scenes']}), "
              "told the true task")
        print(summary_table(floor))
        print(f"wrote {fpath}")
    return 0


def cmd_reproduce(args) -> int:
    from analysis.heatmap import heatmap
    from analysis.reproduce import reproduce
    from analysis.tables import collect_rows, format_report, plot_tables
    from workbench.collect import default_workers
    from workbench.models.backbones import BACKBONES

    pretrained = {}
    for item in args.pretrained:
        name, sep, path = item.partition("=")
        if not sep or name not in BACKBONES or not path:
            raise WorkbenchError(f"--pretrained wants BACKBONE=PATH ({', '.join(BACKBONES)}), got {item!r}")
        pretrained[name] = Path(path)
    runs = args.runs or Path("runs") / f"reproduce-{args.profile}"
    index = reproduce(runs, args.profile, args.dataset, args.workers or default_workers(), args.seed, args.epochs,
                      args.closed_loop, progress=not args.quiet, pretrained=pretrained,
                      test_dataset=args.test_dataset, scaling=None if args.scaling is None else tuple(args.scaling),
                      force=args.force)
    text = format_report(runs, "md")
    (runs / "tables.md").write_text(text)
    figures = plot_tables(collect_rows(runs), runs)
    hm = heatmap(runs / index["tables"]["table_1"]["MSRnet"]["heldout"], runs / "heatmap_msrnet.png")
    print(text)
    print(f"wrote {runs / 'tables.md'}, {', '.join(str(f) for f in figures)} and {hm} "
          f"({index['wall_s_this_call']:.0f} s this call)")
    return 0


def cmd_scaling(args) -> int:
    from analysis.scaling import run_scaling

    for p in (args.dataset, args.test_dataset):
        if not p.exists():
            raise WorkbenchError(f"{p}: no such file")
    index = run_scaling(args.runs, args.dataset, args.test_dataset, args.counts, args.profile, args.seed,
                        args.epochs, progress=not args.quiet, force=args.force)
    from analysis.scaling import format_scaling

    print(format_scaling(index), end="")
    print(f"wrote {args.runs / 'scaling.json'}, {args.runs / 'scaling.md'} and {args.runs / 'scaling.png'}")
    return 0


def cmd_compare(args) -> int:
    from analysis.compare import compare, format_comparisons
    from analysis.evaluate import load_results

    a, b = load_results(args.a), load_results(args.b)
    la, lb = args.labels or ((a.get("model") or {}).get("variant") or "A", (b.get("model") or {}).get("variant") or "B")
    rows = [compare(a, b, r, la, lb) for r in args.radii]
    print(json.dumps(rows, indent=1) if args.json else format_comparisons(rows))
    return 0


def cmd_tables(args) -> int:
    from analysis.tables import collect_rows, format_report, plot_tables

    print(format_report(args.runs, args.format), end="")
    if not args.no_figures:
        for f in plot_tables(collect_rows(args.runs), args.runs):
            print(f"wrote {f}")
    return 0


def cmd_heatmap(args) -> int:
    from analysis.heatmap import heatmap

    out = args.out or args.results.with_name("heatmap.png")
    print(f"wrote {heatmap(args.results, out, args.cells)}")
    return 0


def cmd_merge(args) -> int:
    from workbench.collect import merge_shards

    n = merge_shards(args.shards, args.out)
    print(f"wrote {args.out}: {n} demos from {len(args.shards)} shards")
    return 0


def cmd_info(args) -> int:
    from recorders.info import dataset_info, format_info

    info = dataset_info(args.file)
    print(json.dumps(info, indent=2) if args.json else format_info(info))
    return 0


def cmd_show(args) -> int:
    from recorders.sheet import contact_sheet, demo_gif

    out = args.out or args.file.with_suffix(".sheet.png")
    contact_sheet(args.file, out, args.per_group)
    print(f"wrote {out}")
    if args.gif:
        demo_gif(args.file, args.gif, args.demo)
        print(f"wrote {args.gif}")
    return 0


COMMANDS = {"collect": cmd_collect, "train": cmd_train, "evaluate": cmd_evaluate, "reproduce": cmd_reproduce,
            "scaling": cmd_scaling, "compare": cmd_compare,
            "tables": cmd_tables, "heatmap": cmd_heatmap, "merge": cmd_merge, "info": cmd_info, "show": cmd_show}


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except WorkbenchError as exc:
        print(f"workbench {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"workbench {args.command}: interrupted; run the same command again to resume", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
