"""The fixed cameras: names, HDF5 keys, and each camera's intrinsics and extrinsics (one home for all three).

The view and projection matrices are PyBullet's own (computeViewMatrix, computeProjectionMatrixFOV: pure
arithmetic, no simulation needed), and the K and world_from_camera that a dataset's env_args record are derived
from those same numbers, so they describe exactly what rendered its frames (and agentview's frames stay
bit-identical to those of the versions before several cameras). A user back-projects a depth pixel to the
world with `back_project`, or with K and world_from_camera by hand (OpenCV's convention: x right, y down,
z forward; pixel (u, v) covers [u, u+1) x [v, v+1), row 0 at the top).
"""
from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from workbench.errors import WorkbenchError
from workbench.scenes.catalogue import PAPER_CAMERA, Camera, Catalogue

DEFAULT_CAMERAS = (PAPER_CAMERA,)
GL_TO_CV = np.diag([1.0, -1.0, -1.0, 1.0])        # OpenGL camera axes (y up, looking down -z) -> OpenCV's


def image_key(camera: str) -> str:
    """robomimic's name of a camera's RGB frames in a demo group."""
    return f"obs/{camera}_image"


def depth_key(camera: str) -> str:
    return f"obs/{camera}_depth"


def frame_keys(cameras: Iterable[str], depth: bool) -> tuple[str, ...]:
    """Every per-frame image dataset a recording of `cameras` (with or without depth) holds, in write order."""
    keys: list[str] = []
    for cam in cameras:
        keys += [image_key(cam)] + ([depth_key(cam)] if depth else [])
    return tuple(keys)


def parse_cameras(text: str | Iterable[str], cat: Catalogue, what: str = "--cameras") -> tuple[str, ...]:
    """'agentview,sideview' -> ('agentview', 'sideview'), checked against the catalogue; agentview first."""
    names = [n.strip() for n in (text.split(",") if isinstance(text, str) else text)]
    names = [n for n in names if n]
    known = tuple(cat.cameras)
    unknown = [n for n in names if n not in cat.cameras]
    if unknown:
        raise WorkbenchError(f"{what}: unknown camera {unknown[0]!r} (the catalogue has {', '.join(known)})")
    if not names:
        raise WorkbenchError(f"{what}: name at least one camera ({', '.join(known)})")
    if len(set(names)) != len(names):
        raise WorkbenchError(f"{what}: a camera named twice ({','.join(names)})")
    if names[0] != PAPER_CAMERA:
        raise WorkbenchError(f"{what}: must begin with {PAPER_CAMERA} (the paper's camera, which every reader of a "
                             f"dataset and the reasoning branch use); got {','.join(names)}")
    return tuple(names)


def pybullet_matrices(cam: Camera, width: int, height: int) -> tuple[list[float], list[float]]:
    """The view and projection matrices as PyBullet renders with them (column-major lists of 16)."""
    import pybullet as p

    if np.linalg.norm(np.cross(np.subtract(cam.target, cam.eye), cam.up)) < 1e-9:
        raise WorkbenchError(f"camera looking from {cam.eye} to {cam.target}: its up {cam.up} is along the view")
    return (list(p.computeViewMatrix(cam.eye, cam.target, cam.up)),
            list(p.computeProjectionMatrixFOV(cam.fov, width / height, cam.near, cam.far)))


def view_matrix(cam: Camera) -> np.ndarray:
    """World -> OpenGL camera coordinates (y up, looking down -z), 4x4 row-major: the renderer's own."""
    return np.asarray(pybullet_matrices(cam, 1, 1)[0], dtype=np.float64).reshape(4, 4).T


def intrinsics(cam: Camera, width: int, height: int) -> np.ndarray:
    """K (3x3, pixels) of the renderer's projection: focal lengths from its matrix, principal point at the
    image centre (the vertical fov gives fy = (H / 2) / tan(fov / 2); pixels are square)."""
    proj = np.asarray(pybullet_matrices(cam, width, height)[1], dtype=np.float64).reshape(4, 4).T
    fx, fy = proj[0, 0] * width / 2, proj[1, 1] * height / 2
    return np.array([[fx, 0, width / 2], [0, fy, height / 2], [0, 0, 1.0]])


def world_from_camera(cam: Camera) -> np.ndarray:
    """The camera's pose in the world (4x4), OpenCV axes: x right, y down, z along the optical axis."""
    return np.linalg.inv(GL_TO_CV @ view_matrix(cam))


def linear_depth(zbuffer: np.ndarray, cam: Camera) -> np.ndarray:
    """PyBullet's non-linear depth buffer (0..1) -> distance along the optical axis, metres."""
    n, f = cam.near, cam.far
    return (f * n / (f - (f - n) * zbuffer)).astype(np.float32)


def camera_record(name: str, cam: Camera, width: int, height: int, depth: bool) -> dict:
    """What a dataset's env_args say about one camera: enough to back-project its depth."""
    rec = {"name": name, "eye": list(cam.eye), "target": list(cam.target), "up": list(cam.up), "fov": cam.fov,
           "near": cam.near, "far": cam.far, "width": width, "height": height, "image_key": image_key(name),
           "intrinsics": intrinsics(cam, width, height).tolist(),
           "world_from_camera": world_from_camera(cam).tolist(),
           "convention": "OpenCV: x right, y down, z forward; pixel (u, v) centre at (u + 0.5, v + 0.5), row 0 top"}
    if depth:
        rec["depth_key"] = depth_key(name)
        rec["depth_units"] = "metres along the optical axis (z in the camera frame)"
    return rec


def back_project(u: np.ndarray, v: np.ndarray, z: np.ndarray, record: dict) -> np.ndarray:
    """World points (N, 3) of pixels (u column, v row) with depth z (metres), from a camera's env_args record."""
    k = np.asarray(record["intrinsics"], dtype=np.float64)
    t = np.asarray(record["world_from_camera"], dtype=np.float64)
    u, v, z = (np.asarray(a, dtype=np.float64).ravel() for a in (u, v, z))
    cam = np.stack([(u + 0.5 - k[0, 2]) / k[0, 0] * z, (v + 0.5 - k[1, 2]) / k[1, 1] * z, z, np.ones_like(z)])
    return (t @ cam)[:3].T


def project(points: np.ndarray, record: dict) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (N, 2: u, v, continuous) and depth (N,) of world points, from a camera record."""
    k = np.asarray(record["intrinsics"], dtype=np.float64)
    t = np.linalg.inv(np.asarray(record["world_from_camera"], dtype=np.float64))
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    cam = (t @ np.c_[p, np.ones(len(p))].T)[:3]
    uv = (k @ cam)[:2] / cam[2]
    return np.c_[uv.T], cam[2]


def recorded_views(env_kwargs: dict) -> tuple[tuple[str, ...], bool]:
    """(cameras, depth) a dataset recorded; a file from before multi-view recorded agentview alone."""
    cams = env_kwargs.get("cameras")
    return (tuple(c["name"] for c in cams) if cams else DEFAULT_CAMERAS), bool(env_kwargs.get("depth", False))


def camera_records(env_kwargs: dict) -> dict[str, dict]:
    """name -> camera record of a dataset, in recording order (an older file's one `camera` as agentview's).
    env_args hold them as a list: its JSON is written with sorted keys, and the order is the views' order."""
    if env_kwargs.get("cameras"):
        return {c["name"]: c for c in env_kwargs["cameras"]}
    cam = env_kwargs.get("camera")
    return {PAPER_CAMERA: cam} if cam else {}
