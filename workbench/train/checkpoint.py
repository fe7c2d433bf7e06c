"""Checkpoints in the fixed format (README: Checkpoint): plain tensors, numbers and strings, written atomically.

`torch.load(path, weights_only=True)` reads them, so a checkpoint from a stranger cannot run code.
`seen` records what the model was trained on (see `seen_record`), so that evaluation can refuse or label it.
"""
from __future__ import annotations

from pathlib import Path

import torch

from workbench.atomic import atomic_path
from workbench.errors import WorkbenchError

FORMAT = "workbench-checkpoint"
VERSION = 1
SEEN = "seen"        # {"fingerprint": str, "seed": int | None, "digests": [str], "keys": [str]}, one entry per demo


def seen_record(fingerprint: str, seed: int | None, demos: list[tuple[str, str]]) -> dict:
    """The demos a model learnt from or was selected on, as plain strings (weights_only reads them): each one's
    (digest, key) from `workbench.train.data.seen_identity`, in order, "" where a demo carries none."""
    return {"fingerprint": str(fingerprint), "seed": None if seed is None else int(seed),
            "digests": [str(d) for d, _ in demos], "keys": [str(k) for _, k in demos]}


def seen_flags_of(seen: dict, identities: list[tuple[str, str]]) -> list[bool]:
    """Per demo ((digest, key), as `seen_record` takes them), whether the record holds it: the same bytes (its
    digest) or the same scene at any resolution (its key). What `evaluate` and `rollout --dataset` refuse."""
    digests, keys = {d for d in seen["digests"] if d}, {k for k in seen["keys"] if k}
    return [bool(d and d in digests) or bool(k and k in keys) for d, k in identities]


def _seen_fault(seen) -> str | None:
    """Why a checkpoint's `seen` record cannot be used (hand-edited, or foreign), else None."""
    if not isinstance(seen, dict) or set(seen) != {"fingerprint", "seed", "digests", "keys"}:
        return "is not a record of fingerprint, seed, digests and keys"
    if not isinstance(seen["fingerprint"], str) or not (seen["seed"] is None or isinstance(seen["seed"], int)):
        return "has a fingerprint or seed of the wrong kind"
    lists = (seen["digests"], seen["keys"])
    if not all(isinstance(x, list) and all(isinstance(v, str) for v in x) for x in lists) or len(lists[0]) != len(lists[1]):
        return "needs digests and keys as lists of strings, one of each per demo"
    return None


def trained_renderer(ck: dict) -> str:
    """'tiny' or 'egl': the renderer that drew a checkpoint's training frames (one from before the record: tiny)."""
    return ck["config"].get("train", {}).get("data_renderer") or "tiny"


def save_checkpoint(path: Path, payload: dict) -> None:
    """Write under a temporary name, fsync, rename: a kill never leaves half a checkpoint."""
    with atomic_path(Path(path)) as tmp:
        torch.save({"format": FORMAT, "version": VERSION, **payload}, tmp)


def load_checkpoint(path: Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise WorkbenchError(f"{path}: no such checkpoint")
    try:
        ck = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # truncated zip, pickle with objects, not a torch file at all
        raise WorkbenchError(f"{path}: corrupt or not a workbench checkpoint ({exc.__class__.__name__})") from None
    if not isinstance(ck, dict) or ck.get("format") != FORMAT:
        raise WorkbenchError(f"{path}: not a workbench checkpoint (format {ck.get('format') if isinstance(ck, dict) else None!r})")
    if ck.get("version") != VERSION:
        raise WorkbenchError(f"{path}: checkpoint version {ck.get('version')} is not {VERSION}")
    for key in ("model", "config", "epoch"):
        if key not in ck:
            raise WorkbenchError(f"{path}: checkpoint lacks {key!r}")
    if SEEN in ck and (why := _seen_fault(ck[SEEN])):          # absent in checkpoints made before it existed
        raise WorkbenchError(f"{path}: its record of the demos it was trained on ({SEEN!r}) {why}")
    return ck
