"""Where on the table a model fails: its misses in each cell of the heatmap grid, its worst cells, whether its
training seeds fail in the same cells, and its error along and across a camera's line of sight.

The paper's failure analysis (IV, Fig. 5) finds table cells where its one camera cannot place the cup: two
positions along the camera's line of sight look alike. These statistics measure that region instead of reading
it off a heatmap (the views study, analysis/views.py).
"""
from __future__ import annotations

from typing import cast

import numpy as np

from workbench.analysis.report.heatmap import cell_of
from workbench.tasks import PAPER_RADIUS_KEYS

RADIUS = PAPER_RADIUS_KEYS[-1]   # the paper's tighter radius (2.25 cm): where one camera's failure shows
CELLS = 5                      # the heatmap grid (5 x 5 over the table)
WORST_CELLS = 3                # how many of a model's worst cells are scored
MIN_CELL_N = 5                 # a cell needs this many test demos to be called a worst cell
AGREEMENT_MIN_N = 20           # cells of at least this many demos enter the seeds' agreement on where misses are


def cell_misses(results: dict, radius: str = RADIUS, min_n: int = MIN_CELL_N,
                cells: int = CELLS) -> dict[tuple[int, int], tuple[int, int]]:
    """(misses, demos) of each cell of the grid that holds at least `min_n` test demos."""
    samples = results["samples"]
    where = cell_of(np.array([s["target_xyz"] for s in samples]), cells)
    miss = np.array([not s["success"][radius] for s in samples])
    out = {}
    for cell in sorted({(int(w[0]), int(w[1])) for w in where if w[0] >= 0}):      # plain ints: they go into JSON
        m = (where[:, 0] == cell[0]) & (where[:, 1] == cell[1])
        if m.sum() >= min_n:
            out[cell] = (int(miss[m].sum()), int(m.sum()))
    return out


def worst_cells(results: dict, radius: str = RADIUS, k: int = WORST_CELLS, min_n: int = MIN_CELL_N,
                cells: int = CELLS) -> list[tuple[int, int]]:
    """The `k` cells where this model misses most often (ties: more misses first), of those with `min_n` demos."""
    stats = sorted((-miss / n, -miss, cell) for cell, (miss, n) in cell_misses(results, radius, min_n, cells).items())
    return [c for _, _, c in stats[:k]]


def misses_in(results: dict, chosen: list[tuple[int, int]], radius: str = RADIUS, cells: int = CELLS) -> tuple[int, int]:
    """(misses, demos) of a model in the given cells."""
    counts = cell_misses(results, radius, 1, cells)
    # tuple(): cells given as lists (as JSON holds them) count too; cast: mypy's tuple() of a pair loses its length
    inside = [counts.get(cast("tuple[int, int]", c), (0, 0)) for c in set(map(tuple, chosen))]
    return sum(m for m, _ in inside), sum(n for _, n in inside)


def seed_agreement(runs_m: list[dict], radius: str = RADIUS) -> float | None:
    """Whether a model's failures have a place: the mean, over pairs of training seeds, of the correlation
    between their cells' miss rates (the same test demos). Near 1, every seed fails in the same cells (a
    failure region); near 0, where a run misses is its own draw, and "its worst cells" name no region."""
    if len(runs_m) < 2:
        return None
    grids = [{c: miss / n for c, (miss, n) in cell_misses(r, radius, AGREEMENT_MIN_N).items()} for r in runs_m]
    shared = sorted(set.intersection(*(set(g) for g in grids)))
    rs = []
    for a in range(len(grids)):
        for b in range(a + 1, len(grids)):
            x, y = np.array([grids[a][c] for c in shared]), np.array([grids[b][c] for c in shared])
            if len(shared) > 2 and x.std() > 0 and y.std() > 0:
                rs.append(float(np.corrcoef(x, y)[0, 1]))
    return float(np.mean(rs)) if rs else None


def sight_errors(results: dict, eye_xy: np.ndarray) -> dict[str, float]:
    """The paper's account of one camera's failure, measured: the RMS of each prediction's table-plane error
    (cm) along the line of sight from the camera (its eye's ground point to the target) and across it. Two cup
    positions that look alike from a camera lie along its line of sight, so a model that fails that way errs
    along it more than across; a crossing view should shrink the along part most."""
    t = np.array([s["target_xyz"][:2] for s in results["samples"]], dtype=float)
    e = np.array([s["pred_tcp_xyz"][:2] for s in results["samples"]], dtype=float) - t
    u = (t - eye_xy) / np.linalg.norm(t - eye_xy, axis=1, keepdims=True)
    along, across = (e * u).sum(1), e[:, 0] * -u[:, 1] + e[:, 1] * u[:, 0]
    return {"along_cm": float(100 * np.sqrt((along ** 2).mean())), "across_cm": float(100 * np.sqrt((across ** 2).mean()))}
