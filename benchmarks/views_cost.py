"""What each added view costs: collection frames/s and training samples/s by cameras and depth, in one run.

Collection: the same demos (same seeds) collected with 2 workers for every camera set; a recorded frame
renders once per camera. Training: optimiser steps of the cpu-profile MSRnet (batch 32, random input) with
1, 2 and 3 views and with depth, and the multi-view ones again with attention fusion (its collection is the
same data). Ratios are to agentview alone, measured in this one run.

    python benchmarks/views_cost.py [--demos 4] [--steps 3] [--resolution 160x120] [--json out.json]
"""
from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import torch

SETS = ((("agentview",), False), (("agentview",), True), (("agentview", "sideview"), False),
        (("agentview", "sideview", "topview"), False), (("agentview", "sideview", "topview"), True))
FUSED = ((("agentview", "sideview"), "attention"), (("agentview", "sideview", "topview"), "attention"))


def label(cameras: tuple[str, ...], depth: bool) -> str:
    return "+".join(cameras) + (" + depth" if depth else "")


def collection(cameras: tuple[str, ...], depth: bool, demos: int, size: tuple[int, int], workers: int) -> dict:
    from workbench.collect import CollectConfig, collect

    cfg = CollectConfig(counts=(("simple", demos),), seed=77, resolution=size, cameras=cameras, depth=depth)
    with tempfile.TemporaryDirectory() as tmp:
        s = collect(cfg, Path(tmp) / "bench.hdf5", workers, progress=False)
    return {"frames": s["frames"], "seconds": s["collect_s"], "frames_per_s": s["frames"] / s["collect_s"],
            "renders_per_s": s["frames"] * len(cameras) / s["collect_s"], "bytes": s["size_bytes"]}


def training(cameras: tuple[str, ...], depth: bool, steps: int, fusion: str = "concat") -> float:
    """Samples/s of optimiser steps (forward, backward, update) of the cpu-profile MSRnet on random input."""
    from train_throughput import step_rate  # this folder's own benchmark: the same timed step

    from workbench.arm import load_arm
    from workbench.device import fast_layout
    from workbench.policies.msrnet.config import ModelConfig
    from workbench.policies.msrnet.model import MSRnet
    from workbench.train.profiles import PROFILES

    prof = PROFILES["cpu"]
    arm = load_arm()
    torch.manual_seed(0)
    model = MSRnet(ModelConfig(width=prof.width, input_size=prof.input_size, joints=arm.names,
                               joint_low=tuple(arm.lower.tolist()), joint_high=tuple(arm.upper.tolist()),
                               cameras=cameras, depth=depth, fusion=fusion))
    b, (w, h) = prof.recipe.batch_size, prof.input_size
    c = 4 if depth else 3
    x = torch.randn(b, c, h, w) if len(cameras) == 1 else torch.randn(b, len(cameras), c, h, w)
    return step_rate(fast_layout(model), prof.input_size, b, steps, True, x)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--demos", type=int, default=4, help="simple demos per task for each camera set")
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--resolution", default="160x120")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    size = tuple(int(v) for v in a.resolution.split("x"))
    rows = []
    for cameras, depth in SETS:
        coll = collection(cameras, depth, a.demos, size, a.workers)
        rows.append({"views": label(cameras, depth), "cameras": list(cameras), "depth": depth, **coll,
                     "train_samples_per_s": training(cameras, depth, a.steps)})
    for cameras, fusion in FUSED:
        rows.append({"views": f"{label(cameras, False)} ({fusion})", "cameras": list(cameras), "depth": False,
                     "fusion": fusion, "train_samples_per_s": training(cameras, False, a.steps, fusion)})
    base = rows[0]
    print(f"{'views':>34} {'frames/s':>9} {'x':>6} {'renders/s':>10} {'MiB':>6} {'train samples/s':>16} {'x':>6}")
    for r in rows:
        r["train_ratio"] = r["train_samples_per_s"] / base["train_samples_per_s"]
        if "frames_per_s" in r:
            r["frames_ratio"] = r["frames_per_s"] / base["frames_per_s"]
            coll = (f"{r['frames_per_s']:>9.1f} {r['frames_ratio']:>5.2f}x {r['renders_per_s']:>10.1f} "
                    f"{r['bytes'] / 2**20:>6.1f}")
        else:
            coll = f"{'(same data)':>34}"
        print(f"{r['views']:>34} {coll} {r['train_samples_per_s']:>16.1f} {r['train_ratio']:>5.2f}x")
    if a.json:
        a.json.write_text(json.dumps({"resolution": list(size), "workers": a.workers, "rows": rows}, indent=2))


if __name__ == "__main__":
    main()
