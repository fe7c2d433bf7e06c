"""Rates with their uncertainty: every Pre-rate and Rea-rate comes with n and a 95% Wilson interval.

The paper tested on 30 demos and gave no error bars; at n = 30 a rate of 0.8 is [0.63, 0.90].
"""
from __future__ import annotations

import math

Z95 = 1.959963984540054


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for k successes in n trials (0..1); (0, 1) when n is 0.

    The bounds are exactly 0 at k = 0 and exactly 1 at k = n (the formula gives them only up to
    rounding, e.g. 5.6e-17), and always contain k / n, so a printed interval never excludes its rate.
    """
    if not 0 <= k <= n:
        raise ValueError(f"wilson: need 0 <= k <= n, got k={k}, n={n}")
    if n == 0:
        return 0.0, 1.0
    p = k / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    lo = 0.0 if k == 0 else min(p, max(0.0, centre - half))
    hi = 1.0 if k == n else max(p, min(1.0, centre + half))
    return lo, hi


def rate(flags) -> dict:
    """{"rate", "ci95", "k", "n"} of a list of booleans."""
    flags = [bool(f) for f in flags]
    return rate_counts(sum(flags), len(flags))


def rate_counts(k: int, n: int) -> dict:
    """{"rate", "ci95", "k", "n"} of k successes in n (the results files' rate, from its counts)."""
    lo, hi = wilson(k, n)
    return {"rate": (k / n) if n else None, "ci95": [lo, hi], "k": k, "n": n}


def percent_with_interval(r: dict | None) -> str:
    """A rate dict as the tables print it: "83.3 [65.3, 92.7]" (percent, 95% Wilson interval); "-" if none."""
    if r is None or r.get("rate") is None:
        return "-"
    return f"{100 * r['rate']:.1f} [{100 * r['ci95'][0]:.1f}, {100 * r['ci95'][1]:.1f}]"
