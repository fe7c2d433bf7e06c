"""A task from outside the workbench, as a user's package would hold it: tap the cup, the TCP held over its opening.

It is found the way any installed package's task is, through its entry point (`tap_cup_task-0.1.dist-info`, what
`pip install` of a package declaring `[project.entry-points."workbench.tasks"] tap_cup = "tap_cup_task:TapCup"`
leaves). It declares no index: the registry gives it a stable one from its name.
"""
from __future__ import annotations

import math

import numpy as np

from workbench.scenes.sampler import Want
from workbench.tasks import Task, register_task
from workbench.tasks.base import Descent, Plan, Segment, choose, cup_dims, line, pitch_range
from workbench.tasks.outcome import Judge, Outcome, in_cup_frame, seconds
from workbench.urdf import cup_urdf

PITCHES = pitch_range(math.pi / 2, math.radians(40))
ABOVE_RIM = 0.03
OVER_S = 0.2


@register_task
class TapCup(Task):
    name = "tap_cup"
    tcp_above = True
    home_tcp = (0.15, 0.0, 0.16)
    home_pitch = math.pi / 2
    home_gripper = 0.0
    descent = Descent(0.06, PITCHES, reach_s=0.8, descend_s=0.4, steps=3)

    def held(self, rng, cat):
        return None

    def wants(self, rng, cat, ik, held):
        variant = choose(rng, [c.name for c in cat.cups])
        r, h = cup_dims(cat, variant)
        ok = lambda x, y, yaw: ik.solve_near((x, y, h + ABOVE_RIM + 0.06), PITCHES) is not None \
            and ik.solve_near((x, y, h + ABOVE_RIM), PITCHES) is not None
        return [Want("tap_cup", "cup", variant, cup_urdf(variant), "stir_cup", r, accept=ok)]

    def target(self, cat, target, held=None):
        r, h = cup_dims(cat, target.variant)
        return (target.xyz[0], target.xyz[1], h), h

    def plan(self, spec, cat, ik):
        d = self.descent
        goal = np.array(spec.target_xyz) + [0, 0, ABOVE_RIM]
        pre = ik.solve_near(goal + [0, 0, d.offset], PITCHES)
        down = line(ik, goal + [0, 0, d.offset], goal, PITCHES, 0.0, 0.0, n=d.steps)
        if pre is None or down is None:
            return None
        return Plan([Segment("approach", [pre], d.reach_s), Segment("lower", down, d.descend_s),
                     *self.finish(down[-1], down[-1], spec, cat, ik)])

    def finish(self, goal, last, spec, cat, ik):
        return [Segment("tap", [goal], OVER_S, goal=True)]

    def judge(self, world, spec):
        return TapJudge(world, spec, world.cat)


class TapJudge(Judge):
    """Success: the TCP over the cup's opening and above its rim for OVER_S without a break."""

    def __init__(self, world, spec, cat):
        super().__init__(world, spec, cat)
        self.cup = world.bodies[0]
        c = cat.cup(spec.objects[0].variant)
        self.radius, self.height = c.rim_diameter / 2 - cat.cup_geometry.wall, c.height
        self.run = self.best = 0

    def step(self):
        super().step()
        local = in_cup_frame(self.world, self.cup, self.world.tcp_pose()[0])
        over = math.hypot(local[0], local[1]) < self.radius and local[2] > self.height
        self.run = self.run + 1 if over else 0
        self.best = max(self.best, self.run)

    @property
    def wait_s(self):
        return 1.0

    def decided(self):
        return seconds(self.best) >= OVER_S

    def outcome(self):
        return Outcome(self.decided(), {"over_s": seconds(self.best)})
