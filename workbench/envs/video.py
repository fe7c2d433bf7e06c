"""An episode's frames as a video: MP4 (H.264, yuv420p, through PyAV), as LeRobot's and ManiSkill's evaluations
write theirs, or a GIF; the last frame is repeated with the task and the outcome written on it, so a video
says what it shows without its JSON beside it."""
from __future__ import annotations

import io
from fractions import Fraction

import numpy as np

VIDEO_FORMATS = ("mp4", "gif")
VIDEO_FPS_CAP = 20               # a 240 Hz control rate is shown at this rate (frames skipped), never slower
CAPTION_S = 1.0                  # how long the captioned last frame is shown


def caption(frame: np.ndarray, text: str) -> np.ndarray:
    """`frame` with `text` on a dark band along its top."""
    from PIL import Image, ImageDraw

    img = Image.fromarray(np.ascontiguousarray(frame))
    draw = ImageDraw.Draw(img)
    band = max(12, img.height // 8)
    draw.rectangle((0, 0, img.width, band), fill=(0, 0, 0))
    draw.text((3, max(0, (band - 11) // 2)), text, fill=(255, 255, 255))
    return np.asarray(img)


def encode(frames: list[np.ndarray], hz: float, fmt: str, text: str) -> bytes:
    """The frames (shown at `hz`, capped at VIDEO_FPS_CAP) and a captioned last frame, as `fmt` bytes."""
    step = max(1, round(hz / VIDEO_FPS_CAP))
    shown = [np.asarray(f) for f in frames[::step] if f is not None]
    fps = hz / step
    shown += [caption(shown[-1], text)] * max(1, round(CAPTION_S * fps))
    return _mp4(shown, fps) if fmt == "mp4" else _gif(shown, fps)


def _mp4(frames: list[np.ndarray], fps: float) -> bytes:
    import av

    h, w = frames[0].shape[:2]
    buf = io.BytesIO()
    with av.open(buf, mode="w", format="mp4") as box:
        stream = box.add_stream("libx264", rate=Fraction(fps).limit_denominator(1000))
        stream.width, stream.height = w - w % 2, h - h % 2        # yuv420p: even sides
        stream.pix_fmt = "yuv420p"
        for f in frames:
            frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(f[: stream.height, : stream.width]), format="rgb24")
            box.mux(stream.encode(frame))
        box.mux(stream.encode(None))
    return buf.getvalue()


def _gif(frames: list[np.ndarray], fps: float) -> bytes:
    from PIL import Image

    images = [Image.fromarray(f) for f in frames]
    buf = io.BytesIO()
    images[0].save(buf, format="GIF", save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
    return buf.getvalue()
