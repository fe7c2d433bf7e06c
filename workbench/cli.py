"""The `workbench` console script: one subcommand per job.

collect, merge, info, verify, show (data); train (models); rollout (any policy in the environments); evaluate,
reproduce, scaling, compare, tables, heatmap, proxy (analysis, registered through the `workbench.commands` entry
point: the CLI itself never imports analysis).
"""
from __future__ import annotations

import argparse
import errno
import inspect
import json
import os
import shlex
import sys
import time
from pathlib import Path

from workbench.cli_args import (
    Command,
    add_commands,
    add_dataclass_flags,
    bounded,
    image_path,
    positive,
    shard,
)
from workbench.cli_help import DefaultsHelpFormatter
from workbench.collect.backends import BACKENDS
from workbench.errors import WorkbenchError, first_line, one_line
from workbench.registry import broken, plugins
from workbench.scenes.catalogue import PAPER_CAMERA

COMMANDS: dict = {}
# the machine refused a write (read-only folder, full disk, quota): the user's to fix, said in one line
WRITE_ERRORS = {errno.EACCES, errno.EPERM, errno.EROFS, errno.ENOSPC, errno.EDQUOT}
MAX_DEMOS = 100_000            # per task and scene type: a plan far past it would not fit on the disk anyway
DATASET_OUT = Path("data/cm.hdf5")     # collect's --out


class _Parser(argparse.ArgumentParser):
    """argparse that reports bad arguments in one line (exit 2) instead of usage plus error, and whose --help shows
    each option's default (every subcommand's parser is one of these)."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", DefaultsHelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _builtins() -> dict[str, Command]:
    """name -> (help, how its flags are added, its command function) of the built-in commands."""
    from workbench.envs.rollout import add_rollout_args, cmd_rollout

    return {
        "collect": ("record IK-scripted demonstrations to HDF5", add_collect_args, cmd_collect),
        "train": ("train MSRnet or a baseline on a dataset", add_train_args, cmd_train),
        "merge": ("merge shard files of one collection into a single dataset", add_merge_args, cmd_merge),
        "info": ("summarise a dataset", add_info_args, cmd_info),
        "verify": ("check that every planned demo is present, whole and matches its checksum", add_verify_args,
                   cmd_verify),
        "show": ("contact sheet PNG of initial frames (and a GIF of one demo)", add_show_args, cmd_show),
        "export": ("write a dataset in another tool's format (LeRobot v3.0)", add_export_args, cmd_export),
        "rollout": ("score a policy (expert, replay, msrnet, bc, or your own) in the Gymnasium environments by "
                    "physical outcome; eval_info.json", add_rollout_args, cmd_rollout),
    }


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The CLI's parser. Given the built-in `command` being run, only its flags are built and no plug-in is read:
    the others' flags import torch and every plug-in, seconds a call for a `collect` that needs neither."""
    top = _Parser(prog="workbench", description=__doc__)
    sub = top.add_subparsers(dest="command", required=True, parser_class=_Parser)
    builtins = _builtins()
    COMMANDS.update(add_commands(sub, builtins, command))
    if command in builtins:
        return top
    for ep, register in plugins("workbench.commands", "command"):    # the analysis commands, and any plug-in's
        try:
            COMMANDS.update(_registered(register, sub, command))
        except Exception as e:                                  # a plug-in's fault: it alone is left out
            broken("workbench.commands", ep, "command", f"failed to register: {type(e).__name__}: {first_line(e)}")
    return top


def _registered(register, sub, command: str | None) -> dict:
    """A plug-in's commands. A `register` that takes `command` is told the one being run, so that it may build only
    that command's flags; one that does not (the plain `register(sub)` a plug-in may keep) builds them all."""
    try:
        takes = "command" in inspect.signature(register).parameters
    except (TypeError, ValueError):
        takes = False
    return register(sub, command=command) if takes else register(sub)


def add_collect_args(c: argparse.ArgumentParser) -> None:
    from workbench.collect.config import PAPER_COUNTS, CollectConfig
    from workbench.tasks import PAPER_TASKS, SCENE_CHOICES, TASKS

    add_dataclass_flags(c, CollectConfig, overrides=False)

    c.add_argument("--scenes", choices=SCENE_CHOICES, default="all", help="the scene types to collect")
    c.add_argument("--tasks", nargs="+", choices=[*TASKS, "all"], default=list(PAPER_TASKS), metavar="TASK",
                   help=f"tasks to collect, or all (every registered task): {', '.join(TASKS)}")
    c.add_argument("--demos-per-task", type=bounded(int, 0, MAX_DEMOS),
                   help="demos per task in each chosen scene type (default: --simple's and --complex's)")
    for scene in ("simple", "complex"):
        c.add_argument(f"--{scene}", type=bounded(int, 0, MAX_DEMOS),
                       help=f"{scene}-scene demos per task (default: {PAPER_COUNTS[scene]})")
    c.add_argument("--out", type=Path, default=DATASET_OUT, help="the dataset file")
    c.add_argument("--workers", type=positive(int),
                   help="worker processes, or CPUs of a local Ray (default: all cores)")
    c.add_argument("--backend", choices=BACKENDS, default="local",
                   help="local: a process pool; ray: each demo a Ray task (pip install 'msrnet-workbench[ray]')")
    c.add_argument("--address", metavar="ADDR",
                   help="the Ray cluster to run on (host:port, or auto; default: a local Ray of --workers CPUs)")
    c.add_argument("--perturb", nargs="+", metavar="FACTOR[=LEVEL]", default=[],
                   help="record a held-out test set under these factors (light, table, objects, camera, distractors, "
                        "background, sensor, or all; LEVEL 0-1, 1 if left out): the same scenes as without, each factor "
                        "drawn per demo from catalogue [perturb.*] (docs/robustness.md)")
    c.add_argument("--randomise", nargs="+", metavar="FACTOR[=LEVEL]", default=[],
                   help="domain randomisation: draw these factors per demo from their training ranges")
    c.add_argument("--shard", type=shard, metavar="K/N",
                   help="make only part K (0-based) of N; see `merge` (default: the whole collection)")
    c.add_argument("--repair", action="store_true",
                   help="mend a damaged --out of this job: keep its good demos, move it to OUT.damaged, make the rest")
    c.add_argument("--force", action="store_true",
                   help="start a plan that its estimate says will not fit the free disk or takes over a day")
    c.add_argument("--quiet", action="store_true")


def add_export_args(e: argparse.ArgumentParser) -> None:
    from workbench.export import FORMATS

    e.add_argument("dataset", type=Path)
    e.add_argument("--format", choices=FORMATS, default="lerobot",
                   help="lerobot: a LeRobotDataset v3.0 (parquet, MP4 in AV1 where PyAV has it, else H.264; "
                        "docs/formats.md)")
    e.add_argument("--out", type=Path, required=True, help="the folder to make (it must not exist)")
    e.add_argument("--cameras", type=lambda t: tuple(c.strip() for c in t.split(",") if c.strip()),
                   help="comma-separated (default: every camera the file recorded)")
    e.add_argument("--split", choices=("all", "train", "valid", "test"), default="all",
                   help="the demos of one of the file's splits (default all: every demo, train then valid then test)")
    e.add_argument("--episodes", type=positive(int), help="only the first N (in that order; default: all)")
    e.add_argument("--only-successful", action="store_true",
                   help="leave out demos whose physical outcome failed (counted in the summary)")
    e.add_argument("--robot-type", default="msrnet_6dof_arm")
    e.add_argument("--quiet", action="store_true")


def cmd_export(args) -> int:
    from workbench.export.lerobot import export_lerobot

    s = export_lerobot(args.dataset, args.out, args.cameras, args.split, args.episodes, args.only_successful,
                       args.robot_type, progress=not args.quiet)
    left = f", {s['left_out_failed']} failed demos left out" if args.only_successful else ""
    print(f"wrote {s['out']}: LeRobot v3.0, {s['episodes']} episodes, {s['frames']} frames at {s['fps']} fps, "
          f"{s['tasks']} tasks, {s['codec']} video{left}; {s['bytes'] / 2**20:.1f} MiB (the HDF5 file "
          f"{s['hdf5_bytes'] / 2**20:.1f} MiB), {s['seconds']:.1f} s, {s['frames'] / s['seconds']:.0f} frames/s")
    return 0


def add_train_args(t: argparse.ArgumentParser) -> None:
    """TrainConfig's fields, its loss's and recipe's (the profile's unless given), and each policy's own options: every
    flag declared once, beside its field."""
    from workbench.policies import POLICIES
    from workbench.train.config import TrainConfig
    from workbench.train.loss import LossConfig
    from workbench.train.profiles import Recipe, recipe_default

    add_dataclass_flags(t, TrainConfig, overrides=False)
    add_dataclass_flags(t.add_argument_group("recipe (default: the profile's)"), Recipe, said=recipe_default)
    add_dataclass_flags(t.add_argument_group("loss weights (paper eq. 3)"), LossConfig, overrides=False)
    for spec in POLICIES.specs():                     # a policy's own options: --variant of that policy only
        if (options := spec.options()) is not None:
            add_dataclass_flags(t.add_argument_group(f"{spec.name} options ({', '.join(spec.variants)})"), options)
    t.add_argument("--nproc", type=bounded(int, 1, 64), default=1, metavar="N",
                   help="data-parallel processes on this machine (gloo on CPU, NCCL on GPU); torchrun works too")
    t.add_argument("--quiet", action="store_true")


def add_merge_args(m: argparse.ArgumentParser) -> None:
    m.add_argument("shards", nargs="+", type=Path)
    m.add_argument("--out", type=Path, required=True)


def add_info_args(i: argparse.ArgumentParser) -> None:
    i.add_argument("file", type=Path)
    i.add_argument("--json", action="store_true")


def add_verify_args(v: argparse.ArgumentParser) -> None:
    v.add_argument("file", type=Path)


def add_show_args(s: argparse.ArgumentParser) -> None:
    s.add_argument("file", type=Path)
    s.add_argument("--out", type=image_path(".png"), help="PNG path (default: next to the file)")
    s.add_argument("--per-group", type=positive(int), default=6, help="initial frames per (task, scene)")
    s.add_argument("--gif", type=image_path(".gif"), help="also write this demo's frames as a GIF (default: none)")
    s.add_argument("--demo", default=None, help="demo for --gif (default: the first)")
    s.add_argument("--camera", default=PAPER_CAMERA, help="whose frames (a camera the dataset recorded)")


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
    from workbench.cli_args import config_kwargs
    from workbench.collect import CollectConfig, collect, default_workers
    from workbench.collect.estimate import check_fits
    from workbench.perturb import parse_factors
    from workbench.tasks import TASKS

    cfg = CollectConfig(tasks=tuple(t for t in TASKS if t in args.tasks or "all" in args.tasks), counts=_counts(args),
                        perturb=parse_factors(args.perturb, "--perturb"),
                        randomise=parse_factors(args.randomise, "--randomise"), **config_kwargs(CollectConfig, args))
    cfg.looks()                                      # a factor both perturbed and randomised: one line, now
    workers = args.workers or default_workers()
    demos = len(cfg.tasks) * sum(n for _, n in cfg.counts) // (args.shard[1] if args.shard else 1)
    line = check_fits(demos, cfg.resolution, len(cfg.cameras), cfg.depth, cfg.record_hz, workers, args.out, args.force)
    if not args.quiet:
        print(line, flush=True)
    summary = collect(cfg, args.out, workers, args.shard, progress=not args.quiet, backend=args.backend,
                      address=args.address, repair=args.repair)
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


def policy_options(args) -> dict:
    """The policy options given on the command line (every policy's flags are parsed; None = not given)."""
    from dataclasses import fields

    from workbench.policies import POLICIES

    return {f.name: getattr(args, f.name) for s in POLICIES.specs() if (o := s.options()) is not None
            for f in fields(o) if getattr(args, f.name, None) is not None}


def cmd_train(args) -> int:
    from workbench.cli_args import config_kwargs
    from workbench.policies import POLICIES
    from workbench.train.config import TrainConfig
    from workbench.train.loss import LossConfig
    from workbench.train.profiles import recipe_overrides
    from workbench.train.trainer import train

    cfg = TrainConfig(**config_kwargs(TrainConfig, args), **recipe_overrides(args),
                      loss=LossConfig(**config_kwargs(LossConfig, args)), options=policy_options(args))
    if args.nproc > 1:
        from workbench.train.distributed import spawn

        result = spawn(args.nproc, train, cfg, not args.quiet)
    else:
        from workbench.train.distributed import from_environment

        main_rank = from_environment().main
        result = train(cfg, progress=not args.quiet and main_rank)
        if not main_rank:                    # under torchrun: rank 0 speaks for the job
            return 0
    print(POLICIES.for_variant(cfg.variant).describe(result, cfg.variant, args.out))
    return 0


def cmd_merge(args) -> int:
    from workbench.collect import merge_shards

    n = merge_shards(args.shards, args.out)
    print(f"wrote {args.out}: {n} demos from {len(args.shards)} shards")
    return 0


def cmd_info(args) -> int:
    from workbench.recorders.info import dataset_info, format_info

    info = dataset_info(args.file)
    print(json.dumps(info, indent=2) if args.json else format_info(info))
    return 0


def cmd_verify(args) -> int:
    from workbench.collect import recovery_hint
    from workbench.recorders.hdf5 import verify_dataset

    report = verify_dataset(args.file)
    if not report.ok:
        raise WorkbenchError(f"{report.line(args.file)}; {recovery_hint(report.head, args.file)}")
    print(report.line(args.file))
    return 0


def cmd_show(args) -> int:
    from workbench.recorders.sheet import contact_sheet, demo_gif

    out = args.out or args.file.with_suffix(".sheet.png")
    contact_sheet(args.file, out, args.per_group, args.camera)
    print(f"wrote {out}")
    if args.gif:
        demo_gif(args.file, args.gif, args.demo, camera=args.camera)
        print(f"wrote {args.gif}")
    return 0


def interrupted_hint(args, argv: list[str], started: float) -> str:
    """What to run after Ctrl-C. `train` goes on only with --resume, from a last.pt this run (or the run it
    resumed) wrote; before its first epoch ends nothing is kept, and the same command starts again."""
    if args.command != "train":
        return "run the same command again to resume"
    last = Path(args.out) / "last.pt"
    if args.resume:
        return f"resume with the same command: workbench {shlex.join(argv)}"
    if last.is_file() and last.stat().st_mtime >= started:
        words = [a for a in argv if not (a.startswith("--ov") and "--overwrite".startswith(a))] + ["--resume"]
        return f"resume with: workbench {shlex.join(words)}"
    return "no epoch had ended, so nothing was kept: run the same command again to start over"


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    started = time.time()
    try:
        args = build_parser(argv[0] if argv and not argv[0].startswith("-") else None).parse_args(argv)
    except WorkbenchError as exc:            # a task plugin that does not load, named in one line
        print(f"workbench: error: {one_line(exc)}", file=sys.stderr)
        return 2
    try:
        return COMMANDS[args.command](args)
    except BrokenPipeError:                  # `workbench info FILE | head`: the reader left; say nothing more
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141
    except WorkbenchError as exc:
        print(f"workbench {args.command}: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:
        if exc.errno not in WRITE_ERRORS:
            raise
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"workbench {args.command}: error: {where}cannot write ({exc.strerror}); what was already written "
              "is kept", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"workbench {args.command}: interrupted; {interrupted_hint(args, argv, started)}", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
