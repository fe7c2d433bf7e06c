"""Checkpoints in the fixed format (README: Checkpoint): plain tensors, numbers and strings, written atomically.

`torch.load(path, weights_only=True)` reads them, so a checkpoint from a stranger cannot run code.
"""
from __future__ import annotations

import os
from pathlib import Path

import torch

from workbench.errors import WorkbenchError

FORMAT = "workbench-checkpoint"
VERSION = 1


def save_checkpoint(path: Path, payload: dict) -> None:
    """Write under a temporary name, fsync, rename: a kill never leaves half a checkpoint."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    torch.save({"format": FORMAT, "version": VERSION, **payload}, tmp)
    with open(tmp, "rb") as f:
        os.fsync(f.fileno())
    os.replace(tmp, path)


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
    return ck
