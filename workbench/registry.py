"""Names of one kind of model part (backbones, variants, fusions) -> what builds or describes each, in the order
they were registered; the command line's choices and every "unknown ... (choose from ...)" come from here."""
from __future__ import annotations

import importlib
from collections.abc import Iterator
from importlib import metadata
from typing import Any, Generic, TypeVar

from workbench.errors import WorkbenchError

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


def plugins(group: str, kind: str) -> Iterator[tuple[metadata.EntryPoint, Any]]:
    """Each installed entry point of `group`, by name, with the object it names; one that cannot be loaded is a
    one-line error naming it (a `kind` plugin): what the task and policy registries read."""
    for ep in sorted(metadata.entry_points(group=group), key=lambda e: e.name):
        try:
            obj = ep.load()
        except Exception as e:
            raise WorkbenchError(f"{kind} plugin {ep.name!r} ({ep.value}) failed to load: {type(e).__name__}: {e}") from None
        yield ep, obj
