"""Every file the workbench replaces is written whole under a fresh temporary name in its own folder, then renamed
onto its name: a kill never leaves half of one. The temporary file is created exclusively (mkstemp), so a link
planted at a predictable name is never followed and no unrelated file is ever written through it."""
from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

TMP_SUFFIX = ".tmp"           # what a kill may leave behind: `.NAME.XXXXXXXX.tmp`, removed by the next run's clean-up


@contextmanager
def atomic_path(path: Path, fsync: bool = True) -> Iterator[Path]:
    """A new, empty temporary file beside `path` for the block to write; renamed onto `path` when the block ends,
    removed when it raises."""
    path = Path(path)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=TMP_SUFFIX, dir=path.parent)
    os.fchmod(fd, 0o666 & ~_umask())             # mkstemp's 0600 would make every result private to its writer
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        if fsync:
            with open(tmp, "rb") as f:
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_bytes(path: Path, data: bytes) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_text(path: Path, text: str) -> Path:
    return write_bytes(path, text.encode())


def leftovers(folder: Path) -> list[Path]:
    """The temporary files a killed write left in `folder`."""
    return [p for p in Path(folder).glob(f".*{TMP_SUFFIX}") if p.is_file()]
