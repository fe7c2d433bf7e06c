"""Typed view of `catalogue.toml`: the one place where object variants, regions and the cameras live."""
from __future__ import annotations

import hashlib
import sys
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:                              # Python 3.10: tomli, the package tomllib was made from (a dependency there)
    import tomli as tomllib

CATALOGUE_FILE = "catalogue.toml"
WATER_MODES = ("particles", "none")   # the pour's water: rigid particles (judged), or none (not judged)
PAPER_CAMERA = "agentview"         # the paper's one fixed camera: the default view of every command


@dataclass(frozen=True)
class CupSpec:
    name: str
    rgba: tuple[float, ...]
    rim_diameter: float
    height: float


@dataclass(frozen=True)
class CupGeometry:
    wall: float
    bottom: float
    segments: int
    mass: float


@dataclass(frozen=True)
class Content:
    rgba: tuple[float, ...]
    level: float


@dataclass(frozen=True)
class Particles:
    """The pour's water as rigid spheres (catalogue [particles]); mode "none" leaves them out."""
    radius: float
    mass: float
    friction: float
    ml_per_particle: float
    rgba: tuple[float, ...]
    mode: str = "particles"


@dataclass(frozen=True)
class Outcomes:
    """The thresholds of the tasks' physical success (catalogue [outcomes], Task.outcome)."""
    pour_share: float
    settle_s: float
    lift: float
    hold_s: float
    stir_share: float
    stir_s: float
    rim_margin: float
    max_tilt_deg: float
    max_shift: float
    rest_speed: float
    place_margin: float


@dataclass(frozen=True)
class SpoonSpec:
    name: str
    rgba: tuple[float, ...]


@dataclass(frozen=True)
class SpoonGeometry:
    handle: tuple[float, float, float]
    bowl_radius: float
    bowl_thickness: float
    bowl_offset: float
    mass: float


@dataclass(frozen=True)
class Sugar:
    """add_sugar's cube, held from the first frame."""
    size: float
    rgba: tuple[float, ...]
    mass: float


@dataclass(frozen=True)
class SaucerSpec:
    """A flat disc a cup is set down on (place_cup), origin at its bottom centre."""
    name: str
    rgba: tuple[float, ...]
    diameter: float
    thickness: float


@dataclass(frozen=True)
class Distractor:
    rgba: tuple[float, ...]
    size: tuple[float, float, float]
    footprint: float


@dataclass(frozen=True)
class Region:
    """An annulus sector around the arm's base: radius in metres, bearing in degrees from +x."""
    radius: tuple[float, float]
    bearing: tuple[float, float]


@dataclass(frozen=True)
class Table:
    size: tuple[float, float, float]
    centre_xy: tuple[float, float]
    rgba: tuple[float, ...]


@dataclass(frozen=True)
class Placement:
    clearance: float
    spoon_footprint: float
    max_tries: int
    distractors: tuple[int, int]


@dataclass(frozen=True)
class Camera:
    """A fixed pinhole camera: looks from `eye` at `target`; `fov` is vertical, in degrees."""
    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float]
    fov: float
    near: float
    far: float


@dataclass(frozen=True)
class Light:
    """The light of every rendered frame (catalogue [light]: the renderer's own defaults, passed explicitly)."""
    direction: tuple[float, float, float]
    colour: tuple[float, float, float]
    distance: float
    ambient: float
    diffuse: float
    specular: float

    def render_args(self) -> dict:
        """getCameraImage's light keywords."""
        return {"lightDirection": list(self.direction), "lightColor": list(self.colour),
                "lightDistance": self.distance, "lightAmbientCoeff": self.ambient,
                "lightDiffuseCoeff": self.diffuse, "lightSpecularCoeff": self.specular}


@dataclass(frozen=True)
class Catalogue:
    version: int
    table: Table
    cups: tuple[CupSpec, ...]
    cup_geometry: CupGeometry
    contents: dict[str, Content]
    particles: Particles
    outcomes: Outcomes
    spoons: tuple[SpoonSpec, ...]
    spoon_geometry: SpoonGeometry
    sugar: Sugar
    saucers: tuple[SaucerSpec, ...]
    distractors: dict[str, Distractor]
    regions: dict[str, Region]
    placement: Placement
    cameras: dict[str, Camera]
    light: Light
    perturb: dict                  # factor -> its ranges (catalogue [perturb.*]; perturb.py reads them)
    digest: str

    @property
    def camera(self) -> Camera:
        """The paper's camera (`agentview`)."""
        return self.cameras[PAPER_CAMERA]

    def cup(self, name: str) -> CupSpec:
        return next(c for c in self.cups if c.name == name)

    def spoon(self, name: str) -> SpoonSpec:
        return next(s for s in self.spoons if s.name == name)

    def saucer(self, name: str) -> SaucerSpec:
        return next(s for s in self.saucers if s.name == name)


def _tuple(d: dict) -> dict:
    return {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}


def catalogue_path() -> Path:
    return Path(str(resources.files(__package__))) / CATALOGUE_FILE


def load_catalogue(path: Path | None = None) -> Catalogue:
    """Parse the catalogue; its SHA-256 goes into every dataset so a changed catalogue is noticed."""
    raw = (path or catalogue_path()).read_bytes()
    d = tomllib.loads(raw.decode())
    return Catalogue(
        version=d["version"],
        table=Table(**_tuple(d["table"])),
        cups=tuple(CupSpec(**_tuple(c)) for c in d["cups"]),
        cup_geometry=CupGeometry(**d["cup_geometry"]),
        contents={k: Content(**_tuple(v)) for k, v in d["contents"].items()},
        particles=Particles(**_tuple(d["particles"])),
        outcomes=Outcomes(**d["outcomes"]),
        spoons=tuple(SpoonSpec(**_tuple(s)) for s in d["spoons"]),
        spoon_geometry=SpoonGeometry(**_tuple(d["spoon_geometry"])),
        sugar=Sugar(**_tuple(d["sugar"])),
        saucers=tuple(SaucerSpec(**_tuple(s)) for s in d["saucers"]),
        distractors={k: Distractor(**_tuple(v)) for k, v in d["distractors"].items()},
        regions={k: Region(**_tuple(v)) for k, v in d["regions"].items()},
        placement=Placement(**_tuple(d["placement"])),
        cameras={k: Camera(**_tuple(v)) for k, v in d["cameras"].items()},
        light=Light(**_tuple(d["light"])),
        perturb=dict(d["perturb"]),
        digest=hashlib.sha256(raw).hexdigest(),
    )
