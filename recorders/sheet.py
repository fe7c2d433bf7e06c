"""`workbench show`: a contact sheet of initial frames (what the model sees) and a GIF of one demo.

Frames are drawn as `collect` writes them, 8-bit RGB; anything else, or an output this user cannot write, is
one line before anything is drawn.
"""
from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
from PIL import Image, ImageDraw

from workbench.cameras import DEFAULT_CAMERAS, image_key
from workbench.errors import WorkbenchError
from workbench.paths import require_writable
from workbench.recorders.hdf5 import require_structure
from workbench.recorders.meta import DatasetMeta, demo_order
from workbench.recorders.reading import READ_ERRORS, open_dataset, unreadable

THUMB_W = 256


def _thumb(frame: np.ndarray) -> Image.Image:
    img = Image.fromarray(frame)
    return img.resize((THUMB_W, round(THUMB_W * img.height / img.width)), Image.Resampling.BILINEAR)


def _frames(path: Path, data: h5py.Group, name: str, index: int | tuple, camera: str = DEFAULT_CAMERAS[0]) -> np.ndarray:
    """Image data of one demo; damaged bytes are named (the demo, `workbench verify`) instead of h5py's OSError,
    and images that are not 8-bit RGB (float, one channel) are named instead of PIL's TypeError."""
    try:
        frames = data[name][image_key(camera)][index]
    except READ_ERRORS as exc:
        raise unreadable(path, name, exc) from None
    if frames.dtype != np.uint8 or frames.ndim < 3 or frames.shape[-1] != 3:
        raise WorkbenchError(f"{path}: {name}'s {camera} images are {frames.dtype} of shape {frames.shape}, not 8-bit "
                             f"RGB (..., H, W, 3) as `collect` writes them; run `workbench verify {path}`")
    return frames


def _require_writable(out: Path) -> None:
    """`out`'s folder takes a new file (workbench/paths.py): refused before any frame is read."""
    require_writable(Path(out).parent, out)


def _save(out: Path, save) -> None:
    """`save()` (PIL's), its OSError said in one line naming `out`."""
    try:
        save()
    except OSError as exc:
        raise WorkbenchError(f"{out}: cannot write ({exc.strerror or type(exc).__name__})") from None


def contact_sheet(path: Path, out: Path, per_group: int = 6, camera: str = DEFAULT_CAMERAS[0]) -> None:
    """Rows: (task, scene) groups; columns: the first `per_group` demos' initial frames (of `camera`), labelled."""
    _require_writable(out)
    with open_dataset(path) as f:
        require_structure(f, path)
        DatasetMeta.of(f).check_views(path, (camera,), False, who="show asked for")
        data = f["data"]
        groups: dict[tuple[int, str], list[str]] = {}
        for name in sorted(data, key=demo_order):
            a = data[name].attrs
            groups.setdefault((int(a["task"]), str(a["scene"])), []).append(name)
        if not groups:
            raise WorkbenchError(f"{path}: holds no demos")
        rows = []
        for (task, scene), names in sorted(groups.items(), key=lambda kv: (kv[0][0], kv[0][1] != "simple")):
            thumbs = []
            for name in names[:per_group]:
                t = _thumb(_frames(path, data, name, 0, camera))
                ImageDraw.Draw(t).text((4, 4), f"{name} {data[name].attrs['task_name']} {scene}", fill=(0, 0, 0))
                thumbs.append(t)
            rows.append(thumbs)
    w, h = THUMB_W, rows[0][0].height
    sheet = Image.new("RGB", (w * max(len(r) for r in rows), h * len(rows)), "white")
    for i, row in enumerate(rows):
        for j, t in enumerate(row):
            sheet.paste(t, (j * w, i * h))
    _save(out, lambda: sheet.save(out))


def demo_gif(path: Path, out: Path, demo: str | None = None, fps: float | None = None,
             camera: str = DEFAULT_CAMERAS[0]) -> None:
    """Every recorded frame of one demo (from `camera`) as an animated GIF (no video codec needed)."""
    _require_writable(out)
    with open_dataset(path) as f:
        meta = DatasetMeta.of(f)
        meta.check_views(path, (camera,), False, who="show asked for")
        data = f["data"]
        name = demo or min(data, key=demo_order)
        if name not in data:
            raise WorkbenchError(f"{path}: no demo named {name!r}")
        frames = [Image.fromarray(fr) for fr in _frames(path, data, name, (), camera)]
        hz = fps or meta.record_hz
    if not frames:
        raise WorkbenchError(f"{path}: {name} holds no {camera} frames; run `workbench verify {path}`")
    _save(out, lambda: frames[0].save(out, save_all=True, append_images=frames[1:], duration=int(1000 / hz), loop=0))
