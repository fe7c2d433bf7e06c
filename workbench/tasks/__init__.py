"""The three coffee tasks of the paper, one a file; `TASKS` in the paper's order (task 1..3)."""
from __future__ import annotations

from workbench.tasks.base import (
    PAPER_RADII_CM,
    PAPER_RADIUS_KEYS,
    SCENE_CHOICES,
    SCENE_TYPES,
    SceneSpec,
    Task,
    distance_xy,
    radius_key,
)
from workbench.tasks.pour import Pour
from workbench.tasks.stir import Stir
from workbench.tasks.take_spoon import TakeSpoon

TASKS: dict[str, Task] = {t.name: t for t in (Pour(), TakeSpoon(), Stir())}
TASK_NAMES: tuple[str, ...] = tuple(TASKS)


def get_task(name: str) -> Task:
    if name not in TASKS:
        raise ValueError(f"unknown task {name!r}")
    return TASKS[name]


def success(task: str, tcp, target, height_ref, radius: float):
    """Whether the TCP meets `task`'s criterion at `radius` metres (the task's own `success`)."""
    return get_task(task).success(tcp, target, height_ref, radius)


def score(task: str, tcp, target, height_ref: float, radii_cm=PAPER_RADII_CM) -> tuple[float, dict[str, bool]]:
    return get_task(task).score(tcp, target, height_ref, radii_cm)


__all__ = ["TASKS", "TASK_NAMES", "SCENE_CHOICES", "SCENE_TYPES", "PAPER_RADII_CM", "PAPER_RADIUS_KEYS", "SceneSpec", "Task",
           "distance_xy", "get_task", "radius_key", "score", "success"]
