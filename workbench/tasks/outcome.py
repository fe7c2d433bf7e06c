"""Whether a task was done, judged by physics: the record every task's judge returns, and what judges share.

The paper scores where the TCP ends; a person scores whether the water went in, the spoon came up, the coffee
was stirred. A `Judge` watches one episode step by step (the expert's, a closed-loop prediction's, a Gymnasium
episode's: the same code) and returns an `Outcome`. Each task's judge lives in the task's own file, beside its
paper criterion (ManiSkill's `evaluate`); the thresholds are in the catalogue's [outcomes].
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from workbench.bullet import in_frame, link_frame, p
from workbench.constants import PHYSICS_HZ

if TYPE_CHECKING:
    from workbench.scenes.catalogue import Catalogue
    from workbench.tasks.base import SceneSpec
    from workbench.world import World


@dataclass(frozen=True)
class Outcome:
    """A task's physical result: `success` (None where it is not judged, e.g. a pour collected without water)
    and the continuous figures behind it, by name (share poured, lift height, time inside...)."""
    success: bool | None
    figures: dict[str, float] = field(default_factory=dict)

    def meta(self) -> dict:
        """As stored in a demo's ep_meta["outcome"] and in results rows."""
        return {"success": self.success, **{k: round(float(v), 4) for k, v in self.figures.items()}}

    @classmethod
    def from_meta(cls, d: dict) -> "Outcome":
        return cls(d.get("success"), {k: float(v) for k, v in d.items() if k != "success"})


class Judge(ABC):
    """Watches one episode of one task and decides its outcome.

    `step()` after every physics step; `decided()` once nothing more can change the verdict (a Gymnasium
    episode then terminates; after the last motion physics runs on until it is, at most `wait_s`)."""

    def __init__(self, world: "World", spec: "SceneSpec", cat: "Catalogue"):
        self.world, self.spec, self.cat, self.o = world, spec, cat, cat.outcomes
        self.t = 0                       # physics steps seen

    @property
    def wait_s(self) -> float:
        """How long physics may run on after the last motion for the verdict to settle."""
        return self.o.settle_s + self.o.hold_s

    def step(self) -> None:
        self.t += 1

    @abstractmethod
    def decided(self) -> bool:
        """True once the verdict can no longer change."""

    @abstractmethod
    def outcome(self) -> Outcome:
        """The verdict now (the final one once `decided`)."""

    def progress(self) -> float:
        """How far along its own stages the task is now, in [0, 1], from the figures behind the verdict: the dense
        reward's task term (envs/rewards.py). Here 1 once judged a success; a task whose figures say more says so."""
        return 1.0 if self.outcome().success else 0.0


def seconds(steps: int) -> float:
    return steps / PHYSICS_HZ


def tilt_deg(orn) -> float:
    """Angle in degrees between a body's z axis and the world's (0: upright): the rotation matrix's (2, 2) element,
    read without building the matrix (a judge asks at every other physics step)."""
    z = p.getMatrixFromQuaternion(orn)[8]
    return math.degrees(math.acos(min(1.0, max(-1.0, z))))


def _rotation(orn) -> np.ndarray:
    return np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)


def local_point(world: "World", body: int, xyz) -> np.ndarray:
    """A point fixed in `body`'s frame (its URDF origin), in world coordinates."""
    return point_in_world(link_frame(world.bc, body), xyz)


def point_in_world(frame: tuple, xyz) -> np.ndarray:
    """A point fixed in the frame (position, quaternion) `frame`, in world coordinates."""
    pos, orn = frame
    return np.asarray(pos) + _rotation(orn) @ np.asarray(xyz, dtype=float)


def in_cup_frame(world: "World", cup: int, point) -> np.ndarray:
    """`point` in the frame of `cup` (origin at its bottom centre, z along its axis)."""
    return in_frame(world.bc, cup, point)[0]
