"""Every `--help` shows each option's default, the real one: read here from the configs and constants that hold it."""
from __future__ import annotations

import argparse
import re
from dataclasses import fields

import pytest

from tests.helpers import cli_here
from workbench.cli_help import DefaultsHelpFormatter, shown_value


def flag_blocks(text: str) -> dict[str, str]:
    """--help's text, one entry per option (by its first spelling): its invocation and help on one line."""
    blocks: dict[str, list[str]] = {}
    current: list[str] | None = None
    for line in text.splitlines():
        if m := re.match(r"  (--?[\w-]+)", line):
            current = blocks.setdefault(m[1], [])
        elif not line.startswith("   "):            # a section's title, or the blank line before one
            current = None
        if current is not None:
            current.append(line)
    return {k: " ".join(" ".join(v).split()) for k, v in blocks.items()}


@pytest.fixture(scope="module")
def helps() -> dict[str, dict[str, str]]:
    """`workbench CMD --help` of the four commands, in this interpreter, wide enough that no line wraps."""
    mp = pytest.MonkeyPatch()
    mp.setenv("COLUMNS", "1000")                      # argparse's width: no value split at a hyphen
    try:
        out = {}
        for cmd in ("collect", "train", "evaluate", "rollout"):
            proc = cli_here(cmd, "--help")
            assert proc.returncode == 0, proc.stderr
            out[cmd] = flag_blocks(proc.stdout)
        return out
    finally:
        mp.undo()


def defaults_of(cls: type) -> dict:
    return {f.name: f.default for f in fields(cls)}


def test_collect_shows_its_configs_defaults(helps):
    from workbench.cli import DATASET_OUT
    from workbench.collect.config import PAPER_COUNTS, CollectConfig
    from workbench.tasks import PAPER_TASKS

    h, d = helps["collect"], defaults_of(CollectConfig)
    w, ht = d["resolution"]
    assert f"(default: {w}x{ht})" in h["--resolution"]
    assert f"(default: {d['seed']})" in h["--seed"]
    assert f"(default: {d['record_hz']:g})" in h["--record-hz"]
    assert f"(default: {','.join(d['cameras'])})" in h["--cameras"]
    assert f"(default: {d['water']})" in h["--water"]
    assert f"(default: {DATASET_OUT})" in h["--out"]
    assert f"(default: {' '.join(PAPER_TASKS)})" in h["--tasks"]
    for scene, n in PAPER_COUNTS.items():
        assert f"(default: {n})" in h[f"--{scene}"]
    assert "(default: none)" in h["--perturb"]


def test_train_shows_the_configs_defaults_and_each_profiles(helps):
    from workbench.policies.bc.config import BCOptions
    from workbench.train.config import TrainConfig
    from workbench.train.loss import LossConfig
    from workbench.train.profiles import PROFILES

    h, d = helps["train"], defaults_of(TrainConfig)
    for name in ("out", "variant", "profile", "seed", "device", "fusion"):
        assert f"(default: {d[name]})" in h[f"--{name}"], name
    assert f"(default: {defaults_of(LossConfig)['l2']:g})" in h["--lambda-prediction"]
    assert f"(default: {defaults_of(BCOptions)['chunk']})" in h["--chunk"]
    lrs = ", ".join(f"{n} {p.recipe.lr:g}" for n, p in PROFILES.items())
    assert f"(default: the profile's: {lrs})" in h["--lr"]
    for n, p in PROFILES.items():                     # an MSRnet run's epochs, and a BC run's
        assert f"{n} {p.recipe.epochs}" in h["--epochs"] and f"{n} {p.bc_epochs}" in h["--epochs"]
        assert f"{n} {p.precision}" in h["--precision"]
    if len({p.compile for p in PROFILES.values()}) == 1:
        assert f"(default: {shown_value(PROFILES['cpu'].compile)} in every profile)" in h["--compile"]


def test_evaluate_and_rollout_show_theirs(helps):
    from workbench.envs.coffee import DEFAULT_RESOLUTION, MAX_EPISODE_STEPS
    from workbench.envs.rollout import STEP_TIMEOUT_S
    from workbench.tasks import PAPER_RADII_CM

    ev, ro = helps["evaluate"], helps["rollout"]
    assert f"(default: {' '.join(f'{r:g}' for r in PAPER_RADII_CM)})" in ev["--radii"]
    assert "(default: test)" in ev["--split"] and "(default: the checkpoint's" in ev["--precision"]
    assert "(default: the dataset the checkpoint names)" in ev["--dataset"]
    assert f"(default: {MAX_EPISODE_STEPS})" in ro["--max-episode-steps"]
    assert f"(default: {STEP_TIMEOUT_S:g})" in ro["--step-timeout"]
    assert "{}x{}".format(*DEFAULT_RESOLUTION) in ro["--resolution"]
    assert "(default: 0)" in ro["--seed"] and "(default: expert)" in ro["--policy"]


def test_every_option_of_every_command_says_its_default():
    """A flag added without a default in its help (argparse's None, which --help would not show) fails here."""
    from workbench.cli import build_parser

    top = build_parser()
    commands = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction)).choices
    missing, misleading = [], []
    for name, parser in commands.items():
        text = " ".join(parser.format_help().split())
        misleading += [f"{name}: {m}" for m in re.findall(r"\(default: (?:None|False|True|\[\]|\(\))\)", text)]
        blocks = flag_blocks(parser.format_help())
        for a in parser._actions:
            switch = a.nargs == 0 and a.default in (False, argparse.SUPPRESS)     # off unless given, or --help
            if a.option_strings and not a.required and not switch and "default" not in blocks[a.option_strings[0]].lower():
                missing.append(f"{name} {a.option_strings[0]}")
    assert not missing and not misleading, (missing, misleading)


def test_the_formatter_shows_defaults_as_typed_and_never_none():
    p = argparse.ArgumentParser(prog="x", formatter_class=DefaultsHelpFormatter)
    p.add_argument("--size", metavar="WxH", default=(64, 48), help="frame size")
    p.add_argument("--names", default=("a", "b"), help="comma-separated")
    p.add_argument("--mu", nargs=2, type=float, default=(0.5, 0.25))
    p.add_argument("--share", default="50%", help="a 100%% share is 1")
    p.add_argument("--later", help="filled in later")
    p.add_argument("--own", default=3, help="N (default: three)")
    p.add_argument("--on", action="store_true", help="a switch")
    h = flag_blocks(p.format_help())
    assert h["--size"].endswith("frame size (default: 64x48)")
    assert h["--names"].endswith("(default: a,b)") and h["--mu"].endswith("(default: 0.5 0.25)")
    assert h["--share"].endswith("a 100% share is 1 (default: 50%)")     # % is argparse's: escaped, not formatted
    assert h["--later"].endswith("filled in later") and h["--on"].endswith("a switch")
    assert h["--own"].count("default") == 1
    assert p.parse_args([]).size == (64, 48)                            # the shown copy left the action as it was
    assert [a.help for a in p._actions if a.dest == "size"] == ["frame size"]
