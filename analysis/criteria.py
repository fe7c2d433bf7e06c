"""The paper's success criteria (section IV): a circle of radius r about the target, plus a height rule.

pour, stir: TCP xy within r of the rim centre and TCP above the rim.
take_spoon: TCP xy within r of the grasp point and TCP not higher than the spoon's top.
"""
from __future__ import annotations

import numpy as np

ABOVE = {"pour", "stir"}
NOT_ABOVE = {"take_spoon"}
DEFAULT_RADII_CM = (4.5, 2.25)


def distance_xy(tcp, target) -> np.ndarray:
    tcp, target = np.asarray(tcp, dtype=float), np.asarray(target, dtype=float)
    return np.linalg.norm(tcp[..., :2] - target[..., :2], axis=-1)


def height_ok(task: str, tcp_z, height_ref) -> np.ndarray:
    if task in ABOVE:
        return np.asarray(tcp_z) > height_ref
    if task in NOT_ABOVE:
        return np.asarray(tcp_z) <= height_ref
    raise ValueError(f"unknown task {task!r}")


def success(task: str, tcp, target, height_ref, radius: float) -> bool | np.ndarray:
    """Whether the TCP meets the task's criterion at `radius` metres (works on batches too)."""
    tcp = np.asarray(tcp, dtype=float)
    ok = (distance_xy(tcp, target) < radius) & height_ok(task, tcp[..., 2], height_ref)
    return bool(ok) if np.ndim(ok) == 0 else ok


def score(task: str, tcp, target, height_ref: float, radii_cm) -> tuple[float, dict[str, bool]]:
    """One prediction against its target: xy distance (m) and success keyed by radius ("4.5", "2.25")."""
    target = np.asarray(target, dtype=float)
    return float(distance_xy(tcp, target)), {f"{r:g}": bool(success(task, tcp, target, height_ref, r / 100))
                                             for r in radii_cm}
