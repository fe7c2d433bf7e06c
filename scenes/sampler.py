"""Seeded placement of objects in table regions without overlap: the same seed gives the same scene."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from workbench.errors import WorkbenchError
from workbench.scenes.catalogue import Catalogue, Region


@dataclass(frozen=True)
class Placed:
    """One object on the table (or held): what it is and where it stands."""
    role: str                       # e.g. "target_cup", "spoon", "interference_cup", "distractor", "held_cup"
    kind: str                       # "cup" | "spoon" | "distractor"
    variant: str                    # cup or spoon name, or distractor kind
    urdf: str
    xyz: tuple[float, float, float]
    yaw: float
    footprint: float
    content: str | None = None


@dataclass(frozen=True)
class Want:
    """A request to the placer: what to put where; `accept` can veto a pose (reachability)."""
    role: str
    kind: str
    variant: str
    urdf: str
    region: str
    footprint: float
    z: float = 0.0
    content: str | None = None
    accept: Callable[[float, float, float], bool] | None = field(default=None, compare=False)


class PlacementError(WorkbenchError):
    """No non-overlapping, acceptable placement was found within the catalogue's try budget (a one-line error)."""


def sample_in_region(rng: np.random.Generator, region: Region) -> tuple[float, float]:
    """A point uniform in area over the annulus sector."""
    r0, r1 = region.radius
    r = math.sqrt(rng.uniform(r0 * r0, r1 * r1))
    b = math.radians(rng.uniform(*region.bearing))
    return r * math.cos(b), r * math.sin(b)


def place(rng: np.random.Generator, cat: Catalogue, wants: list[Want]) -> list[Placed]:
    """Place each wanted object in turn, at random yaw, keeping footprints `clearance` apart."""
    placed: list[Placed] = []
    for want in wants:
        region = cat.regions[want.region]
        for _ in range(cat.placement.max_tries):
            x, y = sample_in_region(rng, region)
            yaw = float(rng.uniform(-math.pi, math.pi))
            if any(math.hypot(x - o.xyz[0], y - o.xyz[1]) < want.footprint + o.footprint + cat.placement.clearance
                   for o in placed):
                continue
            if want.accept is not None and not want.accept(x, y, yaw):
                continue
            placed.append(Placed(want.role, want.kind, want.variant, want.urdf, (x, y, want.z), yaw,
                                 want.footprint, want.content))
            break
        else:
            raise PlacementError(f"could not place {want.role} in region {want.region}")
    return placed


def overlaps(objects: list[Placed], clearance: float) -> bool:
    """True when any two footprints come closer than `clearance` (used by tests and sanity checks)."""
    for i, a in enumerate(objects):
        for b in objects[i + 1:]:
            if math.hypot(a.xyz[0] - b.xyz[0], a.xyz[1] - b.xyz[1]) < a.footprint + b.footprint + clearance - 1e-12:
                return True
    return False
