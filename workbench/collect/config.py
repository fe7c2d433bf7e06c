"""The header codec: a collection's config, the header `collect` writes from it, and the config read back from a
header (to resume, repair, merge, and say how to remake a file)."""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, replace

from workbench import __version__
from workbench.arm import load_arm
from workbench.cameras import DEFAULT_CAMERAS, camera_record
from workbench.cli_args import bounded, camera_names, flag
from workbench.cli_args import resolution as resolution_type
from workbench.cli_args import seed as seed_type
from workbench.constants import CONTROL_HZ
from workbench.recorders.hdf5 import SCHEMA_VERSION
from workbench.recorders.meta import DatasetMeta
from workbench.render import DEFAULT_RENDERER, EGL_FROM_PIXELS, RENDERERS, header_record, of_header, resolve
from workbench.scenes.catalogue import PAPER_CAMERA, WATER_MODES, Catalogue
from workbench.tasks import PAPER_TASKS
from workbench.urdf import urdf_dir

PAPER_COUNTS = {"simple": 100, "complex": 40}   # per task: the CM dataset, 420 demos


@dataclass(frozen=True)
class CollectConfig:
    """Everything that decides a dataset's content; two runs with equal configs write equal data. The flag() fields
    are `collect`'s flags as they are; tasks, counts and the factors are given in the shapes of their own flags."""
    tasks: tuple[str, ...] = PAPER_TASKS
    counts: tuple[tuple[str, int], ...] = tuple(PAPER_COUNTS.items())   # scene -> demos per task
    seed: int = flag(0, "the collection's seed: every demo's scene and attempts derive from it and its index",
                     parse=seed_type)
    resolution: tuple[int, int] = flag((640, 480), "frame size", metavar="WxH", parse=resolution_type)
    record_hz: float = flag(10.0, "frames recorded a second (physics runs at 240 Hz)",
                            parse=bounded(float, *CONTROL_HZ, " (physics runs at 240 Hz)"))
    depth: bool = flag(False, "also record depth of every camera (obs/<camera>_depth, metres)")
    cameras: tuple[str, ...] = flag(DEFAULT_CAMERAS, "cameras to record, comma-separated, agentview first "
                                    "(scenes/catalogue.toml: agentview, sideview, topview); each renders every frame",
                                    metavar="NAMES", parse=camera_names)
    water: str = flag("particles", "the pour's water: rigid particles, judged by where they land, or none: cheaper, "
                      "and pour outcomes are then not judged", choices=WATER_MODES)
    renderer: str = flag(DEFAULT_RENDERER, "what draws the frames: tiny (TinyRenderer, software), egl (PyBullet's "
                         "EGL plug-in, faster for large frames), or auto (EGL from "
                         f"{EGL_FROM_PIXELS:,} pixels a frame, 800x600, where it loads); recorded in the header", choices=RENDERERS)
    perturb: tuple[tuple[str, float], ...] = ()      # (factor, level) drawn from the held-out ranges (perturb.py)
    randomise: tuple[tuple[str, float], ...] = ()    # (factor, level) drawn from the training ranges

    def looks(self) -> dict[str, tuple[str, float]]:
        """factor -> (mode, level) each demo draws (perturb.draw); empty for a clean collection."""
        from workbench.perturb import looks

        return looks(self.perturb, self.randomise)

    def resolved(self) -> "CollectConfig":
        """This config with `auto` made tiny or egl for its frame size (render.py): what the header records."""
        return replace(self, renderer=resolve(self.renderer, self.resolution))

    def catalogue(self, cat: Catalogue) -> Catalogue:
        """The catalogue this collection runs on: its particles switched to this config's `water`."""
        return replace(cat, particles=replace(cat.particles, mode=self.water))

    def env_args(self, cat: Catalogue) -> dict:
        digests = {p.name: hashlib.sha256(p.read_bytes()).hexdigest()[:16] for p in sorted(urdf_dir().glob("*.urdf"))}
        c = cat.camera
        arm = load_arm()
        w, h = self.resolution
        return {"env_name": "workbench-coffee-maker", "type": "workbench",
                "env_kwargs": {"camera": {"name": PAPER_CAMERA, "eye": c.eye, "target": c.target, "up": c.up,
                                          "fov": c.fov, "near": c.near, "far": c.far},
                               "cameras": [camera_record(n, cat.cameras[n], w, h, self.depth) for n in self.cameras],
                               "resolution": list(self.resolution), "record_hz": self.record_hz,
                               "depth": self.depth, "water": self.water, "physics_hz": 240, **header_record(self.renderer),
                               "actions": {"type": "joint_position", "normalized": "2 (q - low) / (high - low) - 1",
                                           "joints": list(arm.names), "low": arm.lower.tolist(),
                                           "high": arm.upper.tolist()},
                               "catalogue": {"version": cat.version, "sha256": cat.digest},
                               "urdf_sha256": digests}}

    def job(self) -> dict:
        # counts stay an ordered list: the plan's order (and so every demo's name) follows it; a clean job's header
        # is the one it was before there were factors
        looks = {k: [[n, lv] for n, lv in v] for k, v in (("perturb", self.perturb), ("randomise", self.randomise)) if v}
        return {"tasks": list(self.tasks), "counts": [[scene, n] for scene, n in self.counts], "seed": self.seed} | looks


def header(cfg: CollectConfig, cat: Catalogue, shard: tuple[int, int] | None) -> dict:
    """The /data attributes every part, shard and final file of this job carries (what resuming compares)."""
    return {"env_args": json.dumps(cfg.env_args(cat), sort_keys=True), "job": json.dumps(cfg.job(), sort_keys=True),
            "shard": json.dumps(list(shard) if shard else None), "schema_version": SCHEMA_VERSION,
            "workbench_version": __version__}


def config_from_header(head: dict) -> CollectConfig:
    """Rebuild the collection config a file was made with (for merging and resuming); KeyError, TypeError or
    ValueError for a header that no `collect` job wrote."""
    meta = DatasetMeta(head)
    job, env = meta.job, meta.env_kwargs
    return CollectConfig(tasks=tuple(job["tasks"]), counts=tuple((scene, int(n)) for scene, n in job["counts"]), seed=job["seed"],
                         resolution=tuple(env["resolution"]), record_hz=meta.record_hz, depth=meta.depth, cameras=meta.cameras,
                         water=env.get("water", "none"), renderer=of_header(env),
                         perturb=tuple((n, float(lv)) for n, lv in job.get("perturb", [])),
                         randomise=tuple((n, float(lv)) for n, lv in job.get("randomise", [])))
