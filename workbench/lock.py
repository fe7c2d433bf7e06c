"""One run per output: a second `collect` or `train` on the same --out says so in one line instead of
interleaving its writes with the first's. An advisory flock, released by the kernel when a run dies."""
from __future__ import annotations

import fcntl
import os
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from workbench.errors import WorkbenchError

LOCK_NAME = ".lock"


@contextmanager
def hold_folder(folder: Path, what: str, where: Path | None = None) -> Iterator[None]:
    """Make `folder` and hold its lock for the block. A folder that cannot be made is one line naming `where`
    (default: the folder); a lock another process holds is one line naming `what`."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd = os.open(folder / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise WorkbenchError(f"{where or folder}: cannot write there ({exc.strerror or exc})") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise WorkbenchError(f"{what}: another run holds it (wait for it, or pick another --out)") from None
        yield
    finally:
        os.close(fd)
