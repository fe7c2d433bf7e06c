"""`workbench heatmap`: the paper's failure analysis (Fig. 5) over the table.

A plan view of the table: cells by target position coloured by success rate at each radius and
annotated with their counts, each sample's error drawn as an arrow from target to predicted TCP, and
the camera's position and viewing direction, so regions where depth is ambiguous from one view show.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from workbench.analysis.evaluate import load_results

X_RANGE, Y_RANGE = (0.05, 0.55), (-0.40, 0.40)     # metres: the reachable table and the camera


def heatmap(results_path: Path, out: Path, cells: int = 5) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    res = load_results(results_path)
    samples = res["samples"]
    radii = [f"{r:g}" for r in res["radii_cm"]]
    targets = np.array([s["target_xyz"] for s in samples]) if samples else np.zeros((0, 3))
    preds = np.array([s["pred_tcp_xyz"] for s in samples]) if samples else np.zeros((0, 3))
    xe = np.linspace(*X_RANGE, cells + 1)
    ye = np.linspace(*Y_RANGE, cells + 1)
    fig, axes = plt.subplots(1, len(radii), figsize=(6.2 * len(radii), 6.0), squeeze=False)
    cam = res.get("camera")
    for ax, r in zip(axes[0], radii):
        ok = np.array([s["success"][r] for s in samples], dtype=float)
        grid = np.full((cells, cells), np.nan)
        for i in range(cells):
            for j in range(cells):
                m = ((targets[:, 0] >= xe[i]) & (targets[:, 0] < xe[i + 1]) & (targets[:, 1] >= ye[j])
                     & (targets[:, 1] < ye[j + 1])) if len(targets) else np.zeros(0, bool)
                if m.any():
                    grid[i, j] = ok[m].mean()
                    ax.text((ye[j] + ye[j + 1]) / 2, (xe[i] + xe[i + 1]) / 2, f"{int(ok[m].sum())}/{int(m.sum())}",
                            ha="center", va="center", fontsize=9, color="black")
        # plan view: the arm faces +x, drawn upwards; +y to the left as seen from behind the arm
        im = ax.pcolormesh(ye, xe, grid, cmap="RdYlGn", vmin=0, vmax=1, shading="flat", alpha=0.8)
        for s, t, p in zip(samples, targets, preds):
            ax.annotate("", xy=(p[1], p[0]), xytext=(t[1], t[0]),
                        arrowprops=dict(arrowstyle="->", color="#1f4e9c" if s["success"][r] else "#b00020", lw=1.0))
        ax.scatter(targets[:, 1], targets[:, 0], s=10, c="k", zorder=3, label="target")
        ax.add_patch(plt.Circle((0, 0), 0.045, color="#333", zorder=3))
        ax.text(0, -0.02, "arm base", ha="center", va="top", fontsize=8)
        if cam:
            ex, ey = cam["eye"][0], cam["eye"][1]
            tx, ty = cam["target"][0], cam["target"][1]
            cx, cy = np.clip(ex, *X_RANGE), np.clip(ey, *Y_RANGE)
            ax.annotate("", xy=(ty, tx), xytext=(cy, cx), arrowprops=dict(arrowstyle="-|>", color="purple", lw=2))
            ax.scatter([cy], [cx], marker="s", s=80, c="purple", zorder=4)
            ax.text(cy, cx, f"camera (eye x={ex:.2f}, y={ey:.2f}, z={cam['eye'][2]:.2f})  ", color="purple",
                    fontsize=8, va="center", ha="left" if cy > 0 else "right")
        ax.set_xlim(Y_RANGE[1], Y_RANGE[0])
        ax.set_ylim(X_RANGE[0] - 0.06, X_RANGE[1])
        ax.set_aspect("equal")
        ax.set_xlabel("table y (m)")
        ax.set_ylabel("table x (m), forward from the arm")
        ax.set_title(f"Pre-rate({r} cm) per target cell\narrows: target -> predicted TCP (red: miss)", fontsize=10)
        fig.colorbar(im, ax=ax, fraction=0.04, label="success rate")
    n = len(samples)
    fig.suptitle(f"{res['model']['variant']} / {res['model']['backbone']} on {res['split']} "
                 f"({res['scenes']} scenes, n={n})", fontsize=11)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out
