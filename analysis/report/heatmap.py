"""`workbench heatmap`: the paper's failure analysis (Fig. 5) over the table.

A plan view of the table: cells by target position coloured by success rate at each radius and
annotated with their counts, each sample's error drawn as an arrow from target to predicted TCP, and
every camera the model saw with its position and line of sight, so regions where depth is ambiguous from
one view show (and, with more views, whether they shrink: `heatmap_panels`, one panel a model).
"""
from __future__ import annotations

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


def target_extent() -> tuple[tuple[float, float], tuple[float, float]]:
    """The table x and y ranges the tasks' targets can take (the catalogue's annulus sectors, to the next cm):
    the cells cover that region, so each holds targets (a grid over the whole table leaves most cells empty)."""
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


def draw_panel(ax, samples: list[dict], radius: str, cells: int, cameras: list[dict], title: str,
               arrows: bool = True) -> AxesImage:
    """One plan view: cells coloured by success rate at `radius`, arrows target -> prediction (or, without
    `arrows`, each target a dot: dark a hit, red a miss), cameras."""
    import matplotlib.pyplot as plt

    targets = np.array([s["target_xyz"] for s in samples]) if samples else np.zeros((0, 3))
    ok = np.array([s["success"][radius] for s in samples], dtype=float)
    xe, ye = cell_edges(cells)
    where = cell_of(targets, cells)
    grid = np.full((cells, cells), np.nan)
    for i in range(cells):
        for j in range(cells):
            m = (where[:, 0] == i) & (where[:, 1] == j)
            if m.any():
                grid[i, j] = ok[m].mean()
                ax.text((ye[j] + ye[j + 1]) / 2, (xe[i] + xe[i + 1]) / 2, f"{int(ok[m].sum())}/{int(m.sum())}",
                        ha="center", va="center", fontsize=9, color="black", zorder=5,
                        bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.7))
    # plan view: the arm faces +x, drawn upwards; +y to the left as seen from behind the arm
    im = ax.pcolormesh(ye, xe, grid, cmap="RdYlGn", vmin=0, vmax=1, shading="flat", alpha=0.8)
    if arrows:
        preds = np.array([s["pred_tcp_xyz"] for s in samples]) if samples else np.zeros((0, 3))
        for s, t, p in zip(samples, targets, preds):
            ax.annotate("", xy=(p[1], p[0]), xytext=(t[1], t[0]),
                        arrowprops=dict(arrowstyle="->", color="#1f4e9c" if s["success"][radius] else "#b00020",
                                        lw=1.0))
        ax.scatter(targets[:, 1], targets[:, 0], s=10, c="k", zorder=3, label="target")
    else:
        hit = ok.astype(bool)
        ax.scatter(targets[hit, 1], targets[hit, 0], s=6, c="#222", zorder=3, label="hit")
        ax.scatter(targets[~hit, 1], targets[~hit, 0], s=9, c="#d00020", zorder=3, label="miss")
    ax.add_patch(plt.Circle((0, 0), 0.045, color="#333", zorder=3))
    ax.text(0, -0.02, "arm base", ha="center", va="top", fontsize=8)
    for cam, colour in zip(cameras, CAMERA_COLOURS):
        draw_camera(ax, cam, colour)
    ax.set_xlim(Y_RANGE[1], Y_RANGE[0])
    ax.set_ylim(X_RANGE[0] - 0.06, X_RANGE[1])
    ax.set_aspect("equal")
    ax.set_xlabel("table y (m)")
    ax.set_ylabel("table x (m), forward from the arm")
    ax.set_title(title, fontsize=10)
    return im


def draw_camera(ax, cam: dict, colour: str) -> None:
    """A camera's place (clipped to the drawing) and its line of sight across the table, eye to target and on.
    A camera looking straight down is a ring around the point below it: it sees no line along the table."""
    ex, ey, ez = cam["eye"]
    tx, ty, _ = cam["target"]
    name = cam.get("name", "camera")
    cx, cy = np.clip(ex, *X_RANGE), np.clip(ey, *Y_RANGE)
    d = np.array([tx - ex, ty - ey])
    if np.linalg.norm(d) < 1e-6:
        ax.scatter([ey], [ex], marker="o", s=220, facecolors="none", edgecolors=colour, lw=2, zorder=4)
        ax.text(ey, X_RANGE[1] - 0.01, f"{name}: above ({ex:.2f}, {ey:.2f}), z={ez:.2f}, looking down", color=colour,
                fontsize=7, ha="center", va="top")
        return
    d /= np.linalg.norm(d)
    far = np.array([tx, ty]) + 0.35 * d                          # the line of sight, on past the target
    ax.plot([cy, far[1]], [cx, far[0]], color=colour, lw=1.2, ls="--", zorder=4)
    ax.annotate("", xy=(ty, tx), xytext=(cy, cx), arrowprops=dict(arrowstyle="-|>", color=colour, lw=2), zorder=4)
    ax.scatter([cy], [cx], marker="s", s=80, c=colour, zorder=4)
    ax.text(cy, cx - 0.03, f"{name}\n(eye {ex:.2f}, {ey:.2f}, {ez:.2f})", color=colour, fontsize=7, va="top",
            ha="left" if cy > 0 else "right")


def heatmap(results_path: Path, out: Path, cells: int = 5) -> Path:
    """The failure heatmap of one results file as a PNG; a file with no samples, or an `out` this user cannot
    write, is refused before anything is drawn."""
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
    fig, axes = plt.subplots(1, len(radii), figsize=(6.2 * len(radii), 6.0), squeeze=False)
    for ax, r in zip(axes[0], radii):
        im = draw_panel(ax, samples, r, cells, result_cameras(res),
                        f"Pre-rate({r} cm) per target cell\narrows: target -> predicted TCP (red: miss)")
        fig.colorbar(im, ax=ax, fraction=0.04, label="success rate")
    m = res["model"]
    views = "+".join(m.get("cameras") or ["agentview"]) + (" + depth" if m.get("depth") else "")
    fig.suptitle(f"{m['variant']} / {m['backbone']} ({views}) on {res['split']} "
                 f"({res['scenes']} scenes, n={len(samples)})", fontsize=11)
    fig.tight_layout()
    try:
        fig.savefig(out, dpi=100)
    except OSError as exc:
        raise WorkbenchError(f"{out}: cannot write ({exc.strerror or type(exc).__name__})") from None
    finally:
        plt.close(fig)
    return out


def heatmap_panels(results: list[dict], labels: list[str], out: Path, radii: tuple[str, ...] = ("2.25", "4.5"),
                   cells: int = 5) -> Path:
    """One panel per model (columns) and radius (rows), all on the same grid, each with the cameras it saw."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(radii), len(results), figsize=(5.0 * len(results), 4.4 * len(radii)), squeeze=False)
    for row, r in enumerate(radii):
        for col, (res, label) in enumerate(zip(results, labels)):
            ok = [s["success"][r] for s in res["samples"]]
            demos = len({s["demo"] for s in res["samples"]})
            runs = f" x {len(ok) // demos} runs" if demos and len(ok) > demos else ""
            title = f"{label}\nPre-rate({r} cm) {100 * np.mean(ok):.1f}% (n={demos}{runs})"
            im = draw_panel(axes[row, col], res["samples"], r, cells, result_cameras(res), title, arrows=False)
    fig.colorbar(im, ax=axes.ravel().tolist(), fraction=0.015, label="success rate in the cell")
    fig.suptitle("Where each model fails, on the same test demos and cells (red dots: misses; dashed: each "
                 "camera's line of sight)", fontsize=12)
    fig.savefig(out, dpi=90, bbox_inches="tight")
    plt.close(fig)
    return out
