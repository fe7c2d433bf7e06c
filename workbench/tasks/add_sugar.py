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
from workbench.tasks.base import Descent, Held, SceneSpec, choose, cup_dims, pitch_range, rim_target
from workbench.tasks.outcome import in_cup_frame
from workbench.tasks.registry import register_task
from workbench.tasks.release import HOLD, OPEN, RestJudge, SetDown
from workbench.urdf import SUGAR, cup_urdf

PITCHES = pitch_range(math.pi / 2, math.radians(40))   # pointing down: the cube drops straight
ABOVE_RIM = 0.03         # the cube's centre (the TCP) this far above the rim when it is let go
APPROACH = 0.06


@register_task
class AddSugar(SetDown):
    name = "add_sugar"
    instruction = "drop the sugar cube into the cup of coffee"
    index = 4
    tcp_above = True                # over the rim
    home_tcp = (0.12, 0.0, 0.20)
    home_pitch = math.pi / 2
    descent = Descent(APPROACH, PITCHES, reach_s=0.9, descend_s=0.4, steps=4)

    def held(self, rng: np.random.Generator, cat: Catalogue) -> Held:
        return Held("sugar", "sugar", SUGAR, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

    def wants(self, rng, cat: Catalogue, ik: PlanarIK, held):
        variant = choose(rng, [c.name for c in cat.cups])
        r, h = cup_dims(cat, variant)
        return [Want("sugar_cup", "cup", variant, cup_urdf(variant, "coffee"), "sugar_cup", r, content="coffee",
                     accept=lambda x, y, yaw: self._reach(ik, np.array([x, y, h + ABOVE_RIM])))]

    def target(self, cat: Catalogue, target: Placed, held: Held | None = None):
        return rim_target(cat, target)

    @staticmethod
    def _reach(ik: PlanarIK, goal: np.ndarray) -> bool:
        return (ik.solve_near(goal, PITCHES, 0.0, OPEN) is not None
                and ik.solve_near(goal + [0, 0, APPROACH], PITCHES, 0.0, HOLD) is not None)

    def goal_point(self, spec: SceneSpec) -> np.ndarray:
        return np.array(spec.target_xyz) + [0, 0, ABOVE_RIM]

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
