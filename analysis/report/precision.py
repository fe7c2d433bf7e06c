"""The fp32/bf16 training-seed spread as a figure: each training seed's rate at each precision with its 95% Wilson
interval, beside the precision's pooled rate, so a difference between precisions reads against the spread between
seeds of one precision (docs/results.md, "bfloat16 against fp32")."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from workbench.analysis.report.style import PALETTE
from workbench.rates import wilson

PRECISION_COLOURS = dict(zip(("fp32", "bf16"), PALETTE))
Row = tuple[str, str, int, int, int]          # (label, e.g. "Pre-rate(4.5)"; precision; seed; k; n)


def _grouped(rows: list[Row]) -> dict[str, dict[str, list[tuple[int, int, int]]]]:
    """label -> precision -> [(seed, k, n)], each in the rows' order."""
    out: dict[str, dict[str, list[tuple[int, int, int]]]] = {}
    for label, precision, seed, k, n in rows:
        out.setdefault(label, {}).setdefault(precision, []).append((int(seed), int(k), int(n)))
    return out


def _seed_points(ax, x0: float, runs: list[tuple[int, int, int]], colour: str) -> list[float]:
    """One precision's seeds side by side from x0, each its rate and 95% interval; their x positions."""
    xs = []
    for i, (seed, k, n) in enumerate(runs):
        lo, hi = wilson(k, n)
        r = k / n
        x = x0 + 0.25 * i
        ax.errorbar([x], [100 * r], yerr=[[100 * (r - lo)], [100 * (hi - r)]], marker="o", capsize=3, color=colour)
        ax.annotate(f"seed {seed}\n{100 * r:.1f}", (x, 100 * hi), textcoords="offset points", xytext=(0, 3),
                    ha="center", va="bottom", fontsize=7, bbox=dict(fc="white", ec="none", alpha=0.8, pad=0.5))
        xs.append(x)
    return xs


def plot_precision_seeds(rows: list[Row], out: Path, data: str = "") -> Path:
    """A panel per label (rate): each precision's training seeds with 95% Wilson intervals and, dashed across them,
    the precision's rate pooled over its seeds."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = _grouped(rows)
    fig, axes = plt.subplots(1, len(groups), figsize=(4.6 * len(groups), 4.2), squeeze=False, layout="constrained")
    for ax, (label, by_precision) in zip(axes[0], groups.items()):
        ticks, names, lows = [], [], []
        for j, (precision, runs) in enumerate(by_precision.items()):
            colour = PRECISION_COLOURS.get(precision, "#555")
            xs = _seed_points(ax, float(j), runs, colour)
            pooled = sum(k for _, k, _ in runs) / sum(n for _, _, n in runs)
            ax.hlines(100 * pooled, xs[0] - 0.12, xs[-1] + 0.12, color=colour, ls="--", lw=1,
                      label=f"{precision}: {100 * pooled:.1f}% over {len(runs)} seeds")
            ticks.append(float(np.mean(xs)))
            names.append(precision)
            lows += [100 * wilson(k, n)[0] for _, k, n in runs]
        ax.set_xticks(ticks, names)
        ax.set_xlim(-0.4, len(by_precision) - 0.35)
        ax.set_ylim(max(0.0, min(lows) - 10), 104)
        ax.set_yticks([t for t in ax.get_yticks() if t <= 100])
        ax.set_ylabel(f"{label} %, 95% Wilson interval")
        ax.set_title(label, fontsize=10)
        ax.grid(axis="y", alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    n = sorted({r[4] for r in rows})
    fig.suptitle(f"fp32 against bf16 training: the rate of each training seed (n = {'/'.join(map(str, n))} a run)"
                 + (f"\n{data}" if data else ""), fontsize=10)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
