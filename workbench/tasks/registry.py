"""Every task the workbench knows, by name: the paper's three, the workbench's own, and any installed package's.

ManiSkill's `@register_env`, Ravens' one task a file: a task is a `Task` subclass, registered by `register_task`.
The built-in tasks register the way a user's does, and are declared the way a user's is: as entry points of the
group `workbench.tasks` (pyproject.toml), which the registry loads the first time it is read. A package of one's
own declares

    [project.entry-points."workbench.tasks"]
    wipe_table = "my_tasks.wipe:WipeTable"

and, once installed, its task is collected, trained on, evaluated, rolled out (`workbench/WipeTable-v0`) and tabled
with no change to the workbench. A task's `index` (the HDF5 `task` attribute, the collection's seed stream) is its
own: the built-in tasks number 1..6; one that declares none gets a stable one from its name.
"""
from __future__ import annotations

import importlib
import re
import zlib
from collections.abc import Iterator, Mapping

from workbench.constants import PAPER_TASKS  # noqa: F401  (re-exported: the registry's default task set)
from workbench.errors import WorkbenchError
from workbench.registry import broken, plugin_fault, plugins
from workbench.tasks.base import Task

ENTRY_POINTS = "workbench.tasks"
# the built-in tasks' modules, imported (so registered, as a user's are) on the registry's first use; they are also
# declared as entry points (pyproject.toml), which find the same classes again
BUILT_IN = ("pour", "take_spoon", "stir", "add_sugar", "stow_spoon", "place_cup")
NAME = re.compile(r"[a-z][a-z0-9_]*\Z")
PLUGIN_INDEX_BASE = 1000                         # a task without an index of its own gets one above every built-in


def env_name(task: str) -> str:
    """A task's Gymnasium name: take_spoon -> TakeSpoon (workbench/TakeSpoon-v0)."""
    return "".join(part.capitalize() for part in task.split("_"))


class TaskRegistry(Mapping[str, Task]):
    """name -> Task, in index order; entry points are read on first use (so importing the workbench stays cheap)."""

    def __init__(self) -> None:
        self._tasks: dict[str, Task] = {}
        self._loaded = False

    def register(self, cls: type[Task]) -> type[Task]:
        """Register a Task subclass (a class decorator). A name or index already taken by another task is an error."""
        if not (isinstance(cls, type) and issubclass(cls, Task)):
            raise WorkbenchError(f"register_task takes a Task subclass, got {cls!r}")
        name = getattr(cls, "name", None)
        if not isinstance(name, str) or not NAME.match(name):
            raise WorkbenchError(f"{cls.__qualname__}: a task's name must be lower_case_with_underscores, got {name!r}")
        if name in self._tasks:
            if type(self._tasks[name]) is cls or _same_class(type(self._tasks[name]), cls):
                return cls
            raise WorkbenchError(f"task {name!r} is registered twice: {_where(type(self._tasks[name]))} and {_where(cls)}")
        if "index" not in vars(cls):          # its own, not a parent task's
            cls.index = PLUGIN_INDEX_BASE + zlib.crc32(name.encode()) % 1_000_000
        taken = {t.index: n for n, t in self._tasks.items()}
        if cls.index in taken:
            raise WorkbenchError(f"task {name!r} has index {cls.index}, which task {taken[cls.index]!r} has already")
        try:
            task = cls()
        except TypeError as e:                  # an abstract method left out
            raise WorkbenchError(f"task {name!r} ({_where(cls)}) cannot be made: {e}") from None
        self._tasks[name] = task
        return cls

    def load(self) -> None:
        """Read the installed packages' `workbench.tasks` entry points (once, all of them): one that does not load,
        is not a Task, cannot be made or repeats a name is left out with a warning, the others kept whatever order
        they are read in."""
        if self._loaded:
            return
        self._loaded = True
        for name in BUILT_IN:
            importlib.import_module(f"workbench.tasks.{name}")
        for ep, obj in plugins(ENTRY_POINTS, "task"):
            if ep.name in self._tasks and (type(self._tasks[ep.name]) is obj or not isinstance(obj, type)
                                           or _same_class(type(self._tasks[ep.name]), obj)):
                continue                                  # a built-in's declaration, or a module that registered it
            try:
                if not (isinstance(obj, type) and issubclass(obj, Task)):
                    raise WorkbenchError(f"names {obj!r}, not a Task subclass")
                self.register(obj)
                if ep.name not in self._tasks:
                    raise WorkbenchError(f"registered no task of that name (its class is named {obj.name!r})")
            except WorkbenchError as e:
                broken(ENTRY_POINTS, ep, "task", str(e))

    def __getitem__(self, name: str) -> Task:
        self.load()
        if name not in self._tasks:
            raise KeyError(name)
        return self._tasks[name]

    def __iter__(self) -> Iterator[str]:
        self.load()
        return iter(sorted(self._tasks, key=lambda n: self._tasks[n].index))

    def __len__(self) -> int:
        self.load()
        return len(self._tasks)

    def __contains__(self, name: object) -> bool:
        self.load()
        return name in self._tasks

    def ordered(self, names) -> tuple[str, ...]:
        """`names` (registered tasks) in the registry's order: the order of a model's classes."""
        names = set(names)
        unknown = sorted(n for n in names if n not in self)
        if unknown:
            raise WorkbenchError(unknown_task(unknown[0]))
        return tuple(n for n in self if n in names)


def unknown_task(name: str) -> str:
    fault = plugin_fault(ENTRY_POINTS, name)
    if fault is not None:
        return f"task {name!r} is not available: {fault}"
    return f"unknown task {name!r}: registered are {', '.join(TASKS)}"


def _where(cls: type) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


def _same_class(a: type, b: type) -> bool:
    """The same class imported twice (a module run as a script, then imported): not a conflict."""
    return _where(a) == _where(b)


TASKS = TaskRegistry()
register_task = TASKS.register


def get_task(name: str) -> Task:
    """The registered task `name`; an unknown one is a one-line error naming those there are (or, for a plug-in
    that was left out, why)."""
    if name not in TASKS:
        raise WorkbenchError(unknown_task(name))
    return TASKS[name]
