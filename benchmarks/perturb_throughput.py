"""What a perturbation factor costs collection: demos/s of a perturbed collection against its clean twin (the same
demos), each factor alone and all together, interleaved with the clean one over `--rounds` (medians), one run.

Target: a perturbed set at the clean one's throughput, within 10%.

    python benchmarks/perturb_throughput.py [--demos 20] [--rounds 2] [--resolution 160x120] [--factors ...]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from workbench.perturb import ALL, FACTORS  # noqa: E402


def collect(demos: int, seed: int, resolution: str, extra: list[str]) -> tuple[float, float]:
    """(demos/s, MiB) of one `workbench collect` on both cores, simple scenes, start-up included."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "b.hdf5"
        cmd = [sys.executable, "-m", "workbench.cli", "collect", "--simple", str(demos), "--complex", "0",
               "--seed", str(seed), "--resolution", resolution, "--workers", "2", "--out", str(out), "--quiet", *extra]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, cwd=ROOT, env=os.environ | {"PYTHONPATH": str(ROOT)}, capture_output=True)
        return 3 * demos / (time.perf_counter() - t0), out.stat().st_size / 2**20


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--demos", type=int, default=20, help="simple demos per task of each collection")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--resolution", default="160x120")
    ap.add_argument("--seed", type=int, default=25)
    ap.add_argument("--factors", nargs="+", default=[*FACTORS, ALL])
    args = ap.parse_args()
    rates: dict[str, list[float]] = {k: [] for k in ["clean", *args.factors]}
    sizes: dict[str, float] = {}
    for _ in range(args.rounds):
        for key in rates:
            rate, size = collect(args.demos, args.seed, args.resolution, [] if key == "clean" else ["--perturb", key])
            rates[key].append(rate)
            sizes[key] = size
            if key != "clean":          # each factor beside a clean run of its own, so drift moves both
                rate, _ = collect(args.demos, args.seed, args.resolution, [])
                rates["clean"].append(rate)
    clean = statistics.median(rates["clean"])
    print(f"{3 * args.demos} simple demos at {args.resolution}, 2 workers, {args.rounds} rounds; "
          f"clean {clean:.2f} demos/s (median of {len(rates['clean'])})")
    print("| factor | demos/s | x clean | file MiB | x clean |")
    print("|---|---:|---:|---:|---:|")
    rows = {}
    for key in args.factors:
        r = statistics.median(rates[key])
        rows[key] = {"demos_per_s": r, "ratio": r / clean, "mib": sizes[key], "size_ratio": sizes[key] / sizes["clean"]}
        print(f"| {key} | {r:.2f} | {r / clean:.2f}x | {sizes[key]:.1f} | {sizes[key] / sizes['clean']:.1f}x |")
    print(json.dumps({"clean": clean, "rows": rows}))


if __name__ == "__main__":
    main()
