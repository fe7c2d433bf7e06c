"""Perturbation factors: what may change in how a scene looks without changing the scene (The Colosseum's idea,
made paired).

A demo depends only on (seed, task, scene, slot) (collect/plan.py). A factor is drawn after the scene, from its own
stream of the demo's seed, so a perturbed collection holds its clean twin's scenes demo for demo (objects, poses,
labels, the expert's motion) and differs only in what the factor changes; the drop it causes is a paired
difference. No factor touches what physics sees: added objects are visual only, the camera moves only the renderer.
`--perturb` draws the `test` ranges of catalogue [perturb.*] (held-out colours and kinds), `--randomise` the `train`
ones (domain randomisation). One demo's drawn values are a `Perturbation`, stored in its ep_meta["perturb"];
`World.build` applies them.
"""
from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from workbench.errors import WorkbenchError
from workbench.scenes.catalogue import Camera, Catalogue, Region
from workbench.scenes.sampler import sample_in_region

FACTORS = ("light", "table", "objects", "camera", "distractors", "background", "sensor")
ALL = "all"                    # every factor at once (each drawn as it is alone)
MODES = ("test", "train")      # --perturb: the held-out ranges; --randomise: the training ones
STREAM = 0x7065               # the spawn key's first entry: the factors' streams, apart from the scene's own rng
WHITE = (1.0, 1.0, 1.0)        # the renderer's empty background, which a level-0 background keeps


def parse_factors(items: Iterable[str], what: str = "--perturb") -> tuple[tuple[str, float], ...]:
    """['light=0.5', 'camera'] -> (('light', 0.5), ('camera', 1.0)); 'all' is every factor. One-line errors."""
    out: dict[str, float] = {}
    for item in items:
        name, eq, level_text = item.partition("=")
        name = name.strip()
        if eq and not level_text.strip():
            raise WorkbenchError(f"{what} {item}: give a level after '=' (a number in [0, 1]), or no '=' for 1")
        try:
            level = float(level_text) if level_text else 1.0
        except ValueError:
            raise WorkbenchError(f"{what} {item}: the level must be a number in [0, 1]") from None
        if not (math.isfinite(level) and 0.0 <= level <= 1.0):
            raise WorkbenchError(f"{what} {item}: the level must be in [0, 1]")
        names = FACTORS if name == ALL else (name,)
        if name != ALL and name not in FACTORS:
            raise WorkbenchError(f"{what}: unknown factor {name!r} (factors: {', '.join(FACTORS)}, or {ALL})")
        for n in names:
            if n in out:
                raise WorkbenchError(f"{what}: factor {n} given twice")
            out[n] = level
    return tuple((n, out[n]) for n in FACTORS if n in out)


def describe(factors: Iterable[tuple[str, float]]) -> str:
    """(('light', 1.0), ('table', 0.5)) -> 'light, table=0.5': factors as --perturb and --randomise take them."""
    return ", ".join(n if lv == 1 else f"{n}={lv:g}" for n, lv in factors)


def looks(perturb: tuple[tuple[str, float], ...], randomise: tuple[tuple[str, float], ...]) -> dict[str, tuple[str, float]]:
    """factor -> (mode, level) of a collection; a factor both perturbed and randomised is refused."""
    both = sorted({n for n, _ in perturb} & {n for n, _ in randomise})
    if both:
        raise WorkbenchError(f"factor {both[0]} is both in --perturb and --randomise: a demo draws a factor one way")
    return {n: ("test", lv) for n, lv in perturb} | {n: ("train", lv) for n, lv in randomise}


def _towards(nominal, drawn, level: float) -> list[float]:
    """The nominal value moved `level` of the way to the drawn one."""
    a, b = np.asarray(nominal, dtype=float), np.asarray(drawn, dtype=float)
    return (a + level * (b - a)).tolist()


def _rng(seed: int, factor: str) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(STREAM, FACTORS.index(factor))))


# --- drawing, one function a factor ------------------------------------------------------------------------

def _light(rng, r: dict, cat: Catalogue, mode: str, level: float) -> dict:
    d = np.asarray(cat.light.direction, dtype=float)
    d /= np.linalg.norm(d)
    az0, el0 = math.degrees(math.atan2(d[1], d[0])), math.degrees(math.asin(d[2]))
    az = az0 + level * rng.uniform(-r["azimuth_deg"], r["azimuth_deg"])
    el = el0 + level * (rng.uniform(*r["elevation_deg"]) - el0)
    a, e = math.radians(az), math.radians(el)
    light = cat.light
    direction = list(light.direction) if level == 0 else [math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)]
    return {"direction": direction,
            "colour": _towards(light.colour, rng.uniform(*r["colour"], size=3), level),
            "distance": light.distance,
            "ambient": _towards(light.ambient, rng.uniform(*r["ambient"]), level),
            "diffuse": _towards(light.diffuse, rng.uniform(*r["diffuse"]), level),
            "specular": _towards(light.specular, rng.uniform(*r["specular"]), level)}


def _table(rng, r: dict, cat: Catalogue, mode: str, level: float) -> dict:
    rgb = _towards(cat.table.rgba[:3], rng.uniform(*r["rgb"], size=3), level)
    textured = rng.random() < r["texture_share"]            # drawn whatever the level, so the stream stays put
    second = rng.uniform(*r["rgb"], size=3)
    period = int(rng.integers(r["texture_period"][0], r["texture_period"][1] + 1))
    out: dict[str, Any] = {"rgba": rgb + [1.0], "texture": None}
    if textured and level > 0:
        out["texture"] = {"second": _towards(rgb, second, level), "period": period}
    return out


def _colour(rng, r: dict, mode: str) -> np.ndarray:
    """A test colour from the held-out palette, or a training colour kept away from every one of them."""
    palette = np.asarray(r["test_palette"], dtype=float)[:, :3]
    if mode == "test":
        return palette[int(rng.integers(len(palette)))]
    for _ in range(1000):
        c = rng.uniform(*r["train_rgb"], size=3)
        if np.min(np.linalg.norm(palette - c, axis=1)) >= r["holdout_distance"]:
            return c
    raise WorkbenchError("catalogue [perturb.objects]: no training colour lies holdout_distance from the test palette")


def _objects(rng, r: dict, cat: Catalogue, mode: str, level: float, spec) -> dict:
    """A new colour for each cup and spoon, in the world's body order (the table objects, then the held one)."""
    items = [(o.role, o.kind, o.variant) for o in spec.objects] + (
        [("held", spec.held.kind, spec.held.variant)] if spec.held else [])
    out = []
    for i, (role, kind, variant) in enumerate(items):
        if kind not in ("cup", "spoon"):
            continue
        base = (cat.cup(variant) if kind == "cup" else cat.spoon(variant)).rgba
        out.append({"body": i, "role": role, "from": list(base),
                    "rgba": _towards(base[:3], _colour(rng, r, mode), level) + [base[3]]})
    return {"recoloured": out}


def _camera(rng, r: dict, cat: Catalogue, mode: str, level: float) -> dict:
    """Every catalogue camera moved (so any recorded subset of them is)."""
    out = {}
    for name, cam in cat.cameras.items():
        eye = np.add(cam.eye, level * rng.uniform(-1, 1, size=3) * r["eye_cm"] / 100)
        target = np.add(cam.target, level * rng.uniform(-1, 1, size=3) * r["target_cm"] / 100)
        out[name] = {"eye": eye.tolist(), "target": target.tolist(),
                     "fov": cam.fov + level * float(rng.uniform(-r["fov_deg"], r["fov_deg"]))}
    return out


def _distractors(rng, r: dict, cat: Catalogue, mode: str, level: float, spec) -> dict:
    """Visual-only objects on the table, clear of every object the scene has; `level` keeps the first share."""
    shapes = r["test_shapes"] if mode == "test" else r["train_shapes"]
    count = int(rng.integers(r["count"][0], r["count"][1] + 1))
    region: Region = cat.regions["distractor"]
    taken = [(o.xyz[0], o.xyz[1], o.footprint) for o in spec.objects]
    items = []
    for _ in range(count):
        shape = str(shapes[int(rng.integers(len(shapes)))])
        size = (rng.uniform(*r["size_cm"], size=3) / 100).tolist()
        rgb = rng.uniform(*r["rgb"], size=3).tolist()
        yaw = float(rng.uniform(-math.pi, math.pi))
        foot = math.hypot(size[0], size[1]) / 2
        for _ in range(cat.placement.max_tries):
            x, y = sample_in_region(rng, region)
            if all(math.hypot(x - ox, y - oy) >= foot + of + cat.placement.clearance for ox, oy, of in taken):
                taken.append((x, y, foot))
                items.append({"shape": shape, "size": size, "rgba": rgb + [1.0], "xyz": [x, y, size[2] / 2],
                              "yaw": yaw})
                break
    return {"added": items[:int(round(level * len(items)))]}


def _background(rng, r: dict, cat: Catalogue, mode: str, level: float) -> dict:
    return {"floor": _towards(WHITE, rng.uniform(*r["rgb"], size=3), level) + [1.0],
            "wall": _towards(WHITE, rng.uniform(*r["rgb"], size=3), level) + [1.0]} if level > 0 else {}


def _sensor(rng, r: dict, cat: Catalogue, mode: str, level: float) -> dict:
    return {"noise_std": level * float(rng.uniform(*r["noise_std"])),
            "blur_sigma": level * float(rng.uniform(*r["blur_sigma"]))}


DRAW = {"light": _light, "table": _table, "camera": _camera, "background": _background, "sensor": _sensor}
DRAW_IN_SCENE = {"objects": _objects, "distractors": _distractors}     # these need the scene's objects


@dataclass(frozen=True)
class Perturbation:
    """One demo's drawn factors: factor -> its values (with its mode and level), in FACTORS order; JSON as is."""
    seed: int
    values: dict

    @property
    def factors(self) -> tuple[str, ...]:
        return tuple(self.values)

    def get(self, factor: str) -> dict | None:
        return self.values.get(factor)

    def cameras(self, cat: Catalogue) -> dict[str, Camera]:
        """The catalogue's cameras as this demo renders them."""
        moved = self.values.get("camera")
        if not moved:
            return dict(cat.cameras)
        return {n: replace(c, eye=tuple(moved[n]["eye"]), target=tuple(moved[n]["target"]), fov=moved[n]["fov"])
                for n, c in cat.cameras.items()}

    def meta(self) -> dict:
        return {"seed": self.seed, "factors": self.values}

    @classmethod
    def from_meta(cls, meta: dict | None) -> Perturbation | None:
        return cls(int(meta["seed"]), dict(meta["factors"])) if meta else None


def draw(seed: int, asked: dict[str, tuple[str, float]], cat: Catalogue, spec) -> Perturbation | None:
    """The factors `asked` (factor -> (mode, level)) drawn for the demo of `seed` built from `spec`; None: none."""
    if not asked:
        return None
    values = {}
    for factor in FACTORS:
        if factor not in asked:
            continue
        mode, level = asked[factor]
        rng, ranges = _rng(seed, factor), cat.perturb[factor]
        drawn = (DRAW_IN_SCENE[factor](rng, ranges, cat, mode, level, spec) if factor in DRAW_IN_SCENE
                 else DRAW[factor](rng, ranges, cat, mode, level))
        values[factor] = {"mode": mode, "level": level, **drawn}
    return Perturbation(seed, values)


# --- what a sensor does to a frame -------------------------------------------------------------------------

def _blur(img: np.ndarray, sigma: float) -> np.ndarray:
    """A separable Gaussian blur (edges repeated; taps to 2.5 sigma), float32 in and out."""
    radius = max(1, int(math.ceil(2.5 * sigma)))
    k = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma) ** 2)
    k = (k / k.sum()).astype(np.float32)
    out = img
    for axis in (0, 1):
        pad = [(0, 0)] * out.ndim
        pad[axis] = (radius, radius)
        padded = np.pad(out, pad, mode="edge")
        n = out.shape[axis]
        acc = np.zeros_like(out)
        for i, w in enumerate(k):
            acc += w * (padded[i:i + n] if axis == 0 else padded[:, i:i + n])
        out = acc
    return out


def sensor(rgb: np.ndarray, values: dict, seed: int, frame: int) -> np.ndarray:
    """A frame through the drawn sensor: blurred, then fresh Gaussian noise (its own stream a frame), uint8."""
    out = rgb.astype(np.float32)
    if values.get("blur_sigma", 0) > 0:
        out = _blur(out, values["blur_sigma"])
    if values.get("noise_std", 0) > 0:
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(STREAM, FACTORS.index("sensor"), frame)))
        out += np.float32(values["noise_std"]) * rng.standard_normal(size=out.shape, dtype=np.float32)
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)
