"""A camera's episodes as LeRobot stores them: concatenated in MP4 files, one continuous constant-rate stream a
file (frame k of the file at k / fps), a keyframe every 2 frames so that any frame is cheap to reach, rolled over to
a new file at a size or a duration; each episode's place in its file as (file, from_timestamp, to_timestamp).

The codec is LeRobot's default, AV1 through libsvtav1 at its crf 30, where PyAV's build has it (PyPI's does), else
H.264. Colour is yuv420p at full range (flagged in the stream, so every decoder converts back alike) with an
area filter for the halved chroma: at 160x120 the frames come back within 1.3-1.6 levels of 255 on average, where
the limited range and the default filter lost 2.0-2.2. The depth of a camera, where recorded, is in millimetres,
as LeRobot stores depth maps: 12-bit grey, lossless HEVC."""
from __future__ import annotations

import os
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

GOP = 2                          # LeRobot's g: a keyframe every 2 frames
RGB_CODECS = (("libsvtav1", {"crf": "30", "preset": "12", "svtav1-params": "fast-decode=0"}),
              ("libx264", {"crf": "18", "preset": "veryfast"}))
DEPTH_CODEC = ("libx265", {"x265-params": "lossless=1:log-level=error"})
DEPTH_MAX_MM = 4095              # 12 bits of millimetres: 4.095 m, beyond every camera's far plane here
FULL_RANGE = 2                   # AVCOL_RANGE_JPEG: 0-255, not 16-235
MAX_FILE_S = 900.0               # LeRobot compares timestamps in float32: keep a file well under ~17 minutes
os.environ.setdefault("SVT_LOG", "1")           # SVT-AV1's banner lines otherwise reach the user's terminal


def rgb_codec() -> tuple[str, dict[str, str]]:
    import av

    return next((c, o) for c, o in RGB_CODECS if c in av.codecs_available)


class CameraVideos:
    """The MP4 files of one video feature, written episode after episode."""

    def __init__(self, root: Path, key: str, fps: int, size_mb: int, chunks_size: int, depth: bool = False):
        self.root, self.key, self.fps, self.depth = root, key, fps, depth
        self.limit, self.chunks_size = size_mb * 2**20, chunks_size
        self.codec, self.options = DEPTH_CODEC if depth else rgb_codec()
        self.chunk = self.file = -1
        self.box: Any = None
        self.stream: Any = None
        self.frames = 0              # in the open file

    def path(self, chunk: int, file: int) -> Path:
        return self.root / "videos" / self.key / f"chunk-{chunk:03d}" / f"file-{file:03d}.mp4"

    def _open(self, w: int, h: int) -> None:
        import av

        self._close()
        if self.chunk < 0:
            self.chunk, self.file = 0, 0
        else:
            self.file += 1
            if self.file >= self.chunks_size:
                self.chunk, self.file = self.chunk + 1, 0
        p = self.path(self.chunk, self.file)
        p.parent.mkdir(parents=True, exist_ok=True)
        self.box = av.open(str(p), "w", options={"movflags": "faststart"})
        self.stream = self.box.add_stream(self.codec, Fraction(self.fps), options={"g": str(GOP), **self.options})
        self.stream.width, self.stream.height = w, h
        self.stream.pix_fmt = "gray12le" if self.depth else "yuv420p"
        if not self.depth:
            self.stream.codec_context.color_range = FULL_RANGE
        self.frames = 0

    def _close(self) -> None:
        if self.box is not None:
            self.box.mux(self.stream.encode(None))
            self.box.close()
            self.box = None

    def add(self, frames: np.ndarray) -> dict[str, float | int]:
        """Append one episode's (T, H, W, 3) uint8 frames (depth: (T, H, W, 1) float metres); its place."""
        import av

        t, h, w = frames.shape[:3]
        if self.box is None or self.frames + t > MAX_FILE_S * self.fps or self._size() >= self.limit:
            self._open(w, h)
        start = self.frames
        for k in range(t):
            if self.depth:
                mm = np.clip(np.round(frames[k, ..., 0] * 1000.0), 0, DEPTH_MAX_MM).astype(np.uint16)
                frame = av.VideoFrame.from_ndarray(mm, format="gray16le")
            else:
                frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(frames[k]), format="rgb24").reformat(
                    format="yuv420p", interpolation="AREA", dst_color_range=FULL_RANGE)
                frame.color_range = FULL_RANGE
            frame.pts = self.frames
            frame.time_base = Fraction(1, self.fps)
            if k == 0:
                frame.pict_type = av.video.frame.PictureType.I       # an episode starts on a keyframe
            self.box.mux(self.stream.encode(frame))
            self.frames += 1
        return {"chunk_index": self.chunk, "file_index": self.file,
                "from_timestamp": start / self.fps, "to_timestamp": (start + t) / self.fps}

    def _size(self) -> int:
        p = self.path(self.chunk, self.file)
        return p.stat().st_size if p.exists() else 0

    def close(self) -> dict:
        """Close the open file; the feature's `info` block, probed from the first file as LeRobot probes it."""
        import av

        self._close()
        with av.open(str(self.path(0, 0))) as box:
            s = box.streams.video[0]
            info = {"video.height": s.height, "video.width": s.width, "video.codec": s.codec_context.name
                    if self.depth else s.codec.canonical_name, "video.pix_fmt": s.pix_fmt,
                    "video.fps": int(s.base_rate), "video.channels": 1 if self.depth else 3, "has_audio": False,
                    "video.g": GOP}
        if not self.depth and "crf" in self.options:
            info["video.crf"] = int(self.options["crf"])
        return info | {"video.is_depth_map": self.depth, "is_depth_map": self.depth}
