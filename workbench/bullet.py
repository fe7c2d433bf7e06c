"""PyBullet, imported and connected without its C-level banners ('pybullet build time', 'argv[0]=').

They are printed straight to file descriptors 1 and 2, so they would break the CLI's promise of a
one-line error and clutter progress output; silencing the descriptors briefly is the only way.
"""
from __future__ import annotations

import contextlib
import os
import sys

import numpy as np


@contextlib.contextmanager
def quiet_fds(into: int | None = None):
    """Send fds 1 and 2 to /dev/null (or to the open file descriptor `into`, to read what was said) for the
    duration (Python-level streams are flushed first, and, into a file, at the end too)."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    target = os.open(os.devnull, os.O_WRONLY) if into is None else into
    try:
        os.dup2(target, 1)
        os.dup2(target, 2)
        yield
    finally:
        if into is not None:
            sys.stdout.flush()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, *([target] if into is None else [])):
            os.close(fd)


with quiet_fds():
    import pybullet as p  # noqa: E402
    from pybullet_utils.bullet_client import BulletClient  # noqa: E402


def connect() -> BulletClient:
    """A headless (DIRECT) physics client of its own."""
    with quiet_fds():
        return BulletClient(connection_mode=p.DIRECT)


def link_frame(bc: BulletClient, body: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(position, quaternion) of a body's base link frame, its URDF origin (a cup's bottom centre, a spoon's grasp
    point). PyBullet reports a base's pose at its centre of mass, which for a cup is a third of the way up."""
    pos, orn = bc.getBasePositionAndOrientation(body)
    info = bc.getDynamicsInfo(body, -1)
    inv_pos, inv_orn = bc.invertTransform(info[3], info[4])
    return bc.multiplyTransforms(pos, orn, inv_pos, inv_orn)


class LinkFrame:
    """`link_frame` of one body, read at every physics step (a judge's): the body's inertial offset is fixed, so it is
    read once and a read costs two PyBullet calls instead of four (the same numbers)."""

    def __init__(self, bc: BulletClient, body: int) -> None:
        info = bc.getDynamicsInfo(body, -1)
        self.body = body
        self._offset = bc.invertTransform(info[3], info[4])
        self._pose, self._compose = bc.getBasePositionAndOrientation, bc.multiplyTransforms

    def __call__(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        pos, orn = self._pose(self.body)
        return self._compose(pos, orn, *self._offset)


def in_frame(bc: BulletClient, body: int, points) -> np.ndarray:
    """(n, 3) world points in `body`'s link frame (`link_frame`): where they are relative to a cup, however it stands."""
    return to_frame(link_frame(bc, body), points)


def to_frame(frame: tuple, points) -> np.ndarray:
    """(n, 3) world points in the frame (position, quaternion) `frame`."""
    pos, orn = frame
    rot = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
    return (np.asarray(points, dtype=float).reshape(-1, 3) - np.asarray(pos)) @ rot


__all__ = ["p", "connect", "BulletClient", "quiet_fds", "link_frame", "LinkFrame", "in_frame", "to_frame"]
