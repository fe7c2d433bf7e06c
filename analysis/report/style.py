"""What the figures share, so that one series looks the same in every figure: the palette, and a rate with its 95%
interval as a bar's (or a point's) height and its error bar's reach below and above."""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

# blue, orange, green, purple, red, grey: the first series of every figure blue, the second orange, ...
PALETTE = ("#2c6fbb", "#d9730d", "#4a9d5b", "#8e44ad", "#c0392b", "#7f7f7f")


def percent_bars(values: Sequence[dict | None], key: str = "rate") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each value's `key` (a rate, or a paired difference's "diff") in %, with its interval's distances below and
    above: NaN for all three where the value is missing (no bar), NaN distances where it has no interval (no error
    bar), never negative."""
    mid, below, above = [], [], []
    for v in values:
        m = None if not v else v.get(key)
        ci = v.get("ci95") if v and m is not None else None
        mid.append(np.nan if m is None else 100 * m)
        below.append(np.nan if not ci else max(0.0, 100 * (m - ci[0])))
        above.append(np.nan if not ci else max(0.0, 100 * (ci[1] - m)))
    return np.array(mid, dtype=float), np.array(below, dtype=float), np.array(above, dtype=float)
