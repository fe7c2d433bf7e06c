"""Task 1, pour: the gripper holds a water cup; carry it over the cup of coffee powder and tilt it.

The label (the goal pose) is the paper's: the TCP over the target's rim, the cup tilted. The jaws hold the cup
by its wall, so a cup tilted about the tool's axis pours from its mouth, a cup's height beyond the TCP: the
expert pours from there (`pour_point`) and comes back onto the label once the cup is empty. Its water is
rigid particles (water.py), judged by `PourJudge`.
"""
from __future__ import annotations

import numpy as np

from workbench.arm import PlanarIK
from workbench.scenes.catalogue import Catalogue
from workbench.scenes.sampler import Placed, Want
from workbench.tasks.base import Descent, Held, Plan, SceneSpec, Segment, Task, choose, cup_dims, line, rim_target
from workbench.tasks.outcome import Judge, Outcome, tilt_deg
from workbench.tasks.registry import register_task
from workbench.urdf import cup_urdf
from workbench.water import inside, positions, speeds

PITCHES = [0.0, 0.1, -0.1, 0.2, -0.2, 0.3]   # forward-pointing tool keeps the held cup upright
TILT = -1.9                                  # wrist_roll while pouring: the cup's body swings up, its lip stays at the TCP
GRIP_BELOW_RIM = 0.02                        # the jaws hold the cup's wall this far below its rim
CLEARANCE = 0.02                             # held cup's bottom above the target rim
APPROACH = 0.04
# Where a TILT pour's stream lands, measured (docs/results.md): beyond the TCP along the tilt by the held cup's
# height, and this far out from the arm; the expert pours from the point that puts the stream on the target.
STREAM_PER_HEIGHT = 1.0
STREAM_OUT = 0.024
SHIFT_S, TILT_S, POUR_S, BACK_S = 0.5, 1.0, 0.6, 0.4
SPAWN_TILT_DEG = 10.0    # the water is poured into the held cup (spawned settled) once it tilts this far
REST = 0.05              # m/s: particles slower than this are at rest


@register_task
class Pour(Task):
    name = "pour"
    instruction = "pour the water into the cup of coffee powder"
    index = 1
    tcp_above = True                # over the rim
    home_tcp = (0.20, 0.0, 0.26)
    home_pitch = 0.0
    home_gripper = 0.0
    descent = Descent(APPROACH, PITCHES, reach_s=1.0, descend_s=0.4, steps=4)
    free_roles = ("target_cup",)
    pours_water = True

    def held(self, rng: np.random.Generator, cat: Catalogue) -> Held:
        variant = choose(rng, [c.name for c in cat.cups])
        r, h = cup_dims(cat, variant)
        offset = (0.0, -(r - 0.003), -(h - GRIP_BELOW_RIM))
        return Held("cup", variant, cup_urdf(variant, "water"), offset, (0.0, 0.0, 0.0), "water")

    def wants(self, rng, cat, ik, held):
        lift = _lift(cat, held)
        variant = choose(rng, [c.name for c in cat.cups])
        r, h = cup_dims(cat, variant)
        return [Want("target_cup", "cup", variant, cup_urdf(variant, "powder"), "pour_target", r,
                     content="powder", accept=lambda x, y, yaw: self._goal_q(ik, (x, y, h), lift) is not None)]

    def target(self, cat: Catalogue, target: Placed, held: Held | None = None):
        return rim_target(cat, target)

    @staticmethod
    def _goal_q(ik: PlanarIK, rim, lift: float):
        goal = np.array(rim) + [0, 0, lift]
        q = ik.solve_near(goal, PITCHES, TILT, 0.0)
        pre = ik.solve_near(goal + [0, 0, APPROACH], PITCHES, 0.0, 0.0)
        return None if q is None or pre is None else q

    def plan(self, spec: SceneSpec, cat: Catalogue, ik: PlanarIK) -> Plan | None:
        d = self.descent
        assert spec.held is not None                 # a pour scene starts with its cup in the gripper (`held`)
        goal = np.array(spec.target_xyz) + [0, 0, _lift(cat, spec.held)]
        pre = ik.solve_near(goal + [0, 0, d.offset], PITCHES, 0.0, 0.0)
        down = line(ik, goal + [0, 0, d.offset], goal, PITCHES, 0.0, 0.0, n=d.steps)
        if pre is None or down is None:
            return None
        tilted = down[-1].copy()
        tilted[4] = TILT
        finish = self.finish(tilted, down[-1], spec, cat, ik)
        if finish[0].name != "shift":                # no pour point: the expert would pour beside the cup
            return None
        return Plan([Segment("carry", [pre], d.reach_s), Segment("lower", down, d.descend_s), *finish])

    def carried(self, goal: np.ndarray) -> tuple[float, float]:
        """The held cup stays upright until it is over the target: tilt only at the end."""
        return 0.0, float(goal[5])

    def pour_point(self, goal: np.ndarray, spec: SceneSpec, cat: Catalogue, ik: PlanarIK) -> np.ndarray:
        """The TCP from which a TILT pour lands where `goal`'s TCP is: back along the tilt, in towards the arm."""
        upright = np.array([*goal[:4], 0.0, goal[5]])
        frame = ik.arm.fk(upright)
        along, out = frame[:3, 1].copy(), frame[:3, 0].copy()
        along[2] = out[2] = 0.0
        height = cat.cup(spec.held.variant).height if spec.held and spec.held.kind == "cup" else 0.0
        return frame[:3, 3] - STREAM_PER_HEIGHT * height * along / np.linalg.norm(along) \
            - STREAM_OUT * out / np.linalg.norm(out)

    def finish(self, goal: np.ndarray, last: np.ndarray, spec: SceneSpec, cat: Catalogue,
               ik: PlanarIK) -> list[Segment]:
        """Over to the pour point, tilt and pour there, then onto the goal (the label). Where IK finds no pour
        point (a prediction can be anywhere) the cup is tilted where the goal is."""
        at = self.pour_point(goal, spec, cat, ik)
        up = ik.solve_near(at, PITCHES, 0.0, float(goal[5]))
        tilted = ik.solve_near(at, PITCHES, float(goal[4]), float(goal[5]))
        if up is None or tilted is None:
            return [Segment("tilt", [goal], TILT_S), Segment("pour", [goal], POUR_S + BACK_S, goal=True)]
        return [Segment("shift", [up], SHIFT_S), Segment("tilt", [tilted], TILT_S), Segment("pour", [tilted], POUR_S),
                Segment("back", [goal], BACK_S, goal=True)]

    def judge(self, world, spec: SceneSpec) -> "PourJudge":
        return PourJudge(world, spec, world.cat)


class PourJudge(Judge):
    """The share of the water at rest inside the target cup (its rim cylinder, below its rim), and the share spilt.

    The water is poured into the held cup, settled, the moment it first tilts: the carry costs no particles."""

    def __init__(self, world, spec: SceneSpec, cat: Catalogue):
        super().__init__(world, spec, cat)
        assert spec.held is not None
        self.held, self.target = world.bodies[-1], world.bodies[0]
        self.held_cup, self.target_cup = cat.cup(spec.held.variant), cat.cup(spec.objects[0].variant)
        self._shares: tuple[int, dict[str, float]] | None = None

    def step(self) -> None:
        super().step()
        if not self.world.particles and self.t % 4 == 0:
            if tilt_deg(self.world.bc.getBasePositionAndOrientation(self.held)[1]) > SPAWN_TILT_DEG:
                self.world.pour_water(self.held, self.held_cup)

    def _in(self, body: int, cup, pts: np.ndarray) -> np.ndarray:
        return inside(self.world.bc, body, pts, cup.rim_diameter / 2 - self.cat.cup_geometry.wall, cup.height)

    def shares(self) -> dict[str, float]:
        """Where the water is now; read once a physics step however often it is asked (decided, then outcome)."""
        if self._shares is not None and self._shares[0] == self.t:
            return self._shares[1]
        pts = positions(self.world.bc, self.world.particles)
        poured, held = self._in(self.target, self.target_cup, pts), self._in(self.held, self.held_cup, pts)
        out = {"poured": float(poured.mean()), "held": float(held.mean()),
               "spilt": float((~poured & ~held).mean()), "particles": float(len(pts))}
        self._shares = (self.t, out)
        return out

    def decided(self) -> bool:
        ids = self.world.particles
        if not ids or speeds(self.world.bc, ids).max() > REST:
            return False
        s = self.shares()
        return s["poured"] >= self.o.pour_share or s["poured"] + s["held"] < self.o.pour_share

    def progress(self) -> float:
        """The share poured, against the share that makes a success (0 without particles: nothing to judge)."""
        if self.cat.particles.mode != "particles" or not self.world.particles:
            return 0.0
        return min(1.0, self.shares()["poured"] / self.o.pour_share)

    def outcome(self) -> Outcome:
        if self.cat.particles.mode != "particles":
            return Outcome(None, {})
        if not self.world.particles:
            return Outcome(False, {"poured": 0.0, "held": 1.0, "spilt": 0.0, "particles": 0.0})
        s = self.shares()
        return Outcome(s["poured"] >= self.o.pour_share, s)


def _lift(cat: Catalogue, held: Held) -> float:
    """TCP height above the target rim that keeps the held cup's bottom CLEARANCE above it."""
    return cup_dims(cat, held.variant)[1] - GRIP_BELOW_RIM + CLEARANCE
