"""What judging physical outcomes costs: collection demos/s with outcomes against the release before them, and the
Gymnasium environment's steps/s and rollout episodes/s, with and without the pour's water particles.

The release before outcomes is checked out at `--baseline` into a git worktree and run by the same Python, so
every rate comes from one run on one machine; the collections are interleaved over `--rounds` (medians).
Target: the default collection >= 0.7x the baseline's demos/s.

    python benchmarks/outcome_cost.py [--baseline 0cf2edc] [--demos 6] [--rounds 2] [--resolution 640x480]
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


def collect_rate(code: Path, demos: int, seed: int, resolution: str, extra: list[str]) -> float:
    """Demos/s of one `workbench collect` (both cores) run from the source tree `code`, its own summary's rate."""
    with tempfile.TemporaryDirectory() as tmp:
        env = os.environ | {"PYTHONPATH": str(code)}
        cmd = [sys.executable, "-m", "workbench.cli", "collect", "--demos-per-task", str(demos), "--seed", str(seed),
               "--resolution", resolution, "--workers", "2", "--out", f"{tmp}/b.hdf5", "--quiet", *extra]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, cwd=code, env=env, capture_output=True, text=True)
        return 3 * demos / (time.perf_counter() - t0)


def env_rates(episodes: int, resolution: tuple[int, int]) -> dict[str, float]:
    """Environment steps/s of the expert in Pour-v0 with and without water, and rollout episodes/s in CoffeeMaker-v0."""
    import gymnasium as gym

    import workbench.envs  # noqa: F401
    from workbench.policies.expert import ExpertPolicy

    out = {}
    for name, env_id, water in (("pour steps/s, particles", "workbench/Pour-v0", "particles"),
                                ("pour steps/s, no water", "workbench/Pour-v0", "none"),
                                ("coffee-maker episodes/s", "workbench/CoffeeMaker-v0", "particles")):
        env = gym.make(env_id, resolution=resolution, water=water)
        policy = ExpertPolicy(env)
        steps, t0 = 0, time.perf_counter()
        for ep in range(episodes):
            obs, _ = env.reset(seed=100 + ep)
            policy.reset()
            done = False
            while not done:
                obs, _, term, trunc, _ = env.step(policy.act(obs))
                steps += 1
                done = term or trunc
        spent = time.perf_counter() - t0
        out[name] = (episodes if "episodes" in name else steps) / spent
        env.close()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default="0cf2edc", help="the commit before outcomes")
    ap.add_argument("--demos", type=int, default=6, help="demos per task of each timed collection")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--resolution", default="640x480", help="collection's default")
    ap.add_argument("--episodes", type=int, default=6, help="environment episodes per rate")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    base = Path(tempfile.mkdtemp(prefix="wb-baseline-"))
    subprocess.run(["git", "worktree", "add", "-f", "--detach", str(base), a.baseline], cwd=ROOT, check=True,
                   capture_output=True)
    configs = {"baseline (no outcomes)": (base, []), "outcomes, particles (default)": (ROOT, []),
               "outcomes, --water none": (ROOT, ["--water", "none"])}
    rates: dict[str, list[float]] = {k: [] for k in configs}
    try:
        for r in range(a.rounds):
            for name, (code, extra) in configs.items():
                rates[name].append(collect_rate(code, a.demos, 500 + r, a.resolution, extra))
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(base)], cwd=ROOT, capture_output=True)
    med = {k: statistics.median(v) for k, v in rates.items()}
    ref = med["baseline (no outcomes)"]
    print(f"collection at {a.resolution}, 2 workers, {3 * a.demos} demos a run, median of {a.rounds} interleaved rounds")
    for k, v in med.items():
        print(f"  {k:32s} {v:6.2f} demos/s  {v / ref:5.2f}x")
    w, h = (int(v) for v in a.resolution.split("x"))
    envs = env_rates(a.episodes, (160, 120))
    print("environment at 160x120, one process, the expert policy")
    for k, v in envs.items():
        print(f"  {k:32s} {v:7.2f}")
    if a.json:
        a.json.write_text(json.dumps({"collection": rates, "median": med, "env_160x120": envs}, indent=1))


if __name__ == "__main__":
    main()
