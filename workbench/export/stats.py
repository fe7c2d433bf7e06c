"""Feature statistics as LeRobot's compute_stats makes them: per episode min, max, mean, std (population), count
and the quantiles q01, q10, q50, q90, q99 of every numeric feature; of a camera per channel over sampled frames,
scaled to [0, 1], shaped (3, 1, 1), `count` the frames sampled; aggregated over episodes by count-weighted mean and
(parallel) variance, the quantiles count-weighted as LeRobot's releases aggregate them."""
from __future__ import annotations

import numpy as np

QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
STATS = ("min", "max", "mean", "std", "count", *(f"q{int(q * 100):02d}" for q in QUANTILES))
DOWNSAMPLE_FROM = 300            # LeRobot strides frames whose longer side reaches this to about 150 pixels


def _quantiles(x: np.ndarray) -> dict[str, np.ndarray]:
    if len(x) < 2:
        return {f"q{int(q * 100):02d}": x.mean(0) for q in QUANTILES}
    return {f"q{int(q * 100):02d}": np.quantile(x, q, axis=0) for q in QUANTILES}


def numeric(values: np.ndarray) -> dict[str, list]:
    """An (N,) or (N, D) feature: each statistic as a list of D (1 for a scalar)."""
    x = np.asarray(values, dtype=np.float64).reshape(len(values), -1)
    s = {"min": x.min(0), "max": x.max(0), "mean": x.mean(0), "std": x.std(0), **_quantiles(x)}
    return {k: v.tolist() for k, v in s.items()} | {"count": [len(x)]}


def sample_frames(n: int) -> np.ndarray:
    """Which of an episode's n frames the image statistics read (LeRobot's sample_indices)."""
    k = n if n < 100 else max(100, min(int(n ** 0.75), 10000))
    return np.round(np.linspace(0, n - 1, k)).astype(int)


def image(frames: np.ndarray, scale: float = 255.0) -> dict[str, list]:
    """Sampled (K, H, W, C) frames: per-channel statistics, shaped (C, 1, 1); colour divided by 255 into [0, 1], a
    depth map (scale 1) in its own unit."""
    h, w = frames.shape[1:3]
    if max(h, w) >= DOWNSAMPLE_FROM:
        f = max(1, int((w if w >= h else h) / 150))
        frames = frames[:, ::f, ::f]
    px = frames.reshape(-1, frames.shape[-1]).astype(np.float64) / scale
    s = {"min": px.min(0), "max": px.max(0), "mean": px.mean(0), "std": px.std(0), **_quantiles(px)}
    return {k: v.reshape(-1, 1, 1).tolist() for k, v in s.items()} | {"count": [len(frames)]}


def aggregate(episodes: list[dict[str, dict[str, list]]]) -> dict[str, dict[str, list]]:
    """The dataset's statistics from its episodes' (feature -> statistic -> values)."""
    out: dict[str, dict[str, list]] = {}
    for key in episodes[0]:
        per = [e[key] for e in episodes]
        c = np.array([p["count"][0] for p in per], dtype=np.float64)
        mean_i = np.array([p["mean"] for p in per], dtype=np.float64)
        w = c.reshape(-1, *([1] * (mean_i.ndim - 1)))
        total = c.sum()
        mean = (mean_i * w).sum(0) / total
        var = ((np.array([p["std"] for p in per]) ** 2 + (mean_i - mean) ** 2) * w).sum(0) / total
        r = {"min": np.min([p["min"] for p in per], 0).tolist(), "max": np.max([p["max"] for p in per], 0).tolist(),
             "mean": mean.tolist(), "std": np.sqrt(var).tolist(), "count": [int(total)]}
        for q in STATS[5:]:
            r[q] = ((np.array([p[q] for p in per]) * w).sum(0) / total).tolist()
        out[key] = r
    return out
