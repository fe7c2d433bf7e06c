"""The MSRnet data loader: first frame, goal joints and task of each demo, read lazily from HDF5.

Each worker process opens the file once; images are resized to the profile's input and normalised
as ImageNet backbones expect; colours are kept (no augmentation that would change which cup it is).
A multi-view model gets every camera's first frame, (V, C, H, W); with depth, C = 4 (RGB, then depth).
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
import torch
import torch.nn.functional as F
from PIL import Image
from torch.utils.data import Dataset

from workbench.arm import load_arm
from workbench.cameras import DEFAULT_CAMERAS, depth_key, image_key
from workbench.errors import WorkbenchError
from workbench.recorders.hdf5 import IMAGE_KEY, READ_ERRORS, check_views, demo_index, mask_names, open_dataset, read_header, unreadable

IMAGENET_MEAN = torch.tensor([0.485, 0.456, 0.406]).view(3, 1, 1)
IMAGENET_STD = torch.tensor([0.229, 0.224, 0.225]).view(3, 1, 1)
REQUIRED = (IMAGE_KEY, "goal_joints")
# depth (metres) to the scale of the normalised colours: the table lies 0.4-1.1 m from every camera
DEPTH_MEAN, DEPTH_STD, DEPTH_MAX = 0.75, 0.25, 2.0
ALL = "all"                      # the split that is a whole file: a held-out test set
SPLITS = ("train", "valid", "test", ALL)


@dataclass(frozen=True)
class Sample:
    demo: str
    task: str
    scene: str
    target_xyz: tuple[float, float, float]
    height_ref: float
    slot: int = -1               # the demo's slot within its (task, scene): the first N slots are a smaller dataset


def _demo_order(name: str) -> tuple:
    """demo_2 before demo_10; a name that is not a demo's after every demo."""
    try:
        return (0, demo_index(name), "")
    except ValueError:
        return (1, 0, name)


def select_demos(path: Path, split: str, scenes: str = "all", task: str | None = None) -> list[Sample]:
    """Demos of one split (mask/train|valid|test, or "all": a held-out test file used whole), optionally one
    scene type and one task."""
    with open_dataset(path) as f:
        present = _demo_names(f, path)
        if split == ALL:
            names = sorted(present, key=_demo_order)
        elif "mask" not in f or f"mask/{split}" not in f:
            raise WorkbenchError(f"{path}: has no mask/{split} split")
        else:
            names = _mask(f, path, split)
        if scenes != "all":
            names = [n for n in names if n in set(_mask(f, path, scenes))]
        absent = [n for n in names if n not in present]
        if absent:
            more = f" and {len(absent) - 1} more" if len(absent) > 1 else ""
            raise WorkbenchError(f"{path}: mask/{split} names {absent[0]}{more}, which the file lacks (damaged or "
                                 f"incomplete); run `workbench verify {path}`")
        out = []
        for n in names:
            try:
                sample = _sample(f["data"][n], n, path, task)
            except READ_ERRORS as exc:
                raise unreadable(path, n, exc) from None
            if sample is not None:
                out.append(sample)
    return out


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


def _sample(g: h5py.Group, name: str, path: Path, task: str | None) -> Sample | None:
    """One demo's sample, or None when it is another task's."""
    missing = [k for k in REQUIRED if k not in g] + [a for a in ("task_name", "scene", "ep_meta") if a not in g.attrs]
    if missing:
        raise WorkbenchError(f"{path}: {name} lacks {', '.join(missing)}; not a workbench CM dataset")
    if task is not None and g.attrs["task_name"] != task:
        return None
    meta = json.loads(g.attrs["ep_meta"])
    return Sample(name, str(g.attrs["task_name"]), str(g.attrs["scene"]), tuple(meta["target_xyz"]),
                  float(meta["height_ref"]), int(g.attrs.get("slot", -1)))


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
        check_views(read_header(f), path, cameras, depth)


class CMDataset(Dataset):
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
        self.cache: dict[int, torch.Tensor] | None = {} if cache else None
        self._file: h5py.File | None = None
        self._pid: int | None = None

    def __len__(self) -> int:
        return len(self.samples)

    def _h5(self) -> h5py.File:
        if self._file is None or self._pid != os.getpid():
            self._file = h5py.File(self.path, "r")
            self._pid = os.getpid()
        return self._file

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
        img = self.image(i)
        if self.paper_input:
            return normalise_pixels(img)
        rgb, d = img
        x = normalise_pixels(rgb)
        if d is not None:
            x = torch.cat([x, normalise_depth(d)], dim=1)
        return x if len(self.cameras) > 1 else x[0]

    def __getitem__(self, i: int) -> tuple[torch.Tensor, torch.Tensor, int]:
        s = self.samples[i]
        q = self._read(s.demo, "goal_joints", ()).astype(np.float64)
        joints = self.arm.normalize(q).astype(np.float32)
        return self.inputs(i), torch.from_numpy(joints), self.tasks.index(s.task)

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_file"], state["_pid"] = None, None      # each worker opens its own
        return state
