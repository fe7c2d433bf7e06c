"""Task 4, add_sugar: the gripper holds a sugar cube; bring it over the cup of coffee and let it drop in.

Seen from the camera it is stir's scene with a cube where the spoon was (a small held thing over a cup of coffee):
the reasoning branch has to tell the two apart by what the gripper holds. The label is the pose the cube is let go
from, the gripper open, over the rim's centre; the physical outcome is the cube at rest inside the cup.
"""
from __future__ import annotations

import math

import numpy as np

from workbench.arm import PlanarIK
from workbench.scenes.catalogue import Catalogue
from workbench.scenes.sampler import Placed, Want
from workbench.tasks.base import Descent, Held, Plan, SceneSpec, Segment, Task, choose, cup_dims, line, pitch_range
from workbench.tasks.outcome import in_cup_frame
from workbench.tasks.registry import register_task
from workbench.tasks.release import HOLD, OPEN, RELEASE_ABOVE, RestJudge
from workbench.urdf import SUGAR, cup_urdf

PITCHES = pitch_range(math.pi / 2, math.radians(40))   # pointing down: the cube drops straight
ABOVE_RIM = 0.03         # the cube's centre (the TCP) this far above the rim when it is let go
APPROACH = 0.06
OPEN_S, LIFT_S = 0.3, 0.5


@register_task
class AddSugar(Task):
    name = "add_sugar"
    index = 4
    tcp_above = True                # over the rim
    home_tcp = (0.12, 0.0, 0.20)
    home_pitch = math.pi / 2
    home_gripper = HOLD
    descent = Descent(APPROACH, PITCHES, reach_s=0.9, descend_s=0.4, steps=4)
    release_above = RELEASE_ABOVE

    def held(self, rng: np.random.Generator, cat: Catalogue) -> Held:
        return Held("sugar", "sugar", SUGAR, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

    def wants(self, rng, cat: Catalogue, ik: PlanarIK, held):
        variant = choose(rng, [c.name for c in cat.cups])
        r, h = cup_dims(cat, variant)
        return [Want("sugar_cup", "cup", variant, cup_urdf(variant, "coffee"), "sugar_cup", r, content="coffee",
                     accept=lambda x, y, yaw: self._reach(ik, np.array([x, y, h + ABOVE_RIM])))]

    def target(self, cat: Catalogue, target: Placed, held: Held | None = None):
        r, h = cup_dims(cat, target.variant)
        return (target.xyz[0], target.xyz[1], h), h

    @staticmethod
    def _reach(ik: PlanarIK, goal: np.ndarray) -> bool:
        return (ik.solve_near(goal, PITCHES, 0.0, OPEN) is not None
                and ik.solve_near(goal + [0, 0, APPROACH], PITCHES, 0.0, HOLD) is not None)

    def plan(self, spec: SceneSpec, cat: Catalogue, ik: PlanarIK) -> Plan | None:
        d = self.descent
        goal = np.array(spec.target_xyz) + [0, 0, ABOVE_RIM]
        pre = ik.solve_near(goal + [0, 0, d.offset], PITCHES, 0.0, HOLD)
        down = line(ik, goal + [0, 0, d.offset], goal, PITCHES, 0.0, HOLD, n=d.steps)
        if pre is None or down is None:
            return None
        opened = down[-1].copy()
        opened[5] = OPEN
        lift = self.complete(opened, spec, cat, ik)
        if not lift:
            return None
        return Plan([Segment("approach", [pre], d.reach_s), Segment("lower", down, d.descend_s),
                     *self.finish(opened, down[-1], spec, cat, ik), *lift])

    def carried(self, goal: np.ndarray) -> tuple[float, float]:
        """Down with the cube held: the goal's gripper is the open one."""
        return float(goal[4]), HOLD

    def finish(self, goal: np.ndarray, last: np.ndarray, spec: SceneSpec, cat: Catalogue,
               ik: PlanarIK) -> list[Segment]:
        return [Segment("open", [goal], OPEN_S, goal=True, release=True)]

    def complete(self, goal: np.ndarray, spec: SceneSpec, cat: Catalogue, ik: PlanarIK) -> list[Segment]:
        """Straight up, the gripper open: out of the cube's way."""
        at = ik.arm.fk(goal)[:3, 3]
        up = line(ik, at, at + [0, 0, APPROACH], PITCHES, float(goal[4]), float(goal[5]), n=3)
        return [Segment("lift", up, LIFT_S)] if up is not None else []

    def judge(self, world, spec: SceneSpec) -> "AddSugarJudge":
        return AddSugarJudge(world, spec, world.cat)


class AddSugarJudge(RestJudge):
    """Success: the cube let go of and at rest inside the cup of coffee (within its inner rim radius less the margin,
    below its rim). Figures: the cube's distance from the cup's axis and its height in the cup, where it rests."""

    def __init__(self, world, spec: SceneSpec, cat: Catalogue):
        super().__init__(world, spec, cat)
        self.cup = world.bodies[0]
        self.cup_spec = cat.cup(spec.objects[0].variant)
        self.radius = self.cup_spec.rim_diameter / 2 - cat.cup_geometry.wall - self.o.rim_margin

    def placed(self) -> tuple[bool, dict[str, float]]:
        pos = self.world.bc.getBasePositionAndOrientation(self.body)[0]
        local = in_cup_frame(self.world, self.cup, pos)
        off = math.hypot(local[0], local[1])
        ok = off < self.radius and 0.0 < local[2] < self.cup_spec.height
        return ok, {"off_axis": off, "height_in_cup": float(local[2])}
