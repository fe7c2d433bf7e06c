"""Opening a dataset file and reading its masks, with what does not read back said in one line.

The floor of the recorders: the header (meta.py) and the file format (hdf5.py) both read through it, so neither
has to import the other to open a file or name a damaged one.
"""
from __future__ import annotations

import os
import re
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import h5py

from workbench.errors import WorkbenchError

# what h5py raises on damaged bytes: OSError (a chunk that will not inflate), KeyError (an object header
# that does not parse), RuntimeError / ValueError (other metadata)
READ_ERRORS = (OSError, KeyError, RuntimeError, ValueError)


@contextmanager
def open_dataset(path: str | os.PathLike, mode: str = "r") -> Iterator[h5py.File]:
    """Open an HDF5 file, turning h5py's low-level errors into one clear line."""
    path = Path(path)
    if mode == "r" and not path.exists():
        raise WorkbenchError(f"{path}: no such file")
    if path.is_dir():
        raise WorkbenchError(f"{path}: a folder, not an HDF5 file")
    try:
        f = h5py.File(path, mode)
    except OSError as exc:
        raise WorkbenchError(f"{path}: corrupt or not an HDF5 file ({_open_why(exc)})") from None
    try:
        yield f
    finally:
        f.close()


def reason(exc: BaseException) -> str:
    """h5py's innermost reason ("... (unable to determine object type)"), else the exception's class."""
    found = re.findall(r"\(([^()]+)\)", str(exc))
    return found[-1] if found else exc.__class__.__name__


def _open_why(exc: OSError) -> str:
    """Why a file does not open; a truncated one says how much of it is left."""
    m = re.search(r"truncated file: eof = (\d+).*stored_eof = (\d+)", str(exc))
    return f"truncated: {m[1]} of {m[2]} bytes" if m else reason(exc)


def unreadable(path: str | os.PathLike, demo: str, exc: BaseException) -> WorkbenchError:
    """The one line for a demo whose bytes do not read back (a damaged chunk met while reading)."""
    return WorkbenchError(f"{path}: {demo} is unreadable ({reason(exc)}): the file is damaged; run `workbench verify {path}`")


def mask_names(f: h5py.File, key: str) -> list[str]:
    """The demos a mask names ([] when there is no such mask); ValueError (a READ_ERROR) for a mask that is not
    a list of names, so a hand-made or damaged one is a one-line error, not an AttributeError."""
    if f"mask/{key}" not in f:
        return []
    ds = f[f"mask/{key}"]
    if not isinstance(ds, h5py.Dataset) or ds.ndim != 1 or ds.dtype.kind not in "SOU":
        raise ValueError(f"mask/{key} (not a list of demo names)")            # `reason` says what is in the brackets
    return [n.decode() if isinstance(n, bytes) else str(n) for n in ds[()]]
