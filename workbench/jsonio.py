"""Strict JSON, written atomically: every file the workbench writes is valid JSON (no bare NaN) and a kill
never leaves half of one."""
from __future__ import annotations

import json
from pathlib import Path


def write_json(path: Path, obj, indent: int | None = 1) -> Path:
    """`obj` to `path` under a temporary name, then renamed; ValueError on a non-finite number."""
    path = Path(path)
    text = json.dumps(obj, indent=indent, allow_nan=False) + "\n"
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)
    return path
