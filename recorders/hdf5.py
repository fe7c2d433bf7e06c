"""HDF5 episode files in robomimic's layout (README: Formats, fixed), written so that nothing is half-written.

Each demo is first written to its own small file and renamed into place when whole (a killed run loses
at most the demos in flight); `merge` then assembles the final file under a temporary name and renames
it, so the dataset path only ever holds a complete, readable file.

What survives a rename can still be damaged later (a copy cut short, a bad disk): the final file records how
many demos its job planned (`/data` attr `num_demos`; the names follow from the header's job) and every demo
its own `sha256`, so `check_dataset` can name what is missing or damaged instead of a reader meeting a KeyError.
What a file's header says (and its demos' names and order) is meta.py's; opening a file and its masks, reading.py's.
"""
from __future__ import annotations

import hashlib
import json
import os
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Iterator

import h5py
import numpy as np

from workbench.atomic import atomic_path
from workbench.cameras import DEFAULT_CAMERAS, frame_keys, image_key, recorded_views
from workbench.errors import WorkbenchError
from workbench.recorders.labels import label_problem, place_problem
from workbench.recorders.meta import CHECKSUM_ATTR, LABELS_ATTR, PLANNED_ATTR, DatasetMeta, demo_index, demo_order, labels_digest
from workbench.recorders.reading import READ_ERRORS, mask_names, open_dataset, reason

SCHEMA_VERSION = 1
IMAGE_KEY = image_key(DEFAULT_CAMERAS[0])         # the paper's camera: every reader's input
# gzip level 1: ~2 ms a 640x480 frame against ~6 ms at level 4, for ~11 KiB instead of ~7 KiB a frame;
# rendering (~60 ms a frame) is the cost of collection, so the cheaper level keeps it render-bound.
IMAGE_COMPRESSION = {"compression": "gzip", "compression_opts": 1}
SPLITS = ("train", "valid", "test")
ALL = "all"                              # the split that is a whole file: a held-out test set
READ_SPLITS = (*SPLITS, ALL)             # what a reader selects: a mask, or the whole file
PER_FRAME = (IMAGE_KEY, "obs/joint_pos", "obs/tcp_pos", "obs/tcp_quat", "actions", "states", "rewards", "dones")
DEMO_ATTRS = ("num_samples", "task", "task_name", "scene", "ep_meta")
HASH_FRAMES = 16                         # frames read at a time when hashing: bounded memory at 640x480
MAX_NAMED = 8                            # demos named in a one-line report before "and N more"


def demo_arrays(ep) -> dict[str, np.ndarray]:
    """One episode's datasets by path in the demo group, in the order they are written (every camera's frames
    first, agentview's image leading)."""
    arrays = {key: np.stack(frames) for key, frames in ep.frames.items()}
    t = arrays[IMAGE_KEY].shape[0]
    rewards = np.zeros(t, dtype=np.float32)
    rewards[-1] = 1.0
    dones = np.zeros(t, dtype=np.int64)
    dones[-1] = 1
    arrays |= {"obs/joint_pos": np.stack(ep.joint_pos).astype(np.float32),
               "obs/tcp_pos": np.stack(ep.tcp_pos).astype(np.float32),
               "obs/tcp_quat": np.stack(ep.tcp_quat).astype(np.float32),
               "actions": np.stack(ep.actions).astype(np.float32), "states": np.stack(ep.states).astype(np.float64),
               "rewards": rewards, "dones": dones, "goal_joints": np.asarray(ep.goal_joints, dtype=np.float32)}
    return arrays


def write_demo(group: h5py.Group, ep, attrs: dict, compression: dict) -> None:
    """Write one episode's datasets and attributes into `group` (`data/demo_<i>`), with its checksum."""
    arrays = demo_arrays(ep)
    for key, a in arrays.items():
        if key in ep.frames:
            group.create_dataset(key, data=a, chunks=(1, *a.shape[1:]), **compression)
        else:
            group.create_dataset(key, data=a)
    group.attrs["num_samples"] = arrays[IMAGE_KEY].shape[0]
    for k, v in attrs.items():
        group.attrs[k] = json.dumps(v) if isinstance(v, (dict, list)) else v
    group.attrs[CHECKSUM_ATTR] = digest((k, a.dtype, a.shape, [a]) for k, a in arrays.items())
    group.attrs[LABELS_ATTR] = labels_digest(group.attrs)


@contextmanager
def _part_file(path: Path, header: dict) -> Iterator[h5py.Group]:
    """A part's /data group, under a temporary name renamed into place only when the file closed whole."""
    with atomic_path(path, fsync=False) as tmp, h5py.File(tmp, "w") as f:
        data = f.create_group("data")
        for k, v in header.items():
            data.attrs[k] = v
        yield data


def write_part(path: Path, name: str, ep, attrs: dict, header: dict, compression: dict | None = None) -> None:
    """One demo as a complete file of its own, renamed into place only when closed."""
    with _part_file(path, header) as data:
        write_demo(data.create_group(name), ep, attrs, compression or IMAGE_COMPRESSION)


def copy_part(path: Path, demo: h5py.Group, header: dict) -> None:
    """A demo of another file (a damaged dataset's good one) as a part file, stored as it is."""
    with _part_file(path, header) as data:
        demo.file.copy(demo, data, name=demo.name.rsplit("/", 1)[-1])


def merge(sources: list[Path], out: Path, masks: dict[str, list[str]], header: dict, planned: list[str]) -> int:
    """Copy every demo of `sources` (in demo order) into a new file at `out`, with masks; atomic. Refuses unless
    the sources hold exactly the `planned` demos; records their count and keeps (or adds) each one's checksum."""
    names: list[tuple[int, str, Path]] = []
    for src in sources:
        with open_dataset(src) as f:
            names += [(demo_index(n), n, src) for n in f["data"]]
    names.sort()
    dup = [n for (i, n, _), (j, _, _) in zip(names, names[1:]) if i == j]
    if dup:
        raise WorkbenchError(f"demo {dup[0]} appears in more than one source")
    _require_planned([n for _, n, _ in names], planned)
    with atomic_path(out, fsync=False) as tmp, h5py.File(tmp, "w") as dst:    # a failed assembly leaves nothing
        data = dst.create_group("data")
        for k, v in header.items():
            data.attrs[k] = v
        _copy_demos(names, data)
        data.attrs["total"] = int(sum(int(data[n].attrs["num_samples"]) for _, n, _ in names))
        data.attrs[PLANNED_ATTR] = len(planned)
        present = {n for _, n, _ in names}
        for key, demos in masks.items():
            kept = [d for d in demos if d in present]
            dst.create_dataset(f"mask/{key}", data=np.array(kept, dtype="S"))
    return len(names)


def _require_planned(names: list[str], planned: list[str]) -> None:
    """The final file must hold the whole plan: a missing part is an error here, not a KeyError in a reader."""
    missing, extra = sorted(set(planned) - set(names), key=demo_order), sorted(set(names) - set(planned), key=demo_order)
    if missing:
        raise WorkbenchError(f"{len(missing)} planned demos missing (e.g. {missing[0]}); nothing was assembled")
    if extra:
        raise WorkbenchError(f"{extra[0]} is not in the job's plan; nothing was assembled")


def _copy_demos(names: list[tuple[int, str, Path]], data: h5py.Group) -> None:
    """Copy the demo groups as stored; a demo from before checksums (an old part or shard) gets its checksum now."""
    open_files: dict[Path, h5py.File] = {}
    try:
        for _, name, src in names:
            if src not in open_files:
                open_files[src] = h5py.File(src, "r")
            try:
                open_files[src].copy(open_files[src]["data"][name], data, name=name)
                if CHECKSUM_ATTR not in data[name].attrs:
                    data[name].attrs[CHECKSUM_ATTR] = stored_digest(data[name])
            except READ_ERRORS as exc:
                raise WorkbenchError(f"{src}: {name} is unreadable ({reason(exc)}); run `workbench verify {src}`") from None
    finally:
        for f in open_files.values():
            f.close()


def split_leaks(f: h5py.File) -> list[str]:
    """Demos named by two of mask/train, mask/valid and mask/test: a model selected or scored on demos it was
    trained (or selected) on would report a rate as if they were unseen. One line per pair of splits sharing
    demos (naming the first few), [] when the splits are disjoint; for `verify` and the training loader alike."""
    try:
        splits = {k: set(mask_names(f, k)) for k in SPLITS}
    except READ_ERRORS as exc:
        return [f"masks unreadable ({reason(exc)})"]
    out = []
    for i, a in enumerate(SPLITS):
        for b in SPLITS[i + 1:]:
            shared = sorted(splits[a] & splits[b], key=demo_order)
            if shared:
                out.append(f"split leak: mask/{a} and mask/{b} share {_some(shared)}")
    return out


def _some(names: list[str], shown: int = 3) -> str:
    """`demo_3`, or `2 demos (demo_1, demo_4)`, or `5 demos (demo_1, demo_2, demo_3 and 2 more)`."""
    if len(names) == 1:
        return names[0]
    more = f" and {len(names) - shown} more" if len(names) > shown else ""
    return f"{len(names)} demos ({', '.join(names[:shown])}{more})"


# --- integrity: what a file must hold, and whether it does ------------------------------------------
def digest(arrays: Iterable[tuple[str, np.dtype, tuple, Iterable[np.ndarray]]]) -> str:
    """sha256 over each dataset's path, dtype, shape and C-order bytes, in path order: the same content gives
    the same digest however it is chunked, compressed or read (whole when written, in blocks when checked)."""
    h = hashlib.sha256()
    for key, dtype, shape, blocks in sorted(arrays, key=lambda a: a[0]):
        h.update(f"{key}\0{np.dtype(dtype).str}\0{tuple(int(n) for n in shape)}\0".encode())
        for block in blocks:
            h.update(np.ascontiguousarray(block).reshape(-1).view(np.uint8).data)     # the bytes, not a copy
    return h.hexdigest()


def _blocks(ds: h5py.Dataset) -> Iterator[np.ndarray]:
    if ds.ndim == 0:
        yield ds[()]
        return
    for i in range(0, ds.shape[0], HASH_FRAMES):
        yield ds[i:i + HASH_FRAMES]


def stored_digest(group: h5py.Group) -> str:
    """The checksum of a demo as stored: every dataset under the group read back (and so inflated)."""
    found: dict[str, h5py.Dataset] = {}
    group.visititems(lambda k, obj: found.__setitem__(k, obj) if isinstance(obj, h5py.Dataset) else None)
    return digest((k, ds.dtype, ds.shape, _blocks(ds)) for k, ds in found.items())


@dataclass
class Integrity:
    """What a check of one file found; `ok` when every planned demo is present and whole."""
    planned: int
    head: dict
    checksums: bool                  # every demo's data were read back and hashed
    legacy: bool                     # made before checksums existed: structure only
    frames: int = 0
    unlabelled: int = 0              # demos whose labels no digest covers (written before label checksums)
    bad: dict[str, str] = field(default_factory=dict)        # demo -> "missing", "unreadable (...)", ...
    problems: list[str] = field(default_factory=list)        # file-level: masks, totals, demos off the plan

    @property
    def ok(self) -> bool:
        return not (self.bad or self.problems)

    def line(self, path: str | os.PathLike) -> str:
        """The one line a user reads: a summary when whole, else which demos are damaged or missing."""
        if self.ok:
            how = ("checksums match" if self.checksums else
                   "made before checksums existed, structure checked only" if self.legacy else "structure checked")
            if self.unlabelled:
                how += (f"; the labels of {self.unlabelled} demos are not covered (written before label checksums: "
                        "a weaker check)")
            return f"{path}: OK, {self.planned} demos, {self.frames} frames; {how}"
        items = [f"{d} {why}" for d, why in sorted(self.bad.items(), key=lambda kv: demo_order(kv[0]))] + self.problems
        named = "; ".join(items[:MAX_NAMED]) + (f"; and {len(items) - MAX_NAMED} more" if len(items) > MAX_NAMED else "")
        count = f"{len(self.bad)} of {self.planned} demos missing or damaged: " if self.bad else ""
        return f"{path}: damaged: {count}{named}"


def check_dataset(f: h5py.File, checksums: bool = True) -> Integrity:
    """Every planned demo present with its datasets and attributes, lengths agreeing with `num_samples`, masks
    naming only present demos and no demo in two splits; with `checksums`, every demo's data read back and hashed.
    A file counts as made before checksums (structure only) when neither its `num_demos` nor any demo's digest is
    there: one deleted attribute must not turn every checksum off. Reads, never writes."""
    try:
        meta = DatasetMeta.of(f)
        head = meta.head
        data = f["data"]
        present = set(data)
        planned = meta.planned
        views = frame_keys(*recorded_views(meta.env_kwargs))          # settings that do not parse: a damaged header
        recorded = int(data.attrs[PLANNED_ATTR]) if PLANNED_ATTR in data.attrs else None
        legacy = recorded is None and not any(has_digest(data, n) for n in present)
        total = int(data.attrs["total"]) if "total" in data.attrs else None
    except READ_ERRORS as exc:
        raise WorkbenchError(f"{f.filename}: damaged: its header or demo index is unreadable ({reason(exc)})") from None
    expected = sorted(present if planned is None else planned, key=demo_order)
    rep = Integrity(len(expected), head, checksums=checksums and not legacy, legacy=legacy)
    try:
        places = meta.planned_slots()
    except (KeyError, TypeError, ValueError):
        places = {}
    for name in expected:
        why, frames = _demo_problem(data, name, views, rep.checksums) if name in present else ("missing", 0)
        why = why or (place_problem(data[name].attrs, places[name]) if name in places and name in present else None)
        rep.unlabelled += name in present and not why and not _has(data, name, LABELS_ATTR)
        rep.frames += frames
        if why:
            rep.bad[name] = why
    rep.problems += [f"{n} is not in the job's plan" for n in sorted(present - set(expected), key=demo_order)]
    rep.problems += _mask_problems(f, present | set(rep.bad))
    rep.problems += [p for p in split_leaks(f) if p not in rep.problems]      # an unreadable mask is said once
    if recorded is not None and recorded != len(expected):
        rep.problems.append(f"num_demos {recorded} but the job plans {len(expected)}")
    if not rep.bad and total is not None and total != rep.frames:
        rep.problems.append(f"total {total} but the demos hold {rep.frames} frames")
    return rep


def has_digest(data: h5py.Group, name: str) -> bool:
    """Whether demo `name` carries its checksum; a demo whose header does not read counts as not (it is named
    as unreadable by its own check)."""
    return _has(data, name, CHECKSUM_ATTR)


def _has(data: h5py.Group, name: str, attr: str) -> bool:
    try:
        return attr in data[name].attrs
    except READ_ERRORS:
        return False


def _demo_problem(data: h5py.Group, name: str, views: tuple[str, ...], checksums: bool) -> tuple[str | None, int]:
    """(what is wrong with one demo or None, its frames): structure first, then its checksum if asked."""
    try:
        g = data[name]
        per_frame = tuple(dict.fromkeys(views + PER_FRAME))
        lacking = [k for k in (*per_frame, "goal_joints") if k not in g] + [a for a in DEMO_ATTRS if a not in g.attrs]
        if lacking:
            return f"lacks {', '.join(lacking)}", 0
        n = int(g.attrs["num_samples"])
        wrong = [k for k in per_frame if g[k].shape[:1] != (n,)]
        if wrong:
            return f"{wrong[0]} does not hold num_samples = {n} frames", 0
        if (labels := label_problem(g.attrs)) is not None:      # attributes only: checked without --checksums too
            return labels, n
        if checksums:
            want = g.attrs.get(CHECKSUM_ATTR)
            if want is None:
                return "has no checksum", n
            if stored_digest(g) != (want.decode() if isinstance(want, bytes) else str(want)):
                return "fails its checksum", n
        return None, n
    except READ_ERRORS as exc:
        return f"unreadable ({reason(exc)})", 0


def _mask_problems(f: h5py.File, known: set[str]) -> list[str]:
    """Masks may name only demos the file holds (a demo reported missing is not named twice)."""
    out = []
    try:
        keys = sorted(f["mask"]) if "mask" in f else []
        for key in keys:
            stray = [n for n in mask_names(f, key) if n not in known]
            if stray:
                out.append(f"mask/{key} names {stray[0]}, which the file lacks")
    except READ_ERRORS as exc:
        out.append(f"masks unreadable ({reason(exc)})")
    return out


def verify_dataset(path: str | os.PathLike, checksums: bool = True) -> Integrity:
    """Open and check one file (`workbench verify`, and `collect` before it says "complete already")."""
    with open_dataset(path) as f:
        return check_dataset(f, checksums)


def require_structure(f: h5py.File, path: str | os.PathLike) -> None:
    """Readers' guard (info, show): a missing or damaged demo is named in one line, before any KeyError."""
    rep = check_dataset(f, checksums=False)
    if not rep.ok:
        raise WorkbenchError(f"{rep.line(path)}; run `workbench verify {path}`")
