"""Strict JSON, written atomically: every file the workbench writes is valid JSON (no bare NaN) and a kill
never leaves half of one."""
from __future__ import annotations

import json
from pathlib import Path

from workbench.atomic import write_bytes, write_text

__all__ = ["write_json", "write_bytes"]


def write_json(path: Path, obj, indent: int | None = 1) -> Path:
    """`obj` to `path` (atomic.write_text); ValueError on a non-finite number, before anything is written."""
    text = json.dumps(obj, indent=indent, allow_nan=False) + "\n"
    return write_text(Path(path), text)
