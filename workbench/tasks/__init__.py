"""The coffee tasks, one a file, in a registry (registry.py): the paper's three (tasks 1..3, `PAPER_TASKS`), the
workbench's own, and any an installed package declares (entry points `workbench.tasks`). `TASKS` reads them all the
first time it is asked (importing this package imports no task, and so no simulator)."""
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
from workbench.tasks.registry import PAPER_TASKS, TASKS, env_name, get_task, register_task


def success(task: str, tcp, target, height_ref, radius: float):
    """Whether the TCP meets `task`'s criterion at `radius` metres (the task's own `success`)."""
    return get_task(task).success(tcp, target, height_ref, radius)


def score(task: str, tcp, target, height_ref: float, radii_cm=PAPER_RADII_CM) -> tuple[float, dict[str, bool]]:
    return get_task(task).score(tcp, target, height_ref, radii_cm)


__all__ = ["TASKS", "PAPER_TASKS", "SCENE_CHOICES", "SCENE_TYPES", "PAPER_RADII_CM", "PAPER_RADIUS_KEYS", "SceneSpec", "Task",
           "distance_xy", "env_name", "get_task", "radius_key", "register_task", "score", "success"]
