"""HDF5 episode files in robomimic's layout (README: Formats, fixed), written so that nothing is half-written.

Each demo is first written to its own small file and renamed into place when whole (a killed run loses
at most the demos in flight); `merge` then assembles the final file under a temporary name and renames
it, so the dataset path only ever holds a complete, readable file.
"""
from __future__ import annotations

import json
import os
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import h5py
import numpy as np

from workbench.errors import WorkbenchError

SCHEMA_VERSION = 1
IMAGE_KEY = "obs/agentview_image"
DEPTH_KEY = "obs/agentview_depth"
# gzip level 1: ~2 ms a 640x480 frame against ~6 ms at level 4, for ~11 KiB instead of ~7 KiB a frame;
# rendering (~60 ms a frame) is the cost of collection, so the cheaper level keeps it render-bound.
IMAGE_COMPRESSION = {"compression": "gzip", "compression_opts": 1}
SPLITS = ("train", "valid", "test")


@contextmanager
def open_dataset(path: str | os.PathLike, mode: str = "r") -> Iterator[h5py.File]:
    """Open an HDF5 file, turning h5py's low-level errors into one clear line."""
    path = Path(path)
    if mode == "r" and not path.exists():
        raise WorkbenchError(f"{path}: no such file")
    try:
        f = h5py.File(path, mode)
    except OSError as exc:
        raise WorkbenchError(f"{path}: corrupt or not an HDF5 file ({exc.__class__.__name__})") from None
    try:
        yield f
    finally:
        f.close()


DEMO_PREFIX = "demo_"


def demo_name(index: int) -> str:
    """robomimic's demo naming: `demo_<i>`, i the demo's global index in the job's plan."""
    return f"{DEMO_PREFIX}{index}"


def demo_index(name: str) -> int:
    """The inverse of `demo_name`; ValueError for a name that is not one."""
    if not name.startswith(DEMO_PREFIX) or not name[len(DEMO_PREFIX):].isdigit():
        raise ValueError(f"not a demo name: {name!r}")
    return int(name[len(DEMO_PREFIX):])


def write_demo(group: h5py.Group, ep, attrs: dict, compression: dict) -> None:
    """Write one episode's datasets and attributes into `group` (`data/demo_<i>`)."""
    images = np.stack(ep.images)
    t, h, w, _ = images.shape
    group.create_dataset(IMAGE_KEY, data=images, chunks=(1, h, w, 3), **compression)
    if ep.depths:
        depth = np.stack(ep.depths)
        group.create_dataset(DEPTH_KEY, data=depth, chunks=(1, h, w, 1), **compression)
    group.create_dataset("obs/joint_pos", data=np.stack(ep.joint_pos).astype(np.float32))
    group.create_dataset("obs/tcp_pos", data=np.stack(ep.tcp_pos).astype(np.float32))
    group.create_dataset("obs/tcp_quat", data=np.stack(ep.tcp_quat).astype(np.float32))
    group.create_dataset("actions", data=np.stack(ep.actions).astype(np.float32))
    group.create_dataset("states", data=np.stack(ep.states).astype(np.float64))
    rewards = np.zeros(t, dtype=np.float32)
    rewards[-1] = 1.0
    dones = np.zeros(t, dtype=np.int64)
    dones[-1] = 1
    group.create_dataset("rewards", data=rewards)
    group.create_dataset("dones", data=dones)
    group.create_dataset("goal_joints", data=np.asarray(ep.goal_joints, dtype=np.float32))
    group.attrs["num_samples"] = t
    for k, v in attrs.items():
        group.attrs[k] = json.dumps(v) if isinstance(v, (dict, list)) else v


def write_part(path: Path, name: str, ep, attrs: dict, header: dict, compression: dict | None = None) -> None:
    """One demo as a complete file of its own, renamed into place only when closed."""
    tmp = path.with_name(path.name + ".tmp")
    with h5py.File(tmp, "w") as f:
        data = f.create_group("data")
        for k, v in header.items():
            data.attrs[k] = v
        write_demo(data.create_group(name), ep, attrs, compression or IMAGE_COMPRESSION)
    os.replace(tmp, path)


def read_header(f: h5py.File) -> dict:
    """The file-level attributes that must agree between parts, shards and resumed runs."""
    if "data" not in f:
        raise WorkbenchError(f"{f.filename}: not a workbench dataset (no /data group)")
    a = f["data"].attrs
    return {k: (a[k].decode() if isinstance(a[k], bytes) else a[k]) for k in a if k != "total"}


def merge(sources: list[Path], out: Path, masks: dict[str, list[str]], header: dict) -> int:
    """Copy every demo of `sources` (in demo order) into a new file at `out`, with masks; atomic."""
    tmp = out.with_name(out.name + ".tmp")
    names: list[tuple[int, str, Path]] = []
    for src in sources:
        with open_dataset(src) as f:
            names += [(demo_index(n), n, src) for n in f["data"]]
    names.sort()
    dup = [n for (i, n, _), (j, _, _) in zip(names, names[1:]) if i == j]
    if dup:
        raise WorkbenchError(f"demo {dup[0]} appears in more than one source")
    with h5py.File(tmp, "w") as dst:
        data = dst.create_group("data")
        for k, v in header.items():
            data.attrs[k] = v
        open_files: dict[Path, h5py.File] = {}
        try:
            for _, name, src in names:
                if src not in open_files:
                    open_files[src] = h5py.File(src, "r")
                open_files[src].copy(open_files[src]["data"][name], data, name=name)
        finally:
            for f in open_files.values():
                f.close()
        data.attrs["total"] = int(sum(int(data[n].attrs["num_samples"]) for _, n, _ in names))
        present = {n for _, n, _ in names}
        for key, demos in masks.items():
            kept = [d for d in demos if d in present]
            dst.create_dataset(f"mask/{key}", data=np.array(kept, dtype="S"))
    os.replace(tmp, out)
    return len(names)


def mask_names(f: h5py.File, key: str) -> list[str]:
    if f"mask/{key}" not in f:
        return []
    return [n.decode() for n in f[f"mask/{key}"][()]]
