"""What a collection will cost before it starts: its size on disk and its time, roughly, so that a plan of a
million demos is said (and refused where it cannot fit) before hours are spent on it.

The figures are this project's own measurements (docs/throughput.md), scaled by pixels and cameras: a rough
estimate, said as one, within a factor of about two."""
from __future__ import annotations

import shutil
from pathlib import Path

from workbench.errors import WorkbenchError

FRAMES_PER_DEMO = 35             # at the default 10 Hz: the expert's episodes are 25-45 recorded frames
BYTES_PER_PIXEL = 0.04           # gzip'd RGB frames of these scenes: 67 KB a demo at 160x120 (31 frames)
DEPTH_BYTES_PER_PIXEL = 2.0      # float32 depth compresses to about half
SECONDS_PER_MEGAPIXEL_FRAME = 0.35   # one core renders a recorded frame of 1 Mpx in about this (TinyRenderer)
MIN_SECONDS_PER_DEMO = 0.25      # physics and the expert's planning, whatever the frame size (0.37 s at 160x120)
ASK_FORCE_HOURS = 24.0           # a plan longer than this on this machine is said and needs --force


def estimate(demos: int, resolution: tuple[int, int], cameras: int, depth: bool, record_hz: float,
             workers: int) -> tuple[float, float]:
    """(bytes, seconds) of a collection of `demos`, on `workers` cores."""
    w, h = resolution
    frames = FRAMES_PER_DEMO * record_hz / 10.0
    px = w * h * cameras
    size = demos * frames * px * (3 * BYTES_PER_PIXEL + (DEPTH_BYTES_PER_PIXEL if depth else 0.0))
    per_demo = MIN_SECONDS_PER_DEMO + frames * SECONDS_PER_MEGAPIXEL_FRAME * px / 1e6
    return size, demos * per_demo / max(1, workers)


def check_fits(demos: int, resolution: tuple[int, int], cameras: int, depth: bool, record_hz: float, workers: int,
               out: Path, force: bool) -> str:
    """The estimate as a line to print; refused (one line naming both figures) when it exceeds the free disk or
    ASK_FORCE_HOURS, unless `force`."""
    size, seconds = estimate(demos, resolution, cameras, depth, record_hz, workers)
    folder = next((p for p in [out.parent, *out.parent.parents] if p.exists()), Path("."))
    free = shutil.disk_usage(folder).free
    line = (f"planning {demos} demos: about {_size(size)} and {_time(seconds)} on {workers} worker(s) (a rough "
            f"estimate); {_size(free)} free in {folder}")
    if not force and size > free:
        raise WorkbenchError(f"{out}: {demos} demos need about {_size(size)}, more than the {_size(free)} free there "
                             "(fewer demos, a smaller --resolution, or --force)")
    if not force and seconds > ASK_FORCE_HOURS * 3600:
        raise WorkbenchError(f"{out}: {demos} demos would take about {_time(seconds)} on {workers} worker(s); "
                             "give --force to start it anyway (or --shard it over machines)")
    return line


def _size(b: float) -> str:
    return f"{b / 2**30:.1f} GiB" if b >= 2**30 else f"{b / 2**20:.0f} MiB"


def _time(s: float) -> str:
    return f"{s / 3600:.1f} h" if s >= 3600 else f"{s / 60:.0f} min" if s >= 60 else f"{s:.0f} s"
