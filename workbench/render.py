"""Which renderer draws the frames: PyBullet's TinyRenderer (software, cost per pixel) or its EGL plug-in (OpenGL,
headless; on Mesa's llvmpipe a fixed cost per frame that wins at large frames). One home for the choice.

The two draw different images (lighting, anti-aliasing), so the renderer is part of what a dataset is: it is
recorded in the header (with the GL stack's own name for EGL), resume and merge refuse a mix, and a model trained
on one renderer's frames is refused on the other's unless told. Physics never sees the renderer.

Once the plug-in is loaded into a physics client every frame of that client is EGL's, whatever the flag says, so
a `World` loads it or not at its start and never switches.
"""
from __future__ import annotations

import functools
import importlib.util
import tempfile
import warnings

from workbench.errors import WorkbenchError

RENDERERS = ("tiny", "egl", "auto")
DEFAULT_RENDERER = "tiny"            # every dataset and model made before there was a choice is TinyRenderer's
# auto picks EGL from this many pixels a frame. On Mesa's llvmpipe (2 cores) EGL's frame costs 20-60 ms and grows
# slowly with its size, TinyRenderer's grows with the pixels: EGL gives 0.42x TinyRenderer's environment steps/s at
# 160x120 and 1.36-1.55x at 640x480 in one process, but 1.05x in a 2-worker collection at 640x480, whose files are
# 4.4x larger (anti-aliased frames compress worse); per frame 1.7x at 960x720 (docs/throughput.md). From 800x600 it pays.
EGL_FROM_PIXELS = 800 * 600
# frames EGL draws of a new scene and throws away: the plug-in's first two after a build still show some of the
# scene it drew before (on llvmpipe, 0.3% of the pixels), so a demo's frames would depend on the worker's history
EGL_WARM_FRAMES = 2
HEADER = {"tiny": "ER_TINY_RENDERER", "egl": "ER_BULLET_HARDWARE_OPENGL"}      # env_kwargs["renderer"]'s words


MISMATCH_HELP = ("score a model on frames of another renderer than its training data's (refused otherwise: they are "
                 "out of distribution), marked in the results")


NO_EGL = ("--renderer egl: the EGL plug-in did not load here (no EGL display or GL driver: libegl1 and a Mesa or "
          "GPU driver are needed); use --renderer tiny")


class RendererError(WorkbenchError):
    """The EGL renderer was asked for and cannot load here."""


def _captured(fn):
    """Run fn() with fds 1 and 2 sent to a file (the plug-in prints its GL strings there); (result, the text)."""
    from workbench.bullet import quiet_fds

    with tempfile.TemporaryFile(mode="w+b") as out:
        with quiet_fds(into=out.fileno()):
            result = fn()
        out.seek(0)
        return result, out.read().decode(errors="replace")


def load_egl(bc) -> str:
    """Load the EGL plug-in into client `bc`; the GL renderer's name (e.g. 'llvmpipe (LLVM 15.0.6, 256 bits)').
    RendererError, in one line, where it cannot load."""
    spec = importlib.util.find_spec("eglRenderer")
    if spec is None or spec.origin is None:
        raise RendererError("--renderer egl: this pybullet has no eglRenderer plug-in")
    origin = spec.origin
    plugin, said = _captured(lambda: bc.loadPlugin(origin, "_eglRendererPlugin"))
    gl = next((line.split("=", 1)[1].strip() for line in said.splitlines() if line.startswith("GL_RENDERER=")), None)
    if plugin < 0 or gl is None:
        raise RendererError(NO_EGL)
    return gl


@functools.lru_cache(maxsize=1)
def egl_renderer() -> str | None:
    """This machine's GL renderer under EGL, probed once a process in a client of its own; None where EGL cannot
    load."""
    from workbench.bullet import connect

    bc = connect()
    try:
        return load_egl(bc)
    except RendererError:
        return None
    finally:
        _captured(bc.disconnect)


def resolve(name: str, resolution: tuple[int, int]) -> str:
    """'tiny' or 'egl' for a requested renderer at a frame size. `auto`: EGL from EGL_FROM_PIXELS where it loads,
    TinyRenderer otherwise (saying so once); `egl` where it cannot load: RendererError."""
    if name not in RENDERERS:
        raise WorkbenchError(f"unknown renderer {name!r}: one of {', '.join(RENDERERS)}")
    if name == "tiny":
        return "tiny"
    if name == "egl":
        if egl_renderer() is None:
            raise RendererError(NO_EGL)
        return "egl"
    if resolution[0] * resolution[1] < EGL_FROM_PIXELS:
        return "tiny"
    if egl_renderer() is None:
        _warn_once("renderer auto: EGL does not load here, so TinyRenderer draws the frames")
        return "tiny"
    return "egl"


@functools.lru_cache(maxsize=None)
def _warn_once(text: str) -> None:
    warnings.warn(text, stacklevel=3)


def header_record(renderer: str) -> dict:
    """What env_kwargs say of a resolved renderer: its PyBullet name, and for EGL the GL stack that drew."""
    return {"renderer": HEADER[renderer]} | ({"gl_renderer": egl_renderer()} if renderer == "egl" else {})


def of_header(env_kwargs: dict) -> str:
    """'tiny' or 'egl' from a dataset's env_kwargs (a file from before the choice is TinyRenderer's)."""
    named = env_kwargs.get("renderer", HEADER["tiny"])
    return next((k for k, v in HEADER.items() if v == named), "tiny")


def drawn_by(head: dict) -> str:
    """The renderer a collection header names, with its GL stack ('tiny', 'egl (llvmpipe ...)')."""
    import json

    try:
        env = json.loads(head.get("env_args", "{}")).get("env_kwargs", {})
    except (json.JSONDecodeError, AttributeError, TypeError):
        return "tiny"
    return of_header(env) + (f" ({env['gl_renderer']})" if env.get("gl_renderer") else "")


def mix_refused(theirs: dict, mine: dict) -> str:
    """'' where two headers name one renderer; else the clause a refusal adds: a dataset is drawn by one."""
    a, b = drawn_by(theirs), drawn_by(mine)
    return "" if a == b else f" (its frames are drawn by {a}, this run's would be by {b}: a dataset has one renderer)"


def mismatch(trained: str | None, scored: str, allow: bool, flag: str = "--allow-renderer-mismatch") -> dict | None:
    """None where a model trained on `trained`'s frames is scored on `scored`'s; otherwise the record that marks
    the results when `allow`, and a one-line refusal when not (its frames are out of distribution)."""
    trained = trained or "tiny"
    if trained == scored:
        return None
    if not allow:
        raise WorkbenchError(f"the model was trained on {trained} frames and would be scored on {scored} frames: "
                             f"the two renderers draw different images, so the frames are out of distribution "
                             f"(pass {flag} to score it anyway, marked in the results)")
    return {"trained": trained, "scored": scored}
