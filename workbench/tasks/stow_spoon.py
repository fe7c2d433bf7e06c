"""Task 5, stow_spoon: the gripper holds a spoon; lower it into the empty cup and let go, to put it away.

Seen from the camera it is stir's scene but for what the cup holds: an empty cup, not a cup of coffee. The arm's
way is stir's (the spoon lowered into the cup, bowl first); the label is the pose it is let go in, the gripper
open; the physical outcome is the spoon at rest with its bowl inside the cup.
"""
from __future__ import annotations

import math

import numpy as np

from workbench.arm import PlanarIK
from workbench.scenes.catalogue import Catalogue
from workbench.scenes.sampler import Placed, Want
from workbench.tasks.base import Descent, Held, SceneSpec, choose, cup_dims, held_spoon, pitch_range, rim_target
from workbench.tasks.outcome import in_cup_frame, local_point
from workbench.tasks.registry import register_task
from workbench.tasks.release import HOLD, OPEN, RestJudge, SetDown
from workbench.urdf import cup_urdf

GOAL_PITCHES = pitch_range(math.pi / 2, math.radians(65))   # steep: the spoon goes in bowl first
PATH_PITCHES = pitch_range(math.pi / 2, math.radians(25))
ABOVE_RIM = 0.025        # the TCP this far above the rim when the spoon is let go: its bowl is deep in the cup
APPROACH = 0.08


@register_task
class StowSpoon(SetDown):
    name = "stow_spoon"
    instruction = "put the spoon away in the empty cup"
    index = 5
    tcp_above = True                # over the rim
    home_tcp = (0.12, 0.0, 0.20)
    home_pitch = math.pi / 2
    descent = Descent(APPROACH, PATH_PITCHES, reach_s=0.9, descend_s=0.4, steps=4)

    def held(self, rng: np.random.Generator, cat: Catalogue) -> Held:
        return held_spoon(rng, cat)

    def wants(self, rng, cat: Catalogue, ik: PlanarIK, held):
        variant = choose(rng, [c.name for c in cat.cups])
        r, h = cup_dims(cat, variant)
        return [Want("stow_cup", "cup", variant, cup_urdf(variant), "stow_cup", r,
                     accept=lambda x, y, yaw: self._reach(ik, np.array([x, y, h + ABOVE_RIM])))]

    def target(self, cat: Catalogue, target: Placed, held: Held | None = None):
        return rim_target(cat, target)

    @staticmethod
    def _reach(ik: PlanarIK, goal: np.ndarray) -> bool:
        return (ik.solve_near(goal, GOAL_PITCHES, 0.0, OPEN) is not None
                and ik.solve_near(goal + [0, 0, APPROACH], PATH_PITCHES, 0.0, HOLD) is not None)

    def goal_point(self, spec: SceneSpec) -> np.ndarray:
        return np.array(spec.target_xyz) + [0, 0, ABOVE_RIM]

    def goal_ok(self, ik: PlanarIK, goal: np.ndarray) -> bool:
        """Steep enough at the goal for the spoon to go in bowl first."""
        return ik.solve_near(goal, GOAL_PITCHES) is not None

    def judge(self, world, spec: SceneSpec) -> "StowSpoonJudge":
        return StowSpoonJudge(world, spec, world.cat)


class StowSpoonJudge(RestJudge):
    """Success: the spoon let go of and at rest with the tip of its bowl inside the cup (within the inner rim radius
    less the margin, below the rim). Figures: the tip's distance from the cup's axis and its height in the cup."""

    def __init__(self, world, spec: SceneSpec, cat: Catalogue):
        super().__init__(world, spec, cat)
        g, sg = cat.cup_geometry, cat.spoon_geometry
        self.cup = world.bodies[0]
        self.cup_spec = cat.cup(spec.objects[0].variant)
        self.tip = (sg.bowl_offset + sg.bowl_radius, 0.0, -sg.handle[2] / 2 + sg.bowl_thickness / 2)
        self.radius = self.cup_spec.rim_diameter / 2 - g.wall - self.o.rim_margin

    def placed(self) -> tuple[bool, dict[str, float]]:
        tip = in_cup_frame(self.world, self.cup, local_point(self.world, self.body, self.tip))
        off = math.hypot(tip[0], tip[1])
        ok = off < self.radius and 0.0 < tip[2] < self.cup_spec.height
        return ok, {"tip_off_axis": off, "tip_height_in_cup": float(tip[2])}
