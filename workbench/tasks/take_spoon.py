"""Task 2, take_spoon: an empty open gripper; close on the spoon's handle (not the cup) and lift it."""
from __future__ import annotations

import math

import numpy as np

from workbench.arm import PlanarIK
from workbench.scenes.catalogue import Catalogue
from workbench.scenes.sampler import Placed, Want
from workbench.tasks.base import (
    Descent,
    Held,
    Plan,
    SceneSpec,
    Segment,
    Task,
    choose,
    cup_dims,
    line,
    pitch_range,
    tool_pitch,
)
from workbench.tasks.outcome import Judge, Outcome, seconds
from workbench.tasks.registry import register_task
from workbench.urdf import cup_urdf, spoon_urdf

PITCHES = pitch_range(math.pi / 2, math.pi / 2 - 0.45)   # from the vertical, tilting back
OPEN, CLOSED = 0.7, -0.1
APPROACH = 0.07
LIFT_S = 0.5


def roll_across(ik: PlanarIK, q: np.ndarray, yaw: float) -> float:
    """wrist_roll that sets the jaws' closing direction across a handle lying at `yaw`."""
    rot = ik.arm.fk(np.concatenate([q[:4], [0.0, q[5]]]))[:3, :3]
    s = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    roll = math.atan2(-(rot[:, 1] @ s), rot[:, 2] @ s)
    if roll > math.pi / 2:
        roll -= math.pi
    elif roll < -math.pi / 2:
        roll += math.pi
    return roll


@register_task
class TakeSpoon(Task):
    name = "take_spoon"
    instruction = "pick up the spoon from the table"
    index = 2
    tcp_above = False               # not higher than the spoon's top
    home_tcp = (0.15, 0.0, 0.16)
    home_pitch = math.pi / 2
    home_gripper = OPEN
    descent = Descent(APPROACH, PITCHES, reach_s=0.9, descend_s=0.5, steps=6)
    free_roles = ("spoon",)
    grasp_role = "spoon"
    grasp_below = (OPEN + CLOSED) / 2

    def held(self, rng, cat):
        return None

    def wants(self, rng, cat: Catalogue, ik: PlanarIK, held):
        spoon = choose(rng, [s.name for s in cat.spoons])
        cup = choose(rng, [c.name for c in cat.cups])
        z = cat.spoon_geometry.handle[2] / 2
        accept = lambda x, y, yaw: self._grasp(ik, (x, y, z), yaw) is not None
        return [Want("spoon", "spoon", spoon, spoon_urdf(spoon), "spoon", cat.placement.spoon_footprint, z=z,
                     accept=accept),
                Want("interference_cup", "cup", cup, cup_urdf(cup), "interference_cup", cup_dims(cat, cup)[0])]

    def target(self, cat: Catalogue, target: Placed, held: Held | None = None):
        top = cat.spoon_geometry.handle[2]
        return tuple(target.xyz), top

    @staticmethod
    def _grasp(ik: PlanarIK, point, yaw: float):
        q = ik.solve_near(point, PITCHES, 0.0, OPEN)
        if q is None or ik.solve_near(np.array(point) + [0, 0, APPROACH], PITCHES, 0.0, OPEN) is None:
            return None
        return ik.solve(point, tool_pitch(q), roll_across(ik, q, yaw), OPEN)

    def plan(self, spec: SceneSpec, cat: Catalogue, ik: PlanarIK) -> Plan | None:
        d = self.descent
        spoon = spec.objects[0]
        grasp = np.array(spec.target_xyz)
        q = self._grasp(ik, grasp, spoon.yaw)
        if q is None:
            return None
        roll = q[4]
        pre = grasp + [0, 0, d.offset]
        q_pre = ik.solve_near(pre, PITCHES, roll, OPEN)
        down = line(ik, pre, grasp, PITCHES, roll, OPEN, n=d.steps)
        if q_pre is None or down is None:
            return None
        closed = down[-1].copy()
        closed[5] = CLOSED
        lift = self.complete(closed, spec, cat, ik)
        if not lift:
            return None
        return Plan([Segment("approach", [q_pre], d.reach_s), Segment("descend", down, d.descend_s),
                     *self.finish(closed, down[-1], spec, cat, ik), *lift])

    def complete(self, goal: np.ndarray, spec: SceneSpec, cat: Catalogue, ik: PlanarIK) -> list[Segment]:
        """Straight up by APPROACH with the jaws closed: the spoon leaves the table."""
        at = ik.arm.fk(goal)[:3, 3]
        up = line(ik, at, at + [0, 0, self.descent.offset], PITCHES, float(goal[4]), float(goal[5]))
        return [Segment("lift", up, LIFT_S)] if up is not None else []

    def carried(self, goal: np.ndarray) -> tuple[float, float]:
        """Down with the jaws open (the goal's gripper is the closed one), so they pass either side of the handle."""
        return float(goal[4]), OPEN

    def finish(self, goal: np.ndarray, last: np.ndarray, spec: SceneSpec, cat: Catalogue,
               ik: PlanarIK) -> list[Segment]:
        return [Segment("settle", [last], 0.15), Segment("close", [goal], 0.3, grasp="spoon"),
                Segment("grasp", [goal], 0.1, goal=True)]

    def judge(self, world, spec: SceneSpec) -> "TakeSpoonJudge":
        return TakeSpoonJudge(world, spec, world.cat)


class TakeSpoonJudge(Judge):
    """Success: the spoon held by the gripper (the expert's attach rule) with its lowest point at least `lift`
    above the table, for `hold_s` without a break. Figures: the highest lowest point while held, the longest hold."""
    EVERY = 4                          # physics steps between looks

    def __init__(self, world, spec: SceneSpec, cat: Catalogue):
        super().__init__(world, spec, cat)
        self.spoon = world.bodies[[o.role for o in spec.objects].index("spoon")]
        self.run = self.best = 0
        self.lift = 0.0

    def step(self) -> None:
        super().step()
        if self.t % self.EVERY:
            return
        held = self.world.held_body == self.spoon
        low = float(self.world.bc.getAABB(self.spoon)[0][2])
        if held:
            self.lift = max(self.lift, low)
        self.run = self.run + self.EVERY if held and low >= self.o.lift else 0
        self.best = max(self.best, self.run)

    def decided(self) -> bool:
        return seconds(self.best) >= self.o.hold_s

    def outcome(self) -> Outcome:
        return Outcome(self.decided(), {"lift": self.lift, "held_s": seconds(self.best)})

    def progress(self) -> float:
        """Half for the height the held spoon reached, half for how long it has been held up there."""
        lift = min(1.0, max(0.0, self.lift) / self.o.lift) if self.lift else 0.0
        return 0.5 * lift + 0.5 * min(1.0, seconds(self.best) / self.o.hold_s)
