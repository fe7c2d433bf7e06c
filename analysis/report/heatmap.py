"""`workbench heatmap`: the paper's failure analysis (Fig. 5) over the table.

A plan view of the table: cells by target position coloured by success rate at each radius and
annotated with their counts, each sample's error drawn as an arrow from target to predicted TCP, and
every camera the model saw with its position and line of sight, so regions where depth is ambiguous from
one view show (and, with more views, whether they shrink: `heatmap_panels`, one panel a model).
"""
from __future__ import annotations

import functools
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from workbench.analysis.eval.results import load_results
from workbench.errors import WorkbenchError
from workbench.paths import require_writable

if TYPE_CHECKING:                    # matplotlib is imported where a figure is drawn, not at import
    from matplotlib.image import AxesImage

X_RANGE, Y_RANGE = (0.0, 0.55), (-0.40, 0.40)      # metres: what is drawn, the table and the cameras on it
CAMERA_COLOURS = ("purple", "#0a7d6e", "#c05a00", "#555")
TARGET_REGIONS = ("pour_target", "spoon", "stir_cup")   # where the tasks' targets stand (catalogue regions)


@functools.lru_cache(maxsize=1)
def target_extent() -> tuple[tuple[float, float], tuple[float, float]]:
    """The table x and y ranges the tasks' targets can take (the catalogue's annulus sectors, to the next cm):
    the cells cover that region, so each holds targets (a grid over the whole table leaves most cells empty).
    Read once a process: every panel asks for its grid several times, and the catalogue is a TOML file."""
    import math

    from workbench.scenes.catalogue import load_catalogue

    regions = [load_catalogue().regions[r] for r in TARGET_REGIONS]
    x_lo = min(r.radius[0] * math.cos(math.radians(max(abs(b) for b in r.bearing))) for r in regions)
    x_hi = max(r.radius[1] for r in regions)
    y_hi = max(r.radius[1] * math.sin(math.radians(max(abs(b) for b in r.bearing))) for r in regions)
    return (math.floor(100 * x_lo) / 100, math.ceil(100 * x_hi) / 100), (-math.ceil(100 * y_hi) / 100,
                                                                          math.ceil(100 * y_hi) / 100)


def cell_edges(cells: int) -> tuple[np.ndarray, np.ndarray]:
    """The grid's edges along table x and y: one grid for every model, so their cells line up."""
    xr, yr = target_extent()
    return np.linspace(*xr, cells + 1), np.linspace(*yr, cells + 1)


def cell_of(targets: np.ndarray, cells: int) -> np.ndarray:
    """(N, 2) cell (i along x, j along y) of each target; -1 outside the grid."""
    xe, ye = cell_edges(cells)
    out = np.full((len(targets), 2), -1, dtype=int)
    if not len(targets):
        return out
    i = np.searchsorted(xe, targets[:, 0], side="right") - 1
    j = np.searchsorted(ye, targets[:, 1], side="right") - 1
    inside = (i >= 0) & (i < cells) & (j >= 0) & (j < cells)
    out[inside] = np.c_[i, j][inside]
    return out


def result_cameras(res: dict) -> list[dict]:
    """The cameras a results file's model saw (an older file: its one camera)."""
    cams = res.get("cameras")
    if cams:
        return list(cams)
    return [res["camera"]] if res.get("camera") else []


COUNT_GID = "cell-count"           # the gid of every cell's count text, so a figure's counts can be found and fitted
MARKER_Z, ARROW_Z, CAMERA_Z, COUNT_Z = 3, 4, 5, 6     # counts on top: neither a marker nor an arrow hides one
ZOOM_MARGIN = 0.03                                    # metres around the cells of a zoomed panel


def cell_rates(targets: np.ndarray, ok: np.ndarray, cells: int) -> tuple[np.ndarray, dict[tuple[int, int], tuple[int, int]]]:
    """The grid of success rates (NaN: no target) and each non-empty cell's (successes, tries)."""
    where = cell_of(targets, cells)
    grid = np.full((cells, cells), np.nan)
    counts = {}
    for i in range(cells):
        for j in range(cells):
            m = (where[:, 0] == i) & (where[:, 1] == j)
            if m.any():
                grid[i, j] = ok[m].mean()
                counts[i, j] = (int(ok[m].sum()), int(m.sum()))
    return grid, counts


def draw_counts(ax, counts: dict[tuple[int, int], tuple[int, int]], cells: int, fontsize: float = 8) -> None:
    """Each cell's k/n in its far-left corner (as drawn: +y is left), on an opaque box above markers and arrows,
    so the targets at the cell's centre stay visible and the count stays readable."""
    xe, ye = cell_edges(cells)
    pad_y, pad_x = 0.06 * (ye[1] - ye[0]), 0.08 * (xe[1] - xe[0])
    for (i, j), (k, n) in counts.items():
        ax.text(ye[j + 1] - pad_y, xe[i + 1] - pad_x, f"{k}/{n}", ha="left", va="top", fontsize=fontsize,
                color="black", zorder=COUNT_Z, gid=COUNT_GID, clip_on=True,
                bbox=dict(boxstyle="square,pad=0.1", fc="white", ec="none", alpha=0.9))


def draw_errors(ax, samples: list[dict], targets: np.ndarray, radius: str) -> None:
    """Each sample's error, target -> predicted TCP, as an arrow that reaches its tip (no shrink: a 1 cm error is a
    few pixels) with a filled head; misses red and bolder, over small translucent target dots."""
    preds = np.array([s["pred_tcp_xyz"] for s in samples]) if samples else np.zeros((0, 3))
    for s, t, p in zip(samples, targets, preds):
        hit = bool(s["success"][radius])
        ax.annotate("", xy=(p[1], p[0]), xytext=(t[1], t[0]), zorder=ARROW_Z,
                    arrowprops=dict(arrowstyle="-|>", color="#1f4e9c" if hit else "#c00020", lw=1.1 if hit else 1.6,
                                    mutation_scale=9 if hit else 11, shrinkA=0, shrinkB=0, alpha=0.85 if hit else 1.0))
    ax.scatter(targets[:, 1], targets[:, 0], s=5, c="k", alpha=0.5, lw=0, zorder=MARKER_Z, label="target")


def draw_outcomes(ax, targets: np.ndarray, ok: np.ndarray) -> None:
    """Each target a small dot: dark a hit, red a miss (translucent, under the counts)."""
    hit = ok.astype(bool)
    ax.scatter(targets[hit, 1], targets[hit, 0], s=5, c="#222", alpha=0.5, lw=0, zorder=MARKER_Z, label="hit")
    ax.scatter(targets[~hit, 1], targets[~hit, 0], s=9, c="#d00020", alpha=0.8, lw=0, zorder=MARKER_Z, label="miss")


def set_view(ax, cells: int, zoom: bool) -> None:
    """The plan view's limits: the whole drawing (table, arm base, cameras), or with `zoom` the cells alone, so a
    panel with no camera to show is sized to its grid rather than to empty table."""
    if zoom:
        xe, ye = cell_edges(cells)
        ax.set_xlim(ye[-1] + ZOOM_MARGIN, ye[0] - ZOOM_MARGIN)
        ax.set_ylim(xe[0] - ZOOM_MARGIN, xe[-1] + ZOOM_MARGIN)
    else:
        ax.set_xlim(Y_RANGE[1], Y_RANGE[0])
        ax.set_ylim(X_RANGE[0] - 0.06, X_RANGE[1])
    ax.set_aspect("equal")


def draw_panel(ax, samples: list[dict], radius: str, cells: int, cameras: list[dict], title: str,
               arrows: bool = True, zoom: bool = False, labels: tuple[bool, bool] = (True, True)) -> AxesImage:
    """One plan view: cells coloured by success rate at `radius` with their counts, arrows target -> prediction
    (or, without `arrows`, each target a dot: dark a hit, red a miss), cameras; `labels`: (x, y) axis labels, off
    for inner panels of a grid so they do not run into their neighbours."""
    import matplotlib.pyplot as plt

    targets = np.array([s["target_xyz"] for s in samples]) if samples else np.zeros((0, 3))
    ok = np.array([s["success"][radius] for s in samples], dtype=float)
    xe, ye = cell_edges(cells)
    grid, counts = cell_rates(targets, ok, cells)
    # plan view: the arm faces +x, drawn upwards; +y to the left as seen from behind the arm
    im = ax.pcolormesh(ye, xe, grid, cmap="RdYlGn", vmin=0, vmax=1, shading="flat", alpha=0.8)
    draw_counts(ax, counts, cells)
    if arrows:
        draw_errors(ax, samples, targets, radius)
    else:
        draw_outcomes(ax, targets, ok)
    if not zoom:
        ax.add_patch(plt.Circle((0, 0), 0.045, color="#333", zorder=MARKER_Z))
        ax.text(-0.055, 0, "arm base", ha="left", va="center", fontsize=8)      # beside it, not on it
    for cam, colour in zip(cameras, CAMERA_COLOURS):
        draw_camera(ax, cam, colour)
    set_view(ax, cells, zoom)
    if labels[0]:
        ax.set_xlabel("table y (m)")
    if labels[1]:
        ax.set_ylabel("table x (m), forward from the arm")
    ax.set_title(title, fontsize=9)
    return im


def fit_counts(fig, cells: int, min_size: float = 5.0) -> None:
    """Shrink each count text to fit inside its cell as laid out, so neighbouring counts never overlap. Lays the
    figure out once and keeps that layout (the counts' sizes move no panel), so saving it does not lay it out again."""
    renderer = fig.canvas.get_renderer()
    engine = fig.get_layout_engine()
    if engine is not None:
        engine.execute(fig)
    fig.set_layout_engine("none")
    for ax in fig.axes:
        ax.apply_aspect()                      # where an equal-aspect panel's box ends up once drawn
    xe, ye = cell_edges(cells)
    for ax in fig.axes:
        texts = [t for t in ax.texts if t.get_gid() == COUNT_GID]
        if not texts:
            continue
        (x0, y0), (x1, y1) = ax.transData.transform([(ye[0], xe[0]), (ye[1], xe[1])])
        width, height = 0.88 * abs(x1 - x0), 0.9 * abs(y1 - y0)
        for t in texts:
            box = t.get_window_extent(renderer)
            scale = min(1.0, width / max(box.width, 1e-9), height / max(box.height, 1e-9))
            if scale < 1.0:                    # a text's extent scales with its font size
                t.set_fontsize(max(min_size, np.floor(2 * t.get_fontsize() * scale) / 2))


def draw_camera(ax, cam: dict, colour: str) -> None:
    """A camera's place (clipped to the drawing) and its line of sight across the table, eye to target and on.
    A camera looking straight down is a ring around the point below it: it sees no line along the table."""
    ex, ey, ez = cam["eye"]
    tx, ty, _ = cam["target"]
    name = cam.get("name", "camera")
    cx, cy = np.clip(ex, *X_RANGE), np.clip(ey, *Y_RANGE)
    d = np.array([tx - ex, ty - ey])
    if np.linalg.norm(d) < 1e-6:
        ax.scatter([ey], [ex], marker="o", s=220, facecolors="none", edgecolors=colour, lw=2, zorder=CAMERA_Z)
        ax.text(ey, X_RANGE[1] - 0.01, f"{name}: above ({ex:.2f}, {ey:.2f}), z={ez:.2f}, looking down", color=colour,
                fontsize=7, ha="center", va="top")
        return
    d /= np.linalg.norm(d)
    far = np.array([tx, ty]) + 0.35 * d                          # the line of sight, on past the target
    ax.plot([cy, far[1]], [cx, far[0]], color=colour, lw=1.2, ls="--", zorder=CAMERA_Z)
    ax.annotate("", xy=(ty, tx), xytext=(cy, cx), arrowprops=dict(arrowstyle="-|>", color=colour, lw=2), zorder=CAMERA_Z)
    ax.scatter([cy], [cx], marker="s", s=80, c=colour, zorder=CAMERA_Z)
    ax.text(cy, cx - 0.03, f"{name}\n(eye {ex:.2f}, {ey:.2f}, {ez:.2f})", color=colour, fontsize=7, va="top",
            ha="left" if cy > 0 else "right")


def model_name(res: dict) -> str:
    """What a results file's model is: its run folder (the checkpoint's last two folders), variant, backbone, views."""
    m = res["model"]
    views = "+".join(m.get("cameras") or ["agentview"]) + (" + depth" if m.get("depth") else "")
    run = "/".join(Path(str(res.get("checkpoint") or "")).parent.parts[-2:])
    kind = f"{m.get('variant', '?')} / {m.get('backbone', '?')}, {views}"
    return f"{run} ({kind})" if run else kind


def data_name(res: dict) -> str:
    """What a results file was scored on: the dataset file's stem, its split, the scene types its samples hold, n."""
    scenes = sorted({s.get("scene", "?") for s in res["samples"]}) or [res.get("scenes", "?")]
    demos = len({s["demo"] for s in res["samples"]})
    runs = f" x {len(res['samples']) // demos} runs" if demos and len(res["samples"]) > demos else ""
    return f"{Path(str(res['dataset'])).stem} ({res['split']} split, {'+'.join(scenes)} scenes, n={demos}{runs})"


def heatmap(results_path: Path, out: Path, cells: int = 5, label: str | None = None, data: str | None = None) -> Path:
    """The failure heatmap of one results file as a PNG, titled with the model and the data (`label`, `data`:
    words put before them, e.g. "the quickstart's MSRnet", "its held-out set"); a file with no samples, or an
    `out` this user cannot write, is refused before anything is drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    res = load_results(results_path)
    samples = res["samples"]
    if not samples:
        raise WorkbenchError(f"{results_path}: holds no samples, so there is no heatmap to draw")
    out = Path(out)
    require_writable(out.parent, out)
    radii = [f"{r:g}" for r in res["radii_cm"]]
    fig, axes = plt.subplots(1, len(radii), figsize=(7.2 * len(radii), 6.6), squeeze=False, layout="constrained")
    for col, (ax, r) in enumerate(zip(axes[0], radii)):
        rate = 100 * np.mean([s["success"][r] for s in samples])
        im = draw_panel(ax, samples, r, cells, result_cameras(res),
                        f"Pre-rate({r} cm) {rate:.1f}%: k/n per target cell\n"
                        "arrows: target -> predicted TCP (blue: hit, red: miss)", labels=(True, col == 0))
    fig.colorbar(im, ax=axes.ravel().tolist(), shrink=0.8, aspect=30, label="success rate in the cell")
    model = f"{label}: {model_name(res)}" if label else model_name(res)
    where = f"{data}: {data_name(res)}" if data else data_name(res)
    fig.suptitle(f"Failure heatmap of {model}\non {where}", fontsize=11)
    fit_counts(fig, cells)
    try:
        fig.savefig(out, dpi=110)
    except OSError as exc:
        raise WorkbenchError(f"{out}: cannot write ({exc.strerror or type(exc).__name__})") from None
    finally:
        plt.close(fig)
    return out


PANELS_PER_ROW = 3                 # models side by side in one row of `heatmap_panels`; more wrap onto the next


def panel_title(res: dict, label: str, radius: str) -> str:
    """A panel's title: the model's label, its rate at `radius`, its test demos (and runs pooled)."""
    ok = [s["success"][radius] for s in res["samples"]]
    demos = len({s["demo"] for s in res["samples"]})
    runs = f" x {len(ok) // demos} runs" if demos and len(ok) > demos else ""
    return f"{label}\nPre-rate({radius} cm) {100 * np.mean(ok):.1f}% (n={demos}{runs})"


def heatmap_panels(results: list[dict], labels: list[str], out: Path, radii: tuple[str, ...] = ("2.25", "4.5"),
                   cells: int = 5) -> Path:
    """One panel per model and radius, all on the same grid, each with the cameras it saw: a radius's models fill
    rows of at most PANELS_PER_ROW (so each panel, and its cells' counts, stays large enough to read)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    per_row = min(PANELS_PER_ROW, len(results))
    rows_per_radius = -(-len(results) // per_row)
    nrows = rows_per_radius * len(radii)
    fig = plt.figure(figsize=(6.0 * per_row, 5.0 * nrows), layout="constrained")
    grid = fig.add_gridspec(nrows, per_row)
    im = None
    for ri, r in enumerate(radii):
        for k, (res, label) in enumerate(zip(results, labels)):        # a part-filled row leaves its last cells empty
            row, col = ri * rows_per_radius + k // per_row, k % per_row
            im = draw_panel(fig.add_subplot(grid[row, col]), res["samples"], r, cells, result_cameras(res),
                            panel_title(res, label, r), arrows=False, labels=(row == nrows - 1, col == 0))
    if im is not None:
        fig.colorbar(im, ax=list(fig.axes), shrink=0.6, aspect=40, label="success rate in the cell")
    fig.suptitle(f"Where each model fails, on the same test demos and cells: {data_name(results[0])}\n"
                 "k/n: the cell's hits of its tries; red dots: misses; dashed: each camera's line of sight", fontsize=12)
    fit_counts(fig, cells)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out
