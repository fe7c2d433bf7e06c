"""What a dataset file says about itself (README: Formats): how, by which job and with which views it was collected
(its header), its demos' names and their order, and its fingerprint.

The one place a header is parsed: `collect` (resuming, repairing, merging), `verify`, `info`, `show`, training and
evaluation ask a `DatasetMeta` instead of reading `env_args` themselves.
"""
from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import h5py
import numpy as np

from workbench.cameras import DEFAULT_CAMERAS, recorded_views
from workbench.errors import WorkbenchError, first_line
from workbench.recorders.reading import READ_ERRORS, mask_names, open_dataset, reason, unreadable

DEMO_PREFIX = "demo_"
CHECKSUM_ATTR = "sha256"                 # per demo: over its datasets' paths, dtypes, shapes and bytes
LABELS_ATTR = "labels_sha256"            # per demo: over its other attributes (ep_meta, task_name, scene, seed, ...)
PLANNED_ATTR = "num_demos"               # in /data: how many demos the job's plan puts in this file
FILE_ATTRS = ("total", PLANNED_ATTR)     # written at assembly: not part of the header runs and shards compare


def demo_name(index: int) -> str:
    """robomimic's demo naming: `demo_<i>`, i the demo's global index in the job's plan."""
    return f"{DEMO_PREFIX}{index}"


def demo_index(name: str) -> int:
    """The inverse of `demo_name`; ValueError for a name that is not one."""
    if not name.startswith(DEMO_PREFIX) or not name[len(DEMO_PREFIX):].isdigit():
        raise ValueError(f"not a demo name: {name!r}")
    return int(name[len(DEMO_PREFIX):])


def demo_order(name: str) -> tuple[int, int, str]:
    """The one sort key for demo names: demo_2 before demo_10 (by index, not as text); a name that is not a demo's
    after every demo, so a stray group is listed, not a ValueError."""
    try:
        return (0, demo_index(name), "")
    except ValueError:
        return (1, 0, name)


def read_header(f: h5py.File) -> dict:
    """The file-level attributes that must agree between parts, shards and resumed runs."""
    try:
        if "data" not in f:
            raise WorkbenchError(f"{f.filename}: not a workbench dataset (no /data group)")
        a = f["data"].attrs
        head = {k: (a[k].decode() if isinstance(a[k], bytes) else a[k]) for k in a if k not in FILE_ATTRS}
    except READ_ERRORS as exc:
        raise WorkbenchError(f"{f.filename}: damaged: its header is unreadable ({reason(exc)})") from None
    try:
        DatasetMeta(head).env_kwargs            # settings of the wrong type: a damaged header for every reader
    except ValueError as exc:
        raise WorkbenchError(f"{f.filename}: damaged: {first_line(exc)}") from None
    return head


@dataclass(frozen=True)
class DatasetMeta:
    """One file's header, parsed where it is asked: `DatasetMeta.of(f)` from an open file, `DatasetMeta.read(path)`
    from a path, `DatasetMeta(head)` from a header `collect` is about to write. Read with `fingerprints`, it also
    knows the file's fingerprint (the identity of its data, which checkpoints and studies record) in its current
    form and in the form runs recorded before it covered the demos' digests."""
    head: dict
    fingerprint: str = ""                # "" unless read with fingerprints
    previous_fingerprint: str = ""       # header and masks only; "" where that form cannot be read

    @classmethod
    def of(cls, f: h5py.File, fingerprints: bool = False, path: str | os.PathLike | None = None) -> DatasetMeta:
        """The header of an open file (`path`, as the user named it, for messages; else the file's own name)."""
        head = read_header(f)
        if not fingerprints:
            return cls(head)
        return cls(head, _fingerprint(f, head, path or f.filename), _previous_fingerprint(f, head))

    @classmethod
    def read(cls, path: str | os.PathLike, fingerprints: bool = False) -> DatasetMeta:
        with open_dataset(path) as f:
            return cls.of(f, fingerprints, path)

    # --- how it was collected ------------------------------------------------------------------------------
    @property
    def env_kwargs(self) -> dict:
        """The collection's settings (cameras, resolution, record_hz, depth, ...); {} for a header without them (a
        file no `collect` made). env_args that are not JSON raise ValueError: `verify` calls such a header damaged
        rather than read it as the defaults."""
        raw = self.head.get("env_args", "{}")
        if not isinstance(raw, str):
            raise ValueError(f"its header's env_args is not JSON text: a {type(raw).__name__}")
        loaded = json.loads(raw)
        if not isinstance(loaded, dict) or not isinstance(loaded.get("env_kwargs", {}), dict):
            raise ValueError("its header's env_args is not a JSON object with env_kwargs")
        return loaded.get("env_kwargs", {})

    @property
    def _recorded(self) -> dict:
        """The settings as a reader that only asks what was recorded takes them: {} also where they do not parse."""
        raw = self.head.get("env_args")
        try:
            return json.loads(raw)["env_kwargs"] if isinstance(raw, str) else {}
        except (json.JSONDecodeError, KeyError, TypeError):
            return {}

    @property
    def cameras(self) -> tuple[str, ...]:
        """The views every frame was rendered from, agentview first (a file from before --cameras: agentview)."""
        return recorded_views(self._recorded)[0]

    @property
    def depth(self) -> bool:
        return recorded_views(self._recorded)[1]

    @property
    def resolution(self) -> list[int] | None:
        """The (W, H) the frames were recorded at; None for a header that does not say."""
        res = self._recorded.get("resolution")
        return list(res) if isinstance(res, list) else None

    @property
    def renderer(self) -> str:
        """'tiny' or 'egl': what drew the frames (render.py; a file from before the choice: TinyRenderer)."""
        from workbench.render import of_header

        return of_header(self._recorded)

    @property
    def record_hz(self) -> float:
        """Frames a second; KeyError for a header that does not say (every `collect` file does)."""
        return self.env_kwargs["record_hz"]

    # --- the job that made it --------------------------------------------------------------------------------
    @property
    def job(self) -> dict:
        """The `collect` job (tasks, counts, seed); KeyError for a file no job made."""
        return json.loads(self.head["job"])

    @property
    def shard(self) -> list[int] | None:
        """[K, N] of a `--shard K/N` file, None for a whole collection."""
        return json.loads(self.head.get("shard", "null"))

    @property
    def schema_version(self) -> int:
        return int(self.head.get("schema_version", 0))

    @property
    def workbench_version(self) -> str | None:
        return self.head.get("workbench_version")

    @property
    def seed(self) -> int | None:
        """The --seed the dataset was collected with (its job's); None for a file without one."""
        try:
            seed = self.job["seed"]
        except (KeyError, TypeError, json.JSONDecodeError):
            return None
        return int(seed) if isinstance(seed, int) else None

    @property
    def planned(self) -> list[str] | None:
        """The demos the file must hold, from its header alone: the job's plan (`collect.plan_slots`: every task
        times every scene count, indexed from 0), only its shard's; None for a file without a job."""
        if "job" not in self.head:
            return None
        job = self.job
        total = len(job["tasks"]) * sum(int(n) for _, n in job["counts"])
        shard = self.shard
        return [demo_name(i) for i in range(total) if not shard or i % int(shard[1]) == int(shard[0])]

    def planned_slots(self) -> dict[str, tuple[str, str, int]]:
        """demo name -> (task, scene, slot) as the job's plan places them (`collect.plan_slots`' order); {} for a
        file without a job."""
        if "job" not in self.head:
            return {}
        out, k = {}, 0
        for task in self.job["tasks"]:
            for scene, n in self.job["counts"]:
                for i in range(int(n)):
                    out[demo_name(k)] = (str(task), str(scene), i)
                    k += 1
        return out

    def check_views(self, path: str | os.PathLike, cameras: tuple[str, ...], depth: bool,
                    who: str = "the model sees") -> None:
        """Refuse, in one line, a reader (a model, `show`) that needs a camera or depth the file did not record."""
        have, have_depth = self.cameras, self.depth
        lacking = [c for c in cameras if c not in have]
        wanted = ",".join(dict.fromkeys(DEFAULT_CAMERAS + tuple(cameras)))        # a --cameras list starts with agentview
        if lacking:
            raise WorkbenchError(f"{path}: records the cameras {','.join(have)}, not {','.join(lacking)} that {who} "
                                 f"(collect with --cameras {wanted})")
        if depth and not have_depth:
            raise WorkbenchError(f"{path}: records no depth, which {who} (collect with --depth)")

    # --- its fingerprint ---------------------------------------------------------------------------------------
    def fingerprint_matches(self, recorded: str | None) -> bool:
        """Whether a fingerprint a checkpoint recorded names these data, in either form: a run made before the
        fingerprint covered the demos' digests still resumes (as before, it cannot tell relabelled data)."""
        if not self.fingerprint:
            raise ValueError("a DatasetMeta read without fingerprints: DatasetMeta.read(path, fingerprints=True)")
        return bool(recorded) and recorded in (self.fingerprint, self.previous_fingerprint)


def _plain(v: Any) -> Any:
    if isinstance(v, bytes):
        return v.decode(errors="replace")
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    return v


def labels_digest(attrs: Mapping[str, Any]) -> str:
    """sha256 over every attribute but the two digests, as canonical JSON (types kept: 3 and "3" differ)."""
    plain = {k: _plain(v) for k, v in attrs.items() if k not in (CHECKSUM_ATTR, LABELS_ATTR)}
    text = json.dumps({k: [type(v).__name__, v] for k, v in sorted(plain.items())}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def demo_identity(group: h5py.Group) -> str:
    """What identifies a demo's content without reading its data: its stored digest, or for a demo from before
    checksums a hash of its attributes (seed, slot, task, scene, ...) and its datasets' paths, dtypes and shapes.
    For fingerprints and for telling whether two files hold the same demos."""
    want = group.attrs.get(CHECKSUM_ATTR)
    if want is not None:
        text = want.decode() if isinstance(want, bytes) else str(want)
        if LABELS_ATTR not in group.attrs:            # a file from before label digests: its old form, as recorded
            return text
        return f"{text}+{labels_digest(group.attrs)}"  # the labels as they are now, not their stored digest
    found: list[str] = []
    if isinstance(group, h5py.Group):
        group.visititems(lambda k, obj: found.append(f"{k}\0{obj.dtype.str}\0{obj.shape}")
                         if isinstance(obj, h5py.Dataset) else None)
    attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in group.attrs.items()}
    text = json.dumps(attrs, sort_keys=True, default=str) + "\0" + "\0".join(sorted(found))
    return "attrs:" + hashlib.sha256(text.encode()).hexdigest()


def _fingerprint(f: h5py.File, head: dict, path: str | os.PathLike) -> str:
    """Changes when the data or the labels change: the header, every mask's demo list and every demo's content,
    known by its stored digests of data and labels (`demo_identity`: attributes only, no data read, so it stays
    cheap on a 420-demo file). Labels edited, with or without their digest recomputed, give another fingerprint,
    and `--resume` refuses the changed file."""
    h = hashlib.sha256(json.dumps(head, sort_keys=True, default=str).encode())
    name = "its masks"
    try:
        for k in sorted(f["mask"]) if "mask" in f else []:
            h.update(f"\0mask/{k}\0{','.join(mask_names(f, k))}".encode())
        for name in sorted(f["data"]):
            h.update(f"\0{name}\0{demo_identity(f['data'][name])}".encode())
    except READ_ERRORS as exc:
        raise unreadable(path, name, exc) from None
    return h.hexdigest()[:16]


def _previous_fingerprint(f: h5py.File, head: dict) -> str:
    """The fingerprint as runs recorded it before it covered the demos' digests (the header and every mask's bytes,
    exactly that code's); "" where the masks do not read as that code read them (names stored as text, damage)."""
    h = hashlib.sha256(json.dumps(head, sort_keys=True, default=str).encode())
    try:
        if "mask" in f:
            for k in sorted(f["mask"]):
                h.update(k.encode() + b"".join(f["mask"][k][()]))
    except (TypeError, *READ_ERRORS):
        return ""
    return h.hexdigest()[:16]


# --- the questions other modules ask by path ----------------------------------------------------------------------
def dataset_fingerprint(path: str | os.PathLike) -> str:
    """The fingerprint (current form) a checkpoint, an evaluation and a study record of the data they used."""
    return DatasetMeta.read(path, fingerprints=True).fingerprint


def data_resolution(path: str | os.PathLike) -> list[int] | None:
    """The (W, H) a dataset's frames were recorded at (the loader resizes them to the profile's input)."""
    return DatasetMeta.read(path).resolution


def data_renderer(path: str | os.PathLike) -> str:
    """'tiny' or 'egl': the renderer that drew a dataset's frames."""
    return DatasetMeta.read(path).renderer


def collection_seed(path: str | os.PathLike) -> int | None:
    """The --seed the dataset was collected with (its header's job); None for a file without one."""
    return DatasetMeta.read(path).seed


def planned_demos(head: dict) -> list[str] | None:
    """The demos a header's job plans (`DatasetMeta.planned`), for a header not yet written to a file."""
    return DatasetMeta(head).planned
