"""The pour's water as rigid particles: spawned settled in a cup, and where they are afterwards.

A pour is judged by where its water ends up, so the water has to exist in the physics. Small spheres of about
a gram (catalogue [particles]) are spawned in a lattice at the bottom of the held cup when the pour starts,
which keeps them out of the cost of the carry. They do not collide with the arm: the jaws sit in the cup's
wall, and water would run round them.
"""
from __future__ import annotations

import math

import numpy as np

from workbench.bullet import BulletClient, in_frame, link_frame, p
from workbench.scenes.catalogue import Catalogue, CupSpec

BATCH = 64           # createMultiBody's batchPositions: one call makes this many spheres
# Each particle a plain rigid body (Bullet's btRigidBody, "maximal coordinates"), not a one-link multibody: the
# particles' contacts are then solved on the rigid-body path, a third cheaper, and the expert's outcomes stay as
# they were (on 120 pours every success flag the same, the arm's path within 0.05 mm: docs/throughput.md)
MAXIMAL_COORDINATES = True


def water_volume(cat: Catalogue, cup: CupSpec) -> float:
    """Litres of water a cup holds at its water level (inside the wall, above the bottom)."""
    g = cat.cup_geometry
    inner = cup.rim_diameter / 2 - g.wall
    return math.pi * inner ** 2 * (cat.contents["water"].level * cup.height - g.bottom) * 1000.0


def particle_count(cat: Catalogue, cup: CupSpec) -> int:
    """One particle a `ml_per_particle` of the cup's water, at least 8."""
    return max(8, round(water_volume(cat, cup) * 1000.0 / cat.particles.ml_per_particle))


def lattice(cat: Catalogue, cup: CupSpec, n: int) -> np.ndarray:
    """(n, 3) sphere centres in the cup's frame (origin at its bottom centre), lowest layers first."""
    r, g = cat.particles.radius, cat.cup_geometry
    inner = cup.rim_diameter / 2 - g.wall - r - 0.001
    step = 2 * r * 1.02
    grid = np.arange(-inner, inner + 1e-9, step)
    layer = np.array([(x, y) for x in grid for y in grid if x * x + y * y <= inner * inner])
    pts: list[np.ndarray] = []
    z = g.bottom + r + 0.001
    while len(pts) < n:
        pts.extend(np.column_stack([layer, np.full(len(layer), z)]))
        z += step
    return np.array(pts[:n])


PARKED_AT = (1000.0, 0.0, 0.0)     # where the water waits, metres: beyond every camera's far plane, touching nothing
PARKED_STEP = 0.05                 # between waiting particles: further apart than a contact is looked for


def make(bc: BulletClient, cat: Catalogue, cup: CupSpec, arm: int) -> list[int]:
    """The particles a cup of spec `cup` holds, made with the scene where they wait (PARKED_AT, apart, falling
    freely) until `pour_into` fills the cup with them: made later, mid-episode, they would take body ids a
    perturbation's decor had freed (world.py), and Bullet's solver sweeps bodies in that order."""
    n = particle_count(cat, cup)
    x0, y0, z0 = PARKED_AT
    side = math.ceil(math.sqrt(n))
    return _bodies(bc, cat, arm, [(x0 + PARKED_STEP * (i % side), y0 + PARKED_STEP * (i // side), z0) for i in range(n)])


def pour_into(bc: BulletClient, cat: Catalogue, ids: list[int], cup_body: int, cup: CupSpec) -> None:
    """Put the waiting particles `ids` into `cup_body` (a cup of spec `cup`, wherever it stands), at rest in their
    lattice at its bottom."""
    for b, at in zip(ids, _in_cup(bc, cat, cup_body, cup, len(ids))):
        bc.resetBasePositionAndOrientation(b, at, (0, 0, 0, 1))
        bc.resetBaseVelocity(b, (0, 0, 0), (0, 0, 0))


def spawn(bc: BulletClient, cat: Catalogue, cup_body: int, cup: CupSpec, arm: int) -> list[int]:
    """Fill `cup_body` (a cup of spec `cup`, wherever it stands) with new particles; their body ids."""
    return _bodies(bc, cat, arm, _in_cup(bc, cat, cup_body, cup, particle_count(cat, cup)))


def _in_cup(bc: BulletClient, cat: Catalogue, cup_body: int, cup: CupSpec, n: int) -> list:
    """The world points of `n` particles' lattice at the bottom of `cup_body`, wherever it stands."""
    pos, orn = link_frame(bc, cup_body)
    return [bc.multiplyTransforms(pos, orn, tuple(x), (0, 0, 0, 1))[0] for x in lattice(cat, cup, n)]


def _bodies(bc: BulletClient, cat: Catalogue, arm: int, world: list) -> list[int]:
    """Particles at the points `world`, as the catalogue makes them: spheres the arm passes through."""
    part = cat.particles
    col = bc.createCollisionShape(p.GEOM_SPHERE, radius=part.radius)
    vis = bc.createVisualShape(p.GEOM_SPHERE, radius=part.radius, rgbaColor=part.rgba)
    ids: list[int] = []
    for i in range(0, len(world), BATCH):
        chunk = world[i:i + BATCH]
        made = bc.createMultiBody(part.mass, col, vis, batchPositions=chunk, useMaximalCoordinates=MAXIMAL_COORDINATES)
        ids.extend([made] if isinstance(made, int) else made)
    links = range(-1, bc.getNumJoints(arm))
    for b in ids:
        bc.changeDynamics(b, -1, lateralFriction=part.friction, rollingFriction=0.002, spinningFriction=0.002,
                          restitution=0.0)
        for link in links:
            bc.setCollisionFilterPair(arm, b, link, -1, 0)
    return ids


def positions(bc: BulletClient, ids: list[int]) -> np.ndarray:
    """(n, 3) particle centres."""
    return np.array([bc.getBasePositionAndOrientation(b)[0] for b in ids]).reshape(len(ids), 3)


def speeds(bc: BulletClient, ids: list[int]) -> np.ndarray:
    """(n,) particle speeds, m/s (one norm over the array: the judge asks every control step)."""
    return np.linalg.norm(np.array([bc.getBaseVelocity(b)[0] for b in ids]).reshape(len(ids), 3), axis=1)


def inside(bc: BulletClient, cup_body: int, points: np.ndarray, inner_radius: float, height: float) -> np.ndarray:
    """Which points lie inside a cup's rim cylinder (in its own frame, so a tipped cup counts as tipped)."""
    local = in_frame(bc, cup_body, points)
    return (np.hypot(local[:, 0], local[:, 1]) < inner_radius) & (local[:, 2] > -0.002) & (local[:, 2] < height)
