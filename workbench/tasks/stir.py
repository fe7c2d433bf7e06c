"""Task 3, stir: the gripper holds a spoon; lower it into the cup of coffee and draw circles."""
from __future__ import annotations

import math

import numpy as np

from workbench.arm import PlanarIK
from workbench.bullet import LinkFrame, to_frame
from workbench.constants import PHYSICS_HZ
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
    held_spoon,
    line,
    pitch_range,
    rim_target,
)
from workbench.tasks.outcome import Judge, Outcome, point_in_world, seconds, tilt_deg
from workbench.tasks.registry import register_task
from workbench.urdf import cup_urdf

GOAL_PITCHES = pitch_range(math.pi / 2, math.radians(65))   # steep enough for the spoon to sit in the cup
PATH_PITCHES = pitch_range(math.pi / 2, math.radians(25))   # high above the cup the arm cannot point down
ABOVE_RIM = 0.025        # the TCP stays this far above the rim; the spoon's bowl is in the coffee
APPROACH = 0.08
CIRCLE = 0.008           # stirring radius
TURNS = 2


@register_task
class Stir(Task):
    name = "stir"
    instruction = "stir the coffee in the cup with the spoon"
    index = 3
    tcp_above = True                # over the rim
    home_tcp = (0.12, 0.0, 0.20)
    home_pitch = math.pi / 2
    home_gripper = 0.0
    descent = Descent(APPROACH, PATH_PITCHES, reach_s=0.9, descend_s=0.4, steps=4)
    free_roles = ("stir_cup",)

    def held(self, rng: np.random.Generator, cat: Catalogue) -> Held:
        return held_spoon(rng, cat)

    def wants(self, rng, cat: Catalogue, ik: PlanarIK, held):
        variant = choose(rng, [c.name for c in cat.cups])
        r, h = cup_dims(cat, variant)
        return [Want("stir_cup", "cup", variant, cup_urdf(variant, "coffee"), "stir_cup", r, content="coffee",
                     accept=lambda x, y, yaw: self._reach(ik, np.array([x, y, h + ABOVE_RIM])))]

    def target(self, cat: Catalogue, target: Placed, held: Held | None = None):
        return rim_target(cat, target)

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
        if q_pre is None or down is None:
            return None
        circles = self.complete(down[-1], spec, cat, ik, strict=True)
        if not circles:
            return None
        return Plan([Segment("approach", [q_pre], d.reach_s), Segment("lower", down, d.descend_s),
                     *self.finish(down[-1], down[-1], spec, cat, ik), *circles])

    def complete(self, goal: np.ndarray, spec: SceneSpec, cat: Catalogue, ik: PlanarIK,
                 strict: bool = False) -> list[Segment]:
        """TURNS circles of radius CIRCLE beside the goal's TCP, then back onto it. `strict` (the expert): every
        point of the circles reached, else none; a prediction stirs through the points IK reaches."""
        at = ik.arm.fk(goal)[:3, 3]
        angles = np.linspace(0, 2 * math.pi * TURNS, 12 * TURNS + 1)[1:]
        circle = [ik.solve_near(at + CIRCLE * np.array([math.sin(a), 1 - math.cos(a), 0]), GOAL_PITCHES)
                  for a in angles]
        reached = [c for c in circle if c is not None]
        if not reached or (strict and len(reached) < len(circle)):
            return []
        return [Segment("stir", reached, 1.0), Segment("centre", [goal], 0.15)]

    def finish(self, goal: np.ndarray, last: np.ndarray, spec: SceneSpec, cat: Catalogue,
               ik: PlanarIK) -> list[Segment]:
        return [Segment("in_cup", [goal], 0.15, goal=True)]

    def judge(self, world, spec: SceneSpec) -> "StirJudge":
        return StirJudge(world, spec, world.cat)


class StirJudge(Judge):
    """Success: the spoon's tip inside the cup (within the inner rim radius less a margin, below the rim) for at
    least `stir_share` of the stirring time, the cup upright (tilt under `max_tilt_deg`) and within `max_shift`
    of where it stood. The stirring time is `stir_s` from the moment the tip first goes below the rim."""
    EVERY = 2

    def __init__(self, world, spec: SceneSpec, cat: Catalogue):
        super().__init__(world, spec, cat)
        g, sg = cat.cup_geometry, cat.spoon_geometry
        self.cup_spec = cat.cup(spec.objects[0].variant)
        self.cup, self.spoon = world.bodies[0], world.bodies[-1]
        self.tip = (sg.bowl_offset + sg.bowl_radius, 0.0, -sg.handle[2] / 2 + sg.bowl_thickness / 2)
        self.radius = self.cup_spec.rim_diameter / 2 - g.wall - self.o.rim_margin
        self.cup_frame, self.spoon_frame = LinkFrame(world.bc, self.cup), LinkFrame(world.bc, self.spoon)
        self.home = np.asarray(self.cup_frame()[0])
        self.start: int | None = None
        self.looks = self.ins = 0
        self.tilt = self.shift = 0.0

    def step(self) -> None:
        super().step()
        if self.t % self.EVERY:
            return
        cup = self.cup_frame()
        pos, orn = cup
        self.tilt = max(self.tilt, tilt_deg(orn))
        self.shift = max(self.shift, float(np.linalg.norm(np.asarray(pos)[:2] - self.home[:2])))
        tip = to_frame(cup, point_in_world(self.spoon_frame(), self.tip))[0]
        below = tip[2] < self.cup_spec.height
        if self.start is None and below:
            self.start = self.t
        if self.start is not None and not self._over():
            self.looks += 1
            self.ins += int(below and tip[2] > 0 and math.hypot(tip[0], tip[1]) < self.radius)

    def _over(self) -> bool:
        return self.start is not None and seconds(self.t - self.start) >= self.o.stir_s

    def decided(self) -> bool:
        return self._over()

    def progress(self) -> float:
        """The looks with the tip inside the cup so far, against the share of the stirring time that succeeds; 0
        once the cup has tipped or been pushed away (a failure)."""
        if self.tilt >= self.o.max_tilt_deg or self.shift >= self.o.max_shift:
            return 0.0
        needed = self.o.stir_share * self.o.stir_s * PHYSICS_HZ / self.EVERY
        return min(1.0, self.ins / needed)

    def outcome(self) -> Outcome:
        share = self.ins / self.looks if self.looks else 0.0
        ok = (self._over() and share >= self.o.stir_share and self.tilt < self.o.max_tilt_deg
              and self.shift < self.o.max_shift)
        return Outcome(ok, {"inside": share, "cup_tilt_deg": self.tilt, "cup_shift": self.shift})
