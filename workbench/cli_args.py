"""Argument types for the `workbench` CLI: a bad value is one line and exit 2 (argparse), before any work; and the
flags a config dataclass declares (its fields' metadata), made for argparse."""
from __future__ import annotations

import argparse
import math
import re
import typing
from collections.abc import Callable, Iterable
from dataclasses import MISSING, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from workbench.cli_help import typed, with_default
from workbench.constants import FRAME_SIDES
from workbench.errors import WorkbenchError
from workbench.registry import Registry


def parse_resolution(value: Any, what: str = "resolution") -> tuple[int, int]:
    """A frame size given as "WxH" or a (W, H) pair of integers, each side within FRAME_SIDES: parsed, never indexed
    (so "64x48" is not a 6x4 image), ValueError naming `what` otherwise."""
    lo, hi = FRAME_SIDES
    if isinstance(value, str):
        m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", value)
        pair: Any = (int(m[1]), int(m[2])) if m else None
    else:
        try:
            pair = tuple(value)
        except TypeError:
            pair = None
    if (pair is None or len(pair) != 2 or any(isinstance(v, bool) or not isinstance(v, (int, np.integer)) for v in pair)
            or not all(lo <= v <= hi for v in pair)):
        raise ValueError(f"{what}: expected WxH (or a pair of integers) with each side in [{lo}, {hi}], got {value!r}")
    return int(pair[0]), int(pair[1])


def resolution(text: str) -> tuple[int, int]:
    try:
        return parse_resolution(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).split(": ", 1)[1]) from None


def shard(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"(\d+)/(\d+)", text)
    if not m or int(m[2]) < 1 or int(m[1]) >= int(m[2]):
        raise argparse.ArgumentTypeError(f"expected K/N with 0 <= K < N, got {text!r}")
    return int(m[1]), int(m[2])


def number(kind, ok, rule: str):
    """An argparse type: `kind` parsed from the text, finite, and meeting `ok` (else "must be <rule>")."""
    def parse(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not {'an integer' if kind is int else 'a number'}: {text!r}") from None
        if not math.isfinite(v) or not ok(v):
            raise argparse.ArgumentTypeError(f"must be {rule}, got {text!r}")
        return v
    return parse


def positive(kind):
    return number(kind, lambda v: v > 0, "a finite positive number")


nonneg_float = number(float, lambda v: v >= 0, "a finite number >= 0")
finite = number(float, lambda v: True, "a finite number")
nonneg_int = number(int, lambda v: v >= 0, ">= 0")


SEED_MAX = 2**63 - 1           # numpy's SeedSequence and torch's manual_seed both take it
seed = number(int, lambda v: 0 <= v <= SEED_MAX, f"an integer in [0, {SEED_MAX}]")


def bounded(kind, low, high, what: str = ""):
    """A number in [low, high]: bounds that a 2-core, 24 GiB machine (or the simulator) can hold."""
    return number(kind, lambda v: low <= v <= high, f"in [{low}, {high}]{what}")


def image_path(*suffixes: str):
    """An output image path, checked before any work: a known extension, a parent folder that exists, and not a
    folder itself. Whether that folder takes a file is asked by the one probe (workbench/paths.py) just before the
    image is made, so a sheet already drawn is kept when the GIF after it cannot be written."""
    def parse(text: str) -> Path:
        p = Path(text)
        if p.is_dir():
            raise argparse.ArgumentTypeError(f"{text!r} is a folder")
        if p.suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(f"{text!r}: the extension must be one of {', '.join(suffixes)}")
        parent = p.parent if str(p.parent) else Path(".")
        if not parent.is_dir():
            raise argparse.ArgumentTypeError(f"{text!r}: its folder {str(parent)!r} does not exist")
        return p
    return parse


def camera_names(text: str) -> tuple[str, ...]:
    """An argparse type: comma-separated camera names of the catalogue, agentview first."""
    from workbench.cameras import parse_cameras
    from workbench.scenes.catalogue import load_catalogue

    try:
        return parse_cameras(text, load_catalogue())
    except WorkbenchError as exc:           # argparse names the flag itself
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--cameras: ")) from None


def one_of(registry: Registry[Any]) -> Callable[[str], str]:
    """An argparse type for a name of `registry` (workbench/registry.py): an unknown one is the registry's own line
    ("unknown backbone 'x' (choose from ...)")."""
    def parse(text: str) -> str:
        try:
            registry.get(text)
        except WorkbenchError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        return text
    return parse


def listing(names: Iterable[str], about: dict[str, str] | None = None) -> str:
    """Names for --help, "a | b (what b is) | c"."""
    about = about or {}
    return " | ".join(f"{n} ({about[n]})" if about.get(n) else n for n in names)


def flag(default: Any = MISSING, help: str | None = None, *, metavar: str | None = None,
         choices: tuple[str, ...] | Callable[[], Iterable[str]] | None = None, rule: str | None = None,
         names: tuple[str, ...] | None = None, parse: Callable[[str], Any] | None = None, nargs: str | int | None = None,
         default_factory: Any = MISSING) -> Any:
    """A config field and the command-line flag it is (add_dataclass_flags): its help and metavar, its choices (names,
    or a function giving a registry's names when the parser is built), the rule its number meets ("positive",
    "nonneg"), or a `parse` function of the text; `names`, the flag's spellings (default --field-name); `nargs`."""
    meta = {"help": help, "metavar": metavar, "choices": choices, "rule": rule, "names": names, "parse": parse,
            "nargs": nargs, "flag": True}
    if default_factory is not MISSING:
        return field(default_factory=default_factory, metadata=meta)
    return field(default=default, metadata=meta)


NUMBER_RULES: dict[tuple[str, type], Callable[[str], Any]] = {
    ("positive", int): positive(int), ("positive", float): positive(float),
    ("nonneg", int): nonneg_int, ("nonneg", float): nonneg_float}


def _number_kind(kind: Any) -> type:
    """int or float from a field's type, `int | None` included."""
    args = [a for a in typing.get_args(kind) if a is not type(None)] or [kind]
    return args[0]


def add_dataclass_flags(group: Any, cls: type, overrides: bool = True,
                        said: Callable[[str], str] | None = None) -> None:
    """One flag per flag() field of dataclass `cls`, from the field's metadata (help, metavar, choices, the number's
    rule or a parse function, spellings, nargs). `overrides`: every default None (the field's value comes from
    elsewhere, a profile's recipe) and a bool an --x / --no-x pair; else the field's own default, and a bool that
    defaults to False a plain switch. --help shows the field's default (cli_help); for overrides, `said(name)` says
    in words what stands in for a flag not given (else the field's own default does)."""
    kinds = typing.get_type_hints(cls)
    for f in fields(cls):
        meta, kind = f.metadata, kinds[f.name]
        if not meta.get("flag"):
            continue
        kw: dict[str, Any] = {k: meta[k] for k in ("help", "metavar", "nargs") if meta.get(k)}
        default = None if overrides else (f.default if f.default is not MISSING else None)
        if overrides:            # None: what stands in for a flag not given is said in words
            own = None if f.default in (MISSING, None) else typed(f.default, meta.get("nargs"), meta.get("metavar"))
            kw["help"] = with_default(kw.get("help"), said(f.name) if said else own)
        if f.default is MISSING and f.default_factory is MISSING:      # a field the config cannot do without
            kw["required"] = True
        if kind is bool or kind == (bool | None):
            if overrides or default is None:
                kw |= {"action": argparse.BooleanOptionalAction, "default": None}
            else:
                kw |= {"action": "store_true", "default": default}
        else:
            kw["default"] = default
            choices = meta.get("choices")
            if choices is not None:
                kw["choices"] = list(choices() if callable(choices) else choices)
                kw["type"] = _named(str(meta.get("metavar") or f.name).lower().replace("_", " "), kw["choices"])
            elif meta.get("parse"):
                kw["type"] = meta["parse"]
            elif meta.get("rule"):
                kw["type"] = NUMBER_RULES[meta["rule"], _number_kind(kind)]
        group.add_argument(*(meta.get("names") or (f"--{f.name.replace('_', '-')}",)), dest=f.name, **kw)


def _named(kind: str, names: list[str]) -> Callable[[str], str]:
    """An argparse type for one of `names`, whose error is the registries' line ("unknown backbone 'x' (choose from
    ...)")."""
    def parse(text: str) -> str:
        if text not in names:
            raise argparse.ArgumentTypeError(f"unknown {kind} {text!r} (choose from {', '.join(names)})")
        return text
    return parse


def config_kwargs(cls: type, args: Any) -> dict[str, Any]:
    """The flag() fields of dataclass `cls` from parsed flags, leaving out those not given (None): the config's own
    default stands for them."""
    kinds = typing.get_type_hints(cls)
    out = {}
    for f in fields(cls):
        v = getattr(args, f.name, None)
        if f.metadata.get("flag") and v is not None:
            out[f.name] = tuple(v) if isinstance(v, list) and "tuple" in str(kinds[f.name]) else v
    return out


# a command as a parser table holds it: (its --help line, how its flags are added, its function)
Command = tuple[str, Callable[[argparse.ArgumentParser], None], Callable[..., int]]


def add_commands(sub: Any, commands: dict[str, Command], command: str | None) -> dict[str, Callable[..., int]]:
    """Add each of `commands` as a subparser of `sub`, with its flags only where it is the `command` being run (or
    where none is named: `--help` lists them all): the others' flags may import torch, seconds a call for nothing.
    Returns name -> command function."""
    for name, (help_text, add_args, _) in commands.items():
        parser = sub.add_parser(name, help=help_text)
        if command in (None, name):
            add_args(parser)
    return {name: fn for name, (_, _, fn) in commands.items()}


def add_precision_arg(p: argparse.ArgumentParser, default: str) -> None:
    from workbench.train.precision import PRECISIONS

    p.add_argument("--precision", choices=PRECISIONS, default=None,
                   help=with_default("arithmetic of the model's forward and backward: fp32, bf16 (autocast; weights, "
                                     "loss and FK stay fp32), fp16 (GPUs), auto (bf16 where the device has it natively)",
                                     default))
