"""How to get a whole file back: the `workbench collect` command that makes a file's content again, read from its
header, and the one line that says to move the damaged file away and run it."""
from __future__ import annotations

import shlex
from pathlib import Path

from workbench.cameras import DEFAULT_CAMERAS
from workbench.collect.config import config_from_header
from workbench.recorders.meta import DatasetMeta

REMAKE = "collection is deterministic, so it remakes identical data"


def remake_command(head: dict, out: Path) -> str:
    """The `workbench collect` command that makes this file's content again (from its header's job)."""
    cfg = config_from_header(head)
    counts = dict(cfg.counts)
    shard = DatasetMeta(head).shard
    return " ".join(["workbench collect --tasks", *cfg.tasks, f"--simple {counts.get('simple', 0)}",
                     f"--complex {counts.get('complex', 0)}", f"--seed {cfg.seed}",
                     f"--resolution {cfg.resolution[0]}x{cfg.resolution[1]}", f"--record-hz {cfg.record_hz:g}",
                     *(["--depth"] if cfg.depth else []),
                     *([f"--water {cfg.water}"] if cfg.water != "particles" else []),
                     *([f"--cameras {','.join(cfg.cameras)}"] if cfg.cameras != DEFAULT_CAMERAS else []),
                     *(["--perturb", *(f"{n}={lv:g}" for n, lv in cfg.perturb)] if cfg.perturb else []),
                     *(["--randomise", *(f"{n}={lv:g}" for n, lv in cfg.randomise)] if cfg.randomise else []),
                     *([f"--shard {shard[0]}/{shard[1]}"] if shard else []),
                     f"--out {shlex.quote(str(out))}"])


def recovery_hint(head: dict, out: Path) -> str:
    """How to get a whole file back without touching the damaged one: move it away, make it again."""
    try:
        command = remake_command(head, out)
    except (KeyError, TypeError, ValueError):
        return f"move {out} away and run the command that made it again: {REMAKE}"
    return f"move it away (e.g. mv {out} {out}.damaged) and run `{command}`: {REMAKE}"
