"""Task 1, pour: the gripper holds a water cup; carry it over the cup of coffee powder and tilt it."""
from __future__ import annotations

import numpy as np

from workbench.arm import PlanarIK
from workbench.scenes.catalogue import Catalogue
from workbench.scenes.sampler import Placed, Want
from workbench.tasks.base import Descent, Held, Plan, SceneSpec, Segment, Task, choose, cup_dims, line
from workbench.urdf import cup_urdf

PITCHES = [0.0, 0.1, -0.1, 0.2, -0.2, 0.3]   # forward-pointing tool keeps the held cup upright
TILT = -1.9                                  # wrist_roll while pouring: the cup's body swings up, its lip stays at the TCP
GRIP_BELOW_RIM = 0.02                        # the jaws hold the cup's wall this far below its rim
CLEARANCE = 0.02                             # held cup's bottom above the target rim
APPROACH = 0.04


class Pour(Task):
    name = "pour"
    index = 1
    tcp_above = True                # over the rim
    home_tcp = (0.20, 0.0, 0.26)
    home_pitch = 0.0
    home_gripper = 0.0
    descent = Descent(APPROACH, PITCHES, reach_s=1.0, descend_s=0.4, steps=4)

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

    def target(self, cat: Catalogue, target: Placed):
        r, h = cup_dims(cat, target.variant)
        return (target.xyz[0], target.xyz[1], h), h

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
        return Plan([Segment("carry", [pre], d.reach_s), Segment("lower", down, d.descend_s),
                     *self.finish(tilted, down[-1])])

    def carried(self, goal: np.ndarray) -> tuple[float, float]:
        """The held cup stays upright until it is over the target: tilt only at the end."""
        return 0.0, float(goal[5])

    def finish(self, goal: np.ndarray, last: np.ndarray) -> list[Segment]:
        return [Segment("tilt", [goal], 0.7), Segment("pour", [goal], 0.3, goal=True)]


def _lift(cat: Catalogue, held: Held) -> float:
    """TCP height above the target rim that keeps the held cup's bottom CLEARANCE above it."""
    return cup_dims(cat, held.variant)[1] - GRIP_BELOW_RIM + CLEARANCE
