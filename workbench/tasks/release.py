"""What the tasks that set a thing down share (add_sugar, stow_spoon, place_cup): the expert's way (carried shut
onto the goal pose, let go there, straight up), and a judge that waits for the released object to come to rest
before it decides where it ended."""
from __future__ import annotations

from abc import abstractmethod

import numpy as np

from workbench.arm import PlanarIK
from workbench.scenes.catalogue import Catalogue
from workbench.tasks.base import Plan, SceneSpec, Segment, Task, line
from workbench.tasks.outcome import Judge, Outcome, seconds

OPEN, HOLD = 0.7, 0.0          # the gripper command that lets go, and the one that holds (a held object's home)
RELEASE_ABOVE = (OPEN + HOLD) / 2
REST_S = 0.15                  # a released object slower than the catalogue's rest_speed this long has come to rest
OPEN_S, LIFT_S = 0.3, 0.5


class SetDown(Task):
    """A task whose held object is set down: the label is the pose it is let go in, the gripper open. The expert
    comes down onto it from `descent.offset` above with the object held, opens, and rises as far again; a predicted
    goal is reached the same way (`approach`), the object let go only if its gripper opens (expert.releases)."""
    home_gripper = HOLD
    release_above = RELEASE_ABOVE
    first = "approach"                 # the name of the expert's first segment

    @abstractmethod
    def goal_point(self, spec: SceneSpec) -> np.ndarray:
        """Where the TCP lets go."""

    def goal_ok(self, ik: PlanarIK, goal: np.ndarray) -> bool:
        """A further condition on the goal (a task's own pitches)."""
        return True

    def plan(self, spec: SceneSpec, cat: Catalogue, ik: PlanarIK) -> Plan | None:
        d = self.descent
        goal = self.goal_point(spec)
        pre = ik.solve_near(goal + [0, 0, d.offset], d.pitches, 0.0, HOLD)
        down = line(ik, goal + [0, 0, d.offset], goal, d.pitches, 0.0, HOLD, n=d.steps)
        if pre is None or down is None or not self.goal_ok(ik, goal):
            return None
        opened = down[-1].copy()
        opened[5] = OPEN
        lift = self.complete(opened, spec, cat, ik)
        if not lift:
            return None
        return Plan([Segment(self.first, [pre], d.reach_s), Segment("lower", down, d.descend_s),
                     *self.finish(opened, down[-1], spec, cat, ik), *lift])

    def carried(self, goal: np.ndarray) -> tuple[float, float]:
        """Down with the object held: the goal's gripper is the open one."""
        return float(goal[4]), HOLD

    def finish(self, goal: np.ndarray, last: np.ndarray, spec: SceneSpec, cat: Catalogue,
               ik: PlanarIK) -> list[Segment]:
        return [Segment("open", [goal], OPEN_S, goal=True, release=True)]

    def complete(self, goal: np.ndarray, spec: SceneSpec, cat: Catalogue, ik: PlanarIK) -> list[Segment]:
        """Straight up, the gripper open, leaving the object where it was let go."""
        at = ik.arm.fk(goal)[:3, 3]
        up = line(ik, at, at + [0, 0, self.descent.offset], self.descent.pitches, float(goal[4]), float(goal[5]), n=3)
        return [Segment("lift", up, LIFT_S)] if up is not None else []


class RestJudge(Judge):
    """Watches the held object (the last body): decided once it has been let go of and has rested REST_S; the
    verdict (`placed`) is the task's own, read where it rests."""
    EVERY = 4

    def __init__(self, world, spec, cat):
        super().__init__(world, spec, cat)
        self.body = world.bodies[-1]
        self.released = False
        self.rest = 0                   # physics steps at rest since it was let go of

    def step(self) -> None:
        super().step()
        if self.t % self.EVERY:
            return
        self.released = self.released or self.world.held_body != self.body
        if not self.released:
            return
        lin, ang = self.world.bc.getBaseVelocity(self.body)
        still = float(np.linalg.norm(lin)) < self.o.rest_speed and float(np.linalg.norm(ang)) < 20 * self.o.rest_speed
        self.rest = self.rest + self.EVERY if still else 0

    def decided(self) -> bool:
        return self.released and seconds(self.rest) >= REST_S

    @abstractmethod
    def placed(self) -> tuple[bool, dict[str, float]]:
        """Whether the object is where the task wants it now, and the figures that say so."""

    def progress(self) -> float:
        """1 once the object, let go of, lies where the task wants it (letting go elsewhere is no progress), half
        that while it has not come to rest there."""
        if not self.released or not self.placed()[0]:
            return 0.0
        return 1.0 if self.decided() else 0.5

    def outcome(self) -> Outcome:
        ok, figures = self.placed()
        return Outcome(bool(self.decided() and ok), {"released": float(self.released), **figures})
