"""One run per output: a second `collect` or `train` on the same --out says so in one line instead of
interleaving its writes with the first's. An advisory flock, released by the kernel when a run dies."""
from __future__ import annotations

import fcntl
import os
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from workbench.errors import WorkbenchError


@contextmanager
def exclusive(lock_file: Path, what: str) -> Iterator[None]:
    """Hold `lock_file` for the block; WorkbenchError at once if another process holds it."""
    fd = os.open(lock_file, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise WorkbenchError(f"{what}: another run holds it (wait for it, or pick another --out)") from None
        yield
    finally:
        os.close(fd)
