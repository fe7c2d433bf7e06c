"""`--help` that shows every option's default, by one formatter that the CLI's parser class sets, so that every
subcommand's parser (a plug-in's included) has it. A default argparse does not hold (None: filled in later from a
profile, a checkpoint or a dataset) is said in the option's own help, in words; it is never shown as "None"."""
from __future__ import annotations

import argparse
import copy
import re
from typing import Any

SAID = re.compile(r"\bdefault\b", re.IGNORECASE)    # a help that already says its default in its own words


def shown_value(value: Any, sep: str = " ") -> str:
    """A default as one would type it: on/off, 0.002 (floats in %g), items joined by `sep` (none if empty)."""
    if isinstance(value, bool):
        return "on" if value else "off"
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, (list, tuple)):
        return sep.join(shown_value(v, sep) for v in value) if value else "none"
    return str(value)


def typed(value: Any, nargs: Any = None, metavar: Any = None) -> str:
    """A default as an option of this nargs and metavar is given it: a tuple typed as one word is WxH or
    comma-separated, one of several words space-separated."""
    single = nargs in (None, argparse.OPTIONAL)
    return shown_value(value, ("x" if metavar == "WxH" else ",") if single else " ")


def with_default(help: str | None, words: str | None) -> str | None:
    """`help` ending in "(default: words)" (nothing added for no words), escaped for argparse's %-formatting."""
    if not words:
        return help
    text = f"(default: {words.replace('%', '%%')})"
    return f"{help} {text}" if help else text


def default_words(action: argparse.Action) -> str | None:
    """What --help shows as `action`'s default, None for nothing: a switch (its default is off), a required option, a
    default argparse does not hold, or a help that already says it."""
    if (action.default is None or action.default is argparse.SUPPRESS or action.required or action.nargs == 0
            or (action.help and SAID.search(action.help))):
        return None
    return typed(action.default, action.nargs, action.metavar)


class DefaultsHelpFormatter(argparse.HelpFormatter):
    """argparse's formatter with each option's default after its help (argparse.ArgumentDefaultsHelpFormatter's job,
    without its "(default: None)" and "(default: False)", and with tuples as they are typed)."""

    def _format_action(self, action: argparse.Action) -> str:
        words = default_words(action)
        if words is None:
            return super()._format_action(action)
        shown = copy.copy(action)             # the parser's own action keeps its help
        shown.help = with_default(action.help, words)
        return super()._format_action(shown)
