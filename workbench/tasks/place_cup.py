"""Task 6, place_cup: the gripper holds a cup of water; set it down on the saucer and let go.

Seen from the camera it is pour's scene but for what stands on the table: a saucer where the cup of coffee powder
was. The cup is held as pour holds it (the jaws on its wall, upright); the expert lowers it until its bottom is just
above the saucer's centre and opens. The label is that pose, the gripper open; the physical outcome is the cup at
rest, upright, on the saucer and near its centre.
"""
from __future__ import annotations

import numpy as np

from workbench.arm import PlanarIK
from workbench.bullet import link_frame
from workbench.scenes.catalogue import Catalogue
from workbench.scenes.sampler import Placed, Want
from workbench.tasks.base import Descent, Held, SceneSpec, choose, cup_dims
from workbench.tasks.outcome import tilt_deg
from workbench.tasks.pour import GRIP_BELOW_RIM, PITCHES
from workbench.tasks.registry import register_task
from workbench.tasks.release import HOLD, OPEN, RestJudge, SetDown
from workbench.urdf import cup_urdf, saucer_urdf

DROP = 0.004             # the held cup's bottom this far above the saucer when it is let go
APPROACH = 0.05
ON_SAUCER = 0.006        # a cup resting on the saucer has its bottom within this of the saucer's top


def held_offset(cat: Catalogue, variant: str) -> tuple[float, float, float]:
    """Where a cup held by its wall stands in the tcp frame (pour's grip): its bottom centre."""
    r, h = cup_dims(cat, variant)
    return (0.0, -(r - 0.003), -(h - GRIP_BELOW_RIM))


def tcp_for(ik: PlanarIK, bottom, offset) -> tuple[np.ndarray, np.ndarray] | None:
    """The TCP (and joints, gripper holding) that put a held cup's bottom centre at `bottom`: the offset turns with
    the arm's pan, so a few fixed-point steps."""
    bottom = np.asarray(bottom, dtype=float)
    tcp = bottom - np.asarray(offset)
    q = None
    for _ in range(4):
        q = ik.solve_near(tcp, PITCHES, 0.0, HOLD)
        if q is None:
            return None
        tcp = bottom - ik.arm.fk(q)[:3, :3] @ np.asarray(offset)
    q = ik.solve_near(tcp, PITCHES, 0.0, HOLD)
    return None if q is None else (tcp, q)


@register_task
class PlaceCup(SetDown):
    name = "place_cup"
    instruction = "set the cup of water down on the saucer"
    index = 6
    tcp_above = True                # the held cup's bottom not pushed into the saucer (height_ref)
    home_tcp = (0.20, 0.0, 0.26)
    home_pitch = 0.0
    descent = Descent(APPROACH, PITCHES, reach_s=1.0, descend_s=0.5, steps=4)
    first = "carry"

    def held(self, rng: np.random.Generator, cat: Catalogue) -> Held:
        variant = choose(rng, [c.name for c in cat.cups])
        return Held("cup", variant, cup_urdf(variant, "water"), held_offset(cat, variant), (0.0, 0.0, 0.0), "water")

    def wants(self, rng, cat: Catalogue, ik: PlanarIK, held):
        variant = choose(rng, [s.name for s in cat.saucers])
        s = cat.saucer(variant)
        offset = held_offset(cat, held.variant)
        return [Want("saucer", "saucer", variant, saucer_urdf(variant), "saucer", s.diameter / 2,
                     accept=lambda x, y, yaw: self._reach(ik, (x, y, s.thickness + DROP), offset))]

    def target(self, cat: Catalogue, target: Placed, held: Held | None = None):
        """The TCP that sets the held cup's bottom on the saucer's centre; the height reference ON_SAUCER below it
        (lower, the cup would be pushed into the saucer)."""
        assert held is not None, "place_cup starts with a cup in the gripper"
        from workbench.arm import PlanarIK, load_arm  # the sampler's IK is not passed here; the arm is the one arm

        s = cat.saucer(target.variant)
        at = tcp_for(PlanarIK(load_arm()), (target.xyz[0], target.xyz[1], s.thickness + DROP), held.offset_xyz)
        assert at is not None, "the sampler accepted a saucer the held cup cannot be set on"
        tcp = at[0]
        return (float(tcp[0]), float(tcp[1]), float(tcp[2])), float(tcp[2] - DROP - ON_SAUCER)

    @staticmethod
    def _reach(ik: PlanarIK, bottom, offset) -> bool:
        at = tcp_for(ik, bottom, offset)
        return at is not None and ik.solve_near(at[0] + [0, 0, APPROACH], PITCHES, 0.0, HOLD) is not None \
            and ik.solve_near(at[0], PITCHES, 0.0, OPEN) is not None

    def goal_point(self, spec: SceneSpec) -> np.ndarray:
        return np.array(spec.target_xyz)

    def carried(self, goal: np.ndarray) -> tuple[float, float]:
        """The held cup upright (no roll) and held until it is down: the goal's gripper is the open one."""
        return 0.0, HOLD

    def judge(self, world, spec: SceneSpec) -> "PlaceCupJudge":
        return PlaceCupJudge(world, spec, world.cat)


class PlaceCupJudge(RestJudge):
    """Success: the cup let go of and at rest, upright (tilt under max_tilt_deg), standing on the saucer (its bottom
    within ON_SAUCER of the saucer's top) with its centre within place_margin of the saucer's. Figures: that
    distance, the cup's tilt and its bottom's height above the saucer."""

    def __init__(self, world, spec: SceneSpec, cat: Catalogue):
        super().__init__(world, spec, cat)
        self.saucer = cat.saucer(spec.objects[0].variant)
        self.centre = np.asarray(link_frame(world.bc, world.bodies[0])[0])

    def placed(self) -> tuple[bool, dict[str, float]]:
        pos, orn = link_frame(self.world.bc, self.body)          # the URDF origin: the cup's bottom centre
        off = float(np.linalg.norm(np.asarray(pos[:2]) - self.centre[:2]))
        tilt = tilt_deg(orn)
        above = float(pos[2] - self.saucer.thickness)
        ok = off < self.o.place_margin and tilt < self.o.max_tilt_deg and abs(above) < ON_SAUCER
        return ok, {"off_centre": off, "cup_tilt_deg": tilt, "above_saucer": above}
