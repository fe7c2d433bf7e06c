"""Rates and differences over several training seeds, with both sources of chance in the interval.

Why: a paired McNemar test on one test set counts the test demos' chance only. At the `cpu` profile one
training run of MSRnet moves Pre-rate(2.25) by about ten points on its own (another seed, or a few pixels of
difference in the data), so two single runs can disagree on which variant is better while each comparison
looks significant. Training a variant with several seeds and resampling both the runs and the test demos
(a two-level bootstrap, as rliable does over runs) gives an interval that holds for the *recipe*, not one run
of it. The demos are resampled together for the two sides, so the pairing on the same test demos is kept.
"""
from __future__ import annotations

import numpy as np

from workbench.analysis.report.markdown import md_table
from workbench.analysis.stats.compare import check_same_test_set, describe_test_set
from workbench.errors import WorkbenchError

DRAWS = 10_000                 # bootstrap draws; the interval's ends move by well under a point between seeds
BOOTSTRAP_SEED = 0             # the same results give the same interval


def outcomes(runs: list[dict], radius: str) -> tuple[list[str], np.ndarray]:
    """(demos, successes): a (runs, demos) 0/1 matrix of several runs' results on the same test demos."""
    if not runs:
        raise WorkbenchError("no runs to pool")
    demos = sorted(s["demo"] for s in runs[0]["samples"])
    rows = []
    for i, res in enumerate(runs):
        by_demo = {s["demo"]: s for s in res["samples"]}
        if sorted(by_demo) != demos or len(by_demo) != len(res["samples"]):
            raise WorkbenchError(f"run {i + 1} of a pooled model was evaluated on other demos than run 1")
        rows.append([bool(by_demo[d]["success"][radius]) for d in demos])
    return demos, np.array(rows, dtype=float)


def _demo_weights(n: int, rng: np.random.Generator, draws: int) -> np.ndarray:
    """(draws, n) multiplicities of a resample of n demos, divided by n: a draw's rate is weights @ outcomes."""
    return rng.multinomial(n, np.full(n, 1.0 / n), size=draws) / n


def _run_mean(rates: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(draws,) the mean over a resample (with replacement) of the runs, from (draws, runs) rates."""
    k = rates.shape[1]
    pick = rng.integers(0, k, size=rates.shape)
    return np.take_along_axis(rates, pick, axis=1).mean(axis=1)


def seed_rate(runs: list[dict], radius: str, draws: int = DRAWS) -> dict:
    """Mean rate over the runs, each run's rate, their spread, and a 95% interval over runs and demos."""
    _, s = outcomes(runs, radius)
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    boot = _run_mean(_demo_weights(s.shape[1], rng, draws) @ s.T, rng)
    per_run = s.mean(axis=1)
    return {"rate": float(per_run.mean()), "per_seed": [float(r) for r in per_run],
            "sd": float(per_run.std(ddof=1)) if len(per_run) > 1 else None,
            "ci95": [float(np.quantile(boot, 0.025)), float(np.quantile(boot, 0.975))],
            "n": int(s.shape[1]), "seeds": int(s.shape[0])}


def seed_rea_rate(runs: list[dict]) -> dict:
    """Rea-rate over seeds: the mean of each run's rate (its interval: the runs' range)."""
    per = [r["overall"]["rea_rate"]["rate"] for r in runs]
    return {"rate": float(np.mean(per)), "ci95": [min(per), max(per)], "per_seed": per}


def seed_difference(runs_a: list[dict], runs_b: list[dict], radius: str, label_a: str = "A", label_b: str = "B",
                    draws: int = DRAWS) -> dict:
    """Mean rate of A's runs minus B's on the same test demos: each seed's difference, how many seeds favour A,
    and a 95% interval resampling A's runs, B's runs and (the same for both) the demos."""
    first = describe_test_set(runs_a[0])
    for label, runs in ((label_a, runs_a), (label_b, runs_b)):
        for i, r in enumerate(runs):
            check_same_test_set(first, describe_test_set(r), label_a, f"{label} (run {i + 1})")
    demos_a, sa = outcomes(runs_a, radius)
    demos_b, sb = outcomes(runs_b, radius)
    if demos_a != demos_b:
        raise WorkbenchError(f"{label_a} and {label_b} were evaluated on different demos")
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    w = _demo_weights(len(demos_a), rng, draws)
    boot = _run_mean(w @ sa.T, rng) - _run_mean(w @ sb.T, rng)
    ra, rb = sa.mean(axis=1), sb.mean(axis=1)
    k = min(len(ra), len(rb))
    per_seed = [float(x) for x in ra[:k] - rb[:k]]            # run i of each: the same training seed
    lo, hi = float(np.quantile(boot, 0.025)), float(np.quantile(boot, 0.975))
    return {"a": label_a, "b": label_b, "radius": radius, "n": len(demos_a), "seeds_a": len(ra), "seeds_b": len(rb),
            "rate_a": float(ra.mean()), "rate_b": float(rb.mean()), "diff": float(ra.mean() - rb.mean()),
            "ci95": [lo, hi], "per_seed_diff": per_seed, "seeds_favouring_a": sum(d > 0 for d in per_seed),
            "p_boot": float(min(1.0, 2 * min((boot <= 0).mean(), (boot >= 0).mean())))}


def format_seed_differences(rows: list[dict]) -> str:
    """Markdown: mean difference in points with its run-and-demo interval, and each seed's difference."""
    head = ["comparison", "seeds", "n demos", "rate A (%)", "rate B (%)", "difference (points) [95% CI, runs and demos]",
            "per seed (points)", "bootstrap p"]
    body = []
    for r in rows:
        lo, hi = r["ci95"]
        per = ", ".join(f"{100 * d:+.1f}" for d in r["per_seed_diff"])
        p = "<0.001" if r["p_boot"] < 0.001 else f"{r['p_boot']:.3f}"
        body.append([f"{r['a']} vs {r['b']} (r = {r['radius']} cm)", f"{r['seeds_a']} vs {r['seeds_b']}", str(r["n"]),
                     f"{100 * r['rate_a']:.1f}", f"{100 * r['rate_b']:.1f}",
                     f"{100 * r['diff']:+.1f} [{100 * lo:+.1f}, {100 * hi:+.1f}]", per, p])
    return md_table(head, body, "lrrrrrlr")


def pooled(runs: list[dict]) -> dict:
    """One results dict holding every run's samples (a heatmap cell's rate is then over all seeds' tries)."""
    return runs[0] | {"samples": [s for r in runs for s in r["samples"]]}
