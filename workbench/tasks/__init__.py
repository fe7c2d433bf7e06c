"""The three coffee tasks of the paper, one a file; `TASKS` in the paper's order (task 1..3)."""
from __future__ import annotations

from workbench.tasks.base import SCENE_TYPES, SceneSpec, Task
from workbench.tasks.pour import Pour
from workbench.tasks.stir import Stir
from workbench.tasks.take_spoon import TakeSpoon

TASKS: dict[str, Task] = {t.name: t for t in (Pour(), TakeSpoon(), Stir())}
TASK_NAMES: tuple[str, ...] = tuple(TASKS)

__all__ = ["TASKS", "TASK_NAMES", "SCENE_TYPES", "SceneSpec", "Task"]
