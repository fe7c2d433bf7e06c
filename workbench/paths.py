"""Whether this user can create files in a folder, asked before the work that would write there.

A probe file is made and removed at once: os.access says yes to root where /sys or /proc refuse, and a
read-only mount answers only to a write.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

from workbench.errors import WorkbenchError


def write_refusal(folder: Path) -> str | None:
    """Why a file cannot be created in `folder` (the system's words), or None when it can."""
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".workbench-probe-")
    except OSError as exc:
        return exc.strerror or type(exc).__name__
    os.close(fd)
    os.unlink(probe)
    return None


def require_writable(folder: Path, named: Path) -> None:
    """Refuse, in one line naming `named` (what would be written), a `folder` this user cannot create files in."""
    why = write_refusal(folder)
    if why is not None:
        raise WorkbenchError(f"{named}: cannot write there ({why})")


def require_folder(path: Path, flag: str) -> None:
    """`path` (an output folder a command makes) must not be a file, nor lie under one: one line naming both."""
    for p in [path, *path.parents]:
        if p.exists():
            if not p.is_dir():
                raise WorkbenchError(f"{flag} {path}: {p} is a file, not a folder")
            return
