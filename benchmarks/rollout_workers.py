"""Rollout's episodes/s by where the episodes run: one process, a pool of N, and a local Ray of N CPUs, on one
machine in one run (interleaved over --rounds, medians), with the check that all give the same per_episode.
Targets: --workers 2 >= 1.7x --workers 1 on 2 cores; Ray >= 0.9x --workers 2.

    python benchmarks/rollout_workers.py [--episodes 30] [--rounds 1] [--resolution 160x120] [--no-ray]
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def rate(out: Path, episodes: int, resolution: str, extra: list[str]) -> tuple[float, list]:
    """Episodes/s of one `workbench rollout` of the expert in CoffeeMaker-v0 (wall clock, start-up included), and
    its per_episode."""
    cmd = [sys.executable, "-m", "workbench.cli", "rollout", "--episodes", str(episodes), "--resolution", resolution,
           "--videos", "0", "--out", str(out), "--quiet", *extra]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, cwd=ROOT, capture_output=True, text=True)
    elapsed = time.perf_counter() - t0
    return episodes / elapsed, json.loads((out / "eval_info.json").read_text())["per_episode"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=30)
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--resolution", default="160x120")
    ap.add_argument("--no-ray", action="store_true")
    a = ap.parse_args()
    kinds = {"1 worker": ["--workers", "1"], f"{a.workers} workers": ["--workers", str(a.workers)]}
    if not a.no_ray:
        kinds[f"ray, {a.workers} CPUs"] = ["--backend", "ray", "--workers", str(a.workers)]
    rates: dict[str, list[float]] = {k: [] for k in kinds}
    episodes: dict[str, list] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(a.rounds):
            for k, extra in kinds.items():
                eps_s, per = rate(Path(tmp) / f"{r}-{k.replace(' ', '_').replace(',', '')}", a.episodes,
                                  a.resolution, extra)
                rates[k].append(eps_s)
                episodes[k] = [{x: v for x, v in e.items()} for e in per]
    base = statistics.median(rates["1 worker"])
    from workbench.machine import machine_line

    print(f"machine: {machine_line()}")
    print(f"rollout of the expert, CoffeeMaker-v0, {a.episodes} episodes at {a.resolution}, {a.rounds} round(s):")
    for k, v in rates.items():
        print(f"  {k:16s} {statistics.median(v):6.3f} episodes/s   {statistics.median(v) / base:5.2f}x one worker")
    if not a.no_ray:
        two, ray = statistics.median(rates[f"{a.workers} workers"]), statistics.median(rates[f"ray, {a.workers} CPUs"])
        print(f"  ray / {a.workers} workers: {ray / two:.2f}x")
    same = all(v == episodes["1 worker"] for v in episodes.values())
    print(f"  per_episode identical across all: {same}")


if __name__ == "__main__":
    main()
