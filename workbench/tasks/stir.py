"""Task 3, stir: the gripper holds a spoon; lower it into the cup of coffee and draw circles."""
from __future__ import annotations

import math

import numpy as np

from workbench.arm import PlanarIK
from workbench.scenes.catalogue import Catalogue
from workbench.scenes.sampler import Placed, Want
from workbench.tasks.base import Descent, Held, Plan, SceneSpec, Segment, Task, choose, cup_dims, line, pitch_range
from workbench.urdf import cup_urdf, spoon_urdf

GOAL_PITCHES = pitch_range(math.pi / 2, math.radians(65))   # steep enough for the spoon to sit in the cup
PATH_PITCHES = pitch_range(math.pi / 2, math.radians(25))   # high above the cup the arm cannot point down
ABOVE_RIM = 0.025        # the TCP stays this far above the rim; the spoon's bowl is in the coffee
APPROACH = 0.08
CIRCLE = 0.008           # stirring radius
TURNS = 2


class Stir(Task):
    name = "stir"
    index = 3
    tcp_above = True                # over the rim
    home_tcp = (0.12, 0.0, 0.20)
    home_pitch = math.pi / 2
    home_gripper = 0.0
    descent = Descent(APPROACH, PATH_PITCHES, reach_s=0.9, descend_s=0.4, steps=4)

    def held(self, rng: np.random.Generator, cat: Catalogue) -> Held:
        variant = choose(rng, [s.name for s in cat.spoons])
        return Held("spoon", variant, spoon_urdf(variant), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

    def wants(self, rng, cat: Catalogue, ik: PlanarIK, held):
        variant = choose(rng, [c.name for c in cat.cups])
        r, h = cup_dims(cat, variant)
        return [Want("stir_cup", "cup", variant, cup_urdf(variant, "coffee"), "stir_cup", r, content="coffee",
                     accept=lambda x, y, yaw: self._reach(ik, np.array([x, y, h + ABOVE_RIM])))]

    def target(self, cat: Catalogue, target: Placed):
        r, h = cup_dims(cat, target.variant)
        return (target.xyz[0], target.xyz[1], h), h

    @staticmethod
    def _reach(ik: PlanarIK, goal: np.ndarray) -> bool:
        ring = [goal + CIRCLE * np.array([math.cos(a), math.sin(a), 0]) for a in np.linspace(0, 2 * math.pi, 8)]
        return (all(ik.solve_near(p, GOAL_PITCHES) is not None for p in [goal, *ring])
                and ik.solve_near(goal + [0, 0, APPROACH], PATH_PITCHES) is not None)

    def plan(self, spec: SceneSpec, cat: Catalogue, ik: PlanarIK) -> Plan | None:
        d = self.descent
        goal = np.array(spec.target_xyz) + [0, 0, ABOVE_RIM]
        q_pre = ik.solve_near(goal + [0, 0, d.offset], PATH_PITCHES)
        down = line(ik, goal + [0, 0, d.offset], goal, PATH_PITCHES, 0.0, 0.0, n=d.steps)
        if down is not None and ik.solve_near(goal, GOAL_PITCHES) is None:
            return None
        angles = np.linspace(0, 2 * math.pi * TURNS, 12 * TURNS + 1)[1:]
        circle = [ik.solve_near(goal + CIRCLE * np.array([math.sin(a), 1 - math.cos(a), 0]), GOAL_PITCHES)
                  for a in angles]
        reached = [c for c in circle if c is not None]
        if q_pre is None or down is None or len(reached) < len(circle):
            return None
        return Plan([Segment("approach", [q_pre], d.reach_s), Segment("lower", down, d.descend_s),
                     *self.finish(down[-1], down[-1]), Segment("stir", reached, 1.0),
                     Segment("centre", [down[-1]], 0.15)])

    def finish(self, goal: np.ndarray, last: np.ndarray) -> list[Segment]:
        return [Segment("in_cup", [goal], 0.15, goal=True)]
