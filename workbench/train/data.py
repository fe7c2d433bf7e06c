"""The MSRnet data loader: first frame, goal joints and task of each demo, read lazily from HDF5.

Each worker process opens the file once; images are resized to the profile's input and normalised
as ImageNet backbones expect; colours are kept (no augmentation that would change which cup it is).
A multi-view model gets every camera's first frame, (V, C, H, W); with depth, C = 4 (RGB, then depth).
"""
from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import torch
import torch.nn.functional as F
from PIL import Image
from torch.utils.data import Dataset

from workbench.arm import load_arm
from workbench.cameras import DEFAULT_CAMERAS, depth_key, image_key
from workbench.errors import WorkbenchError
from workbench.recorders.hdf5 import ALL, IMAGE_KEY, split_leaks
from workbench.recorders.labels import label_problem, place_problem
from workbench.recorders.meta import CHECKSUM_ATTR, DatasetMeta, demo_order
from workbench.recorders.reading import READ_ERRORS, mask_names, open_dataset, unreadable
from workbench.tasks import TASKS

IMAGENET_MEAN = torch.tensor([0.485, 0.456, 0.406]).view(3, 1, 1)
IMAGENET_STD = torch.tensor([0.229, 0.224, 0.225]).view(3, 1, 1)
REQUIRED = (IMAGE_KEY, "goal_joints")
# depth (metres) to the scale of the normalised colours: the table lies 0.4-1.1 m from every camera
DEPTH_MEAN, DEPTH_STD, DEPTH_MAX = 0.75, 0.25, 2.0
LABEL_TOL = 1e-3                 # rad: a goal stored as float32 may sit a rounding outside the URDF limits


@dataclass(frozen=True)
class Sample:
    demo: str
    task: str
    scene: str
    target_xyz: tuple[float, float, float]
    height_ref: float
    slot: int = -1               # the demo's slot within its (task, scene): the first N slots are a smaller dataset
    digest: str = ""             # its sha256 attribute ("" when it has none): the same bytes in any file
    key: str = ""                # "<seed>/<task>/<scene>" ("" without a seed): the same scene at any resolution


def _text(v) -> str:
    """An HDF5 attribute as text (h5py gives str, bytes or numpy scalars, as the writer stored it)."""
    return v.decode() if isinstance(v, bytes) else str(v)


def seen_identity(group: h5py.Group | Mapping[str, Any]) -> tuple[str, str]:
    """(digest, key) of one demo: what a checkpoint records of its training demos so that evaluation can tell a
    seen demo from a held-out one. The digest catches a byte-identical copy; the key, from the per-attempt seed
    that (collection seed, task, scene, slot, attempt) determine, the same scene collected at another resolution.
    "" for what the demo does not carry (a file from before checksums, a demo without a seed)."""
    a = group.attrs if isinstance(group, h5py.Group) else group      # a group, or its attributes already read
    digest = _text(a[CHECKSUM_ATTR]) if CHECKSUM_ATTR in a else ""
    if "seed" not in a or "task_name" not in a or "scene" not in a:
        return digest, ""
    seed = a["seed"]
    seed = str(int(seed)) if isinstance(seed, (int, np.integer)) else _text(seed)
    return digest, f"{seed}/{_text(a['task_name'])}/{_text(a['scene'])}"


def select_demos(path: Path, split: str, scenes: str = "all", task: str | None = None) -> list[Sample]:
    """Demos of one split (mask/train|valid|test, or "all": a held-out test file used whole), optionally one
    scene type and one task."""
    with open_dataset(path) as f:
        present = _demo_names(f, path)
        if split == ALL:
            names = sorted(present, key=demo_order)
        elif "mask" not in f or f"mask/{split}" not in f:
            raise WorkbenchError(f"{path}: has no mask/{split} split")
        else:
            names = _mask(f, path, split)
        if scenes != "all":
            keep = set(_mask(f, path, scenes))
            names = [n for n in names if n in keep]
        absent = [n for n in names if n not in present]
        if absent:
            more = f" and {len(absent) - 1} more" if len(absent) > 1 else ""
            raise WorkbenchError(f"{path}: mask/{split} names {absent[0]}{more}, which the file lacks (damaged or "
                                 f"incomplete); run `workbench verify {path}`")
        places = _places(f)
        out = []
        for n in names:
            try:
                g = f["data"][n]
                attrs = dict(g.attrs)          # each attribute read once: h5py reads one per access, the checks many
                problem = label_problem(attrs) or (place_problem(attrs, places[n]) if n in places else None)
                if problem is not None:
                    raise WorkbenchError(f"{path}: {n} {problem}; run `workbench verify {path}`")
                sample = _sample(g, attrs, n, path, task)
            except READ_ERRORS as exc:
                raise unreadable(path, n, exc) from None
            if sample is not None:
                out.append(sample)
    return out


def _places(f: h5py.File) -> dict[str, tuple[str, str, int]]:
    """Where the job's plan puts each demo ({} for a file whose header names no job, or one that does not parse:
    verify names that)."""
    try:
        return DatasetMeta.of(f).planned_slots()
    except (KeyError, TypeError, ValueError, *READ_ERRORS):
        return {}


def _demo_names(f: h5py.File, path: Path) -> set[str]:
    """The names under /data; an index that does not read back is a damaged file, said in one line."""
    try:
        return set(f["data"])
    except READ_ERRORS as exc:
        raise unreadable(path, "its demo index", exc) from None


def _mask(f: h5py.File, path: Path, key: str) -> list[str]:
    try:
        return mask_names(f, key)
    except READ_ERRORS as exc:
        raise unreadable(path, f"mask/{key}", exc) from None


def _sample(g: h5py.Group, attrs: Mapping[str, Any], name: str, path: Path, task: str | None) -> Sample | None:
    """One demo's sample (`attrs`: its attributes, read and label-checked by the caller), or None when it is
    another task's."""
    missing = [k for k in REQUIRED if k not in g] + [a for a in ("task_name", "scene", "ep_meta") if a not in attrs]
    if missing:
        raise WorkbenchError(f"{path}: {name} lacks {', '.join(missing)}; not a workbench CM dataset")
    if task is not None and attrs["task_name"] != task:
        return None
    target, height = _goal(attrs, name, path)
    return Sample(name, _text(attrs["task_name"]), _text(attrs["scene"]), target, height,
                  int(attrs.get("slot", -1)), *seen_identity(attrs))


def _goal(attrs: Mapping[str, Any], name: str, path: Path) -> tuple[tuple[float, float, float], float]:
    """The target and height rule of a demo's ep_meta, which validation scores against; bad ones in one line."""
    try:
        meta = json.loads(attrs["ep_meta"])
        target, height = tuple(float(v) for v in meta["target_xyz"]), float(meta["height_ref"])
    except (json.JSONDecodeError, KeyError, TypeError, ValueError):
        raise WorkbenchError(f"{path}: {name} has an ep_meta without a readable target_xyz and height_ref") from None
    if len(target) != 3 or not np.isfinite([*target, height]).all():
        raise WorkbenchError(f"{path}: {name} has an ep_meta target_xyz {list(target)} and height_ref {height}; "
                             "validation needs three finite coordinates and a finite height")
    return (target[0], target[1], target[2]), height


def refuse_leaks(path: Path) -> None:
    """A demo in two of mask/train, mask/valid, mask/test (trained on, then selected or scored as unseen) inflates
    every rate silently: refused in one line naming it (`split_leaks`, which `verify` reports too)."""
    with open_dataset(path) as f:
        leaks = split_leaks(f)
    if leaks:
        raise WorkbenchError(f"{path}: {'; '.join(leaks)}; a demo must be in one split only, so nothing is trained")


def check_demos(path: Path, samples: list[Sample], cameras: tuple[str, ...] = DEFAULT_CAMERAS,
                depth: bool = False) -> None:
    """Every demo a run will read, checked once before the first batch: the task name, the goal vector (shape,
    dtype, finite, inside the URDF limits) and each input's dtype, channels and size against the header's
    resolution. Attributes, shapes and one vector per demo (and depth's first frame) only, never every frame;
    a bad demo is named in one line instead of being trained on or failing at the end of an epoch."""
    arm = load_arm()
    with open_dataset(path) as f:
        res = DatasetMeta.of(f).resolution
        size = (int(res[0]), int(res[1])) if res is not None and len(res) == 2 else None
        keys = [(image_key(c), False) for c in cameras] + ([(depth_key(c), True) for c in cameras] if depth else [])
        for s in samples:
            try:
                g = f["data"][s.demo]
                why = _task_fault(g) or _label_fault(g, arm) or next(
                    (w for k, d in keys if (w := _frames_fault(g, k, size, d))), None)
            except READ_ERRORS as exc:
                raise unreadable(path, s.demo, exc) from None
            if why:
                raise WorkbenchError(f"{path}: {s.demo} {why}; a damaged or foreign demo: not trained on "
                                     f"(run `workbench verify {path}`, or re-collect)")


def _task_fault(g: h5py.Group) -> str | None:
    task = _text(g.attrs["task_name"])
    return None if task in TASKS else (f"has task_name {task!r}, which no installed task is (registered: {', '.join(TASKS)}; "
                                       "install the package that provides it)")


def _label_fault(g: h5py.Group, arm) -> str | None:
    """What is wrong with a demo's goal_joints label, if anything: read whole (six numbers)."""
    ds = g["goal_joints"]
    n = len(arm.names)
    if not isinstance(ds, h5py.Dataset) or ds.shape != (n,):
        return f"has goal_joints of shape {getattr(ds, 'shape', None)}, not ({n},)"
    if not np.issubdtype(ds.dtype, np.floating):
        return f"has goal_joints of dtype {ds.dtype}, not floating point"
    q = ds[()].astype(np.float64)
    if not np.isfinite(q).all():
        return f"has a non-finite goal_joints label {q.tolist()} (the data, not the learning rate)"
    off = [i for i in range(n) if not arm.lower[i] - LABEL_TOL <= q[i] <= arm.upper[i] + LABEL_TOL]
    if off:
        i = off[0]
        return (f"has goal_joints {arm.names[i]} = {q[i]:.6g} rad, outside its URDF limits "
                f"[{arm.lower[i]:g}, {arm.upper[i]:g}]")
    return None


def _frames_fault(g: h5py.Group, key: str, size: tuple[int, int] | None, depth: bool) -> str | None:
    """What is wrong with one view's frames as stored (uint8 RGB, or float metres for depth, at the header's
    (W, H)), from their shape and dtype; depth's first frame, the one a model sees, must be finite."""
    if key not in g or not isinstance(g[key], h5py.Dataset):
        return f"lacks {key}"
    ds = g[key]
    channels, kind = (1, "floating point") if depth else (3, "uint8")
    if ds.ndim != 4 or ds.shape[0] < 1:
        return f"has {key} of shape {ds.shape}, not (frames, H, W, {channels})"
    if not (np.issubdtype(ds.dtype, np.floating) if depth else ds.dtype == np.uint8):
        return f"has {key} of dtype {ds.dtype}, not {kind}"
    if ds.shape[3] != channels:
        return f"has {key} with {ds.shape[3]} channel{'s' if ds.shape[3] != 1 else ''}, not {channels}"
    if size is not None and (ds.shape[2], ds.shape[1]) != size:
        return f"has {key} frames of {ds.shape[2]}x{ds.shape[1]}, not the header's resolution {size[0]}x{size[1]}"
    if depth and not np.isfinite(ds[0]).all():
        return f"has non-finite depth in the first frame of {key}"
    return None


def first_slots(samples: list[Sample], demos_per_task: int) -> list[Sample]:
    """The samples a dataset of `demos_per_task` per (task, scene) would have held: a demo depends only on its
    (seed, task, scene, slot), so the first N slots of a larger collection are the smaller collection."""
    return [s for s in samples if 0 <= s.slot < demos_per_task]


def slots_per_stratum(path: Path, scenes: str = "all") -> dict[tuple[str, str], int]:
    """(task, scene) -> how many slots the dataset holds."""
    out: dict[tuple[str, str], int] = {}
    for s in select_demos(path, ALL, scenes):
        out[(s.task, s.scene)] = max(out.get((s.task, s.scene), 0), s.slot + 1)
    return out


def resize_frame(frame: np.ndarray, size: tuple[int, int]) -> torch.Tensor:
    """(H, W, 3) uint8 -> (3, h, w) uint8 at `size` = (w, h), antialiased.

    An integer reduction (640x480 -> 160x120) is a box average, done by PIL in a fraction of the time
    of a float resample: it keeps the first, uncached epoch's loader well ahead of training."""
    h0, w0 = frame.shape[:2]
    k = w0 // size[0]
    if k > 1 and w0 == k * size[0] and h0 == k * size[1]:
        small = np.asarray(Image.fromarray(np.ascontiguousarray(frame)).reduce(k))
        return torch.from_numpy(small.copy()).permute(2, 0, 1).contiguous()
    x = torch.from_numpy(np.ascontiguousarray(frame)).permute(2, 0, 1).unsqueeze(0).float()
    if (x.shape[-1], x.shape[-2]) != tuple(size):
        x = F.interpolate(x, size=(size[1], size[0]), mode="bilinear", antialias=True, align_corners=False)
    return x.squeeze(0).round().clamp(0, 255).to(torch.uint8)


def normalise_pixels(img: torch.Tensor) -> torch.Tensor:
    """uint8 RGB -> ImageNet-normalised float (the backbones' input); joints have their own `Arm.normalize`."""
    return (img.float() / 255.0 - IMAGENET_MEAN) / IMAGENET_STD


def resize_depth(frame: np.ndarray, size: tuple[int, int]) -> torch.Tensor:
    """(H, W, 1) metres -> (1, h, w) float32 at `size` = (w, h) (area average), clipped to `DEPTH_MAX`."""
    x = torch.from_numpy(np.ascontiguousarray(frame, dtype=np.float32)).permute(2, 0, 1).unsqueeze(0)
    x = x.clamp(0, DEPTH_MAX)
    if (x.shape[-1], x.shape[-2]) != tuple(size):
        x = F.interpolate(x, size=(size[1], size[0]), mode="area")
    return x.squeeze(0)


def normalise_depth(d: torch.Tensor) -> torch.Tensor:
    return (d.float() - DEPTH_MEAN) / DEPTH_STD


def require_views(path: Path, cameras: tuple[str, ...], depth: bool) -> None:
    """Refuse, in one line, a model that needs a camera (or depth) the dataset did not record."""
    if tuple(cameras) == DEFAULT_CAMERAS and not depth:
        return                                   # every dataset records agentview's colour
    with open_dataset(path) as f:
        DatasetMeta.of(f).check_views(path, cameras, depth)


def assemble_input(img: torch.Tensor | tuple[torch.Tensor, torch.Tensor | None], views: int) -> torch.Tensor:
    """A model's input from resized frames: the paper's one RGB view (3, h, w) uint8 -> normalised (3, H, W); else
    every view's colour (V, 3, h, w) and depth (V, 1, h, w) or None -> (V, C, H, W), or (C, H, W) for one view."""
    if isinstance(img, torch.Tensor):                  # the paper's one RGB view
        return normalise_pixels(img)
    rgb, d = img
    x = normalise_pixels(rgb)
    if d is not None:
        x = torch.cat([x, normalise_depth(d)], dim=1)
    return x if views > 1 else x[0]


def frames_input(rgb: list[np.ndarray], depth: list[np.ndarray] | None, size: tuple[int, int]) -> torch.Tensor:
    """A model's input from raw camera frames (one per view, the model's cameras in order), as CMDataset makes it
    from a demo's first frames: what a policy does with an environment's observation."""
    if len(rgb) == 1 and depth is None:
        return assemble_input(resize_frame(rgb[0], size), 1)
    colour = torch.stack([resize_frame(f, size) for f in rgb])
    d = torch.stack([resize_depth(f, size) for f in depth]).half() if depth is not None else None
    return assemble_input((colour, d), len(rgb))


class OneFilePerProcess:
    """A dataset that reads one HDF5 file, opened once in each process that reads it (a loader worker opens its own:
    an h5py handle does not cross a fork)."""
    path: Path
    _file: h5py.File | None = None
    _pid: int | None = None

    def _h5(self) -> h5py.File:
        if self._file is None or self._pid != os.getpid():
            self._file = h5py.File(self.path, "r")
            self._pid = os.getpid()
        return self._file

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_file"], state["_pid"] = None, None      # each worker opens its own
        return state


class CMDataset(OneFilePerProcess, Dataset):
    """(image, normalised goal joints, task index) per demo; the HDF5 file is opened once per process."""

    def __init__(self, path: Path, samples: list[Sample], tasks: tuple[str, ...], input_size: tuple[int, int],
                 cache: bool = False, cameras: tuple[str, ...] = DEFAULT_CAMERAS, depth: bool = False):
        self.path = Path(path)
        self.samples = samples
        self.tasks = tasks
        self.input_size = input_size
        self.cameras = tuple(cameras)
        self.depth = depth
        self.paper_input = self.cameras == DEFAULT_CAMERAS and not depth     # (3, H, W), as the paper's
        self.arm = load_arm()
        self.cache: dict[int, torch.Tensor | tuple[torch.Tensor, torch.Tensor | None]] | None = {} if cache else None

    def __len__(self) -> int:
        return len(self.samples)

    def _read(self, demo: str, key: str, index: int | tuple) -> np.ndarray:
        """One dataset's values; a damaged chunk (h5py OSError) is named, demo and all, in one line."""
        try:
            return self._h5()["data"][demo][key][index]
        except READ_ERRORS as exc:
            raise unreadable(self.path, demo, exc) from None

    def image(self, i: int) -> torch.Tensor | tuple[torch.Tensor, torch.Tensor | None]:
        """The first frame as stored in the cache: uint8 (3, h, w) for the paper's input; else every view's
        colour (V, 3, h, w) uint8 and depth (V, 1, h, w) float16 metres or None."""
        if self.cache is not None and i in self.cache:
            return self.cache[i]
        demo = self.samples[i].demo
        img: torch.Tensor | tuple[torch.Tensor, torch.Tensor | None]
        if self.paper_input:
            img = resize_frame(self._read(demo, IMAGE_KEY, 0), self.input_size)
        else:
            rgb = torch.stack([resize_frame(self._read(demo, image_key(c), 0), self.input_size) for c in self.cameras])
            d = (torch.stack([resize_depth(self._read(demo, depth_key(c), 0), self.input_size) for c in self.cameras])
                 .half() if self.depth else None)
            img = (rgb, d)
        if self.cache is not None:
            self.cache[i] = img
        return img

    def inputs(self, i: int) -> torch.Tensor:
        """The model's input: normalised (3, H, W) for the paper's one RGB view, else (V, C, H, W)."""
        return assemble_input(self.image(i), len(self.cameras))

    def __getitem__(self, i: int) -> tuple[torch.Tensor, torch.Tensor, int]:
        s = self.samples[i]
        q = self._read(s.demo, "goal_joints", ()).astype(np.float64)
        joints = self.arm.normalize(q).astype(np.float32)
        return self.inputs(i), torch.from_numpy(joints), self.tasks.index(s.task)
