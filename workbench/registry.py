"""Names of one kind of model part (backbones, variants, fusions) -> what builds or describes each, in the order
they were registered; the command line's choices and every "unknown ... (choose from ...)" come from here."""
from __future__ import annotations

import importlib
import warnings
from collections.abc import Iterator
from importlib import metadata
from typing import Any, Generic, TypeVar

from workbench.errors import WorkbenchError, first_line

T = TypeVar("T")


class Registry(Generic[T]):
    """One kind's entries by name (robomimic's algorithm registry, LeRobot's policy choices)."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._entries: dict[str, T] = {}

    def add(self, name: str, entry: T) -> T:
        """Register `entry` as `name`; a name registered twice is a programming error, said at import."""
        if name in self._entries:
            raise ValueError(f"{self.kind} {name!r} is registered twice")
        self._entries[name] = entry
        return entry

    def get(self, name: str) -> T:
        if name not in self._entries:
            raise WorkbenchError(f"unknown {self.kind} {name!r} (choose from {', '.join(self._entries)})")
        return self._entries[name]

    def names(self) -> tuple[str, ...]:
        return tuple(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)


def resolve(ref: str) -> Any:
    """"module:attribute" -> the attribute, its module imported now: how a registry entry names a part it loads
    only when used (policies, studies)."""
    module, _, attr = ref.partition(":")
    return getattr(importlib.import_module(module), attr)


class PluginWarning(UserWarning):
    """A broken plug-in, left out: everything else works (filter it like any warning)."""


BROKEN: dict[tuple[str, str], str] = {}      # (group, entry point name) -> why it was left out, said once


def broken(group: str, ep: metadata.EntryPoint, kind: str, why: str) -> None:
    """Leave a plug-in out: one warning naming its distribution and entry point, the first time only; a command
    that needs it asks `plugin_fault` and says why in its one line."""
    key = (group, ep.name)
    if key in BROKEN:
        return
    dist = getattr(getattr(ep, "dist", None), "name", None) or "an installed package"
    BROKEN[key] = f"{kind} plugin {ep.name!r} ({ep.value}, from {dist}) {why}"
    warnings.warn_explicit(f"{BROKEN[key]}; left out", PluginWarning, filename="workbench", lineno=0)


def plugin_fault(group: str, name: str) -> str | None:
    """Why the plug-in `name` of `group` was left out; None when none by that name was."""
    return BROKEN.get((group, name))


def plugins(group: str, kind: str) -> Iterator[tuple[metadata.EntryPoint, Any]]:
    """Each installed entry point of `group`, by name, with the object it names; one that cannot be loaded is
    left out with a warning (`broken`), so that one bad package breaks only itself: what the task and policy
    registries and the CLI's commands read."""
    for ep in sorted(metadata.entry_points(group=group), key=lambda e: e.name):
        try:
            obj = ep.load()
        except Exception as e:
            broken(group, ep, kind, f"failed to load: {type(e).__name__}: {first_line(e)}")
            continue
        yield ep, obj
