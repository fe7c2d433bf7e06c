"""Training images/s of MSRnet in the channels-last layout (what `workbench train` uses) against torch's default.

Same fp32 arithmetic, another memory order for the convolutions' weights and activations. Measured in one
run, in interleaved rounds (the machines are shared and noisy; the median of the rounds is reported), at
one thread and at every core, on random input at a profile's size, batch and width.

    python benchmarks/memory_layout.py [--profile cpu] [--rounds 5] [--steps 3] [--json out.json]
"""
from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import torch

from workbench.arm import load_arm
from workbench.device import available_cores, fast_layout
from workbench.policies.msrnet.config import ModelConfig
from workbench.policies.msrnet.model import MSRnet
from workbench.tasks import PAPER_TASKS
from workbench.train.loss import LossConfig, combined_loss
from workbench.train.profiles import PROFILES


def stepper(layout: str, cfg: ModelConfig, batch: int):
    """One AdamW step of MSRnet, built in `layout`, on fixed random input (a closure)."""
    torch.manual_seed(0)
    model = MSRnet(cfg)
    model = fast_layout(model) if layout == "channels_last" else model
    model.train()
    opt = torch.optim.AdamW(model.parameters(), lr=1e-3)
    w, h = cfg.input_size
    x, j, t = torch.randn(batch, 3, h, w), torch.rand(batch, 6) * 2 - 1, torch.randint(0, 3, (batch,))

    def step() -> None:
        loss = combined_loss(model(x), j, t, LossConfig())["total"]
        opt.zero_grad()
        loss.backward()
        opt.step()
    return step


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default="cpu", choices=sorted(PROFILES))
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    prof, arm = PROFILES[a.profile], load_arm()
    cfg = ModelConfig(width=prof.width, input_size=prof.input_size, tasks=PAPER_TASKS, joints=arm.names,
                      joint_low=tuple(arm.lower.tolist()), joint_high=tuple(arm.upper.tolist()))
    batch = prof.recipe.batch_size
    rows = []
    for threads in sorted({1, available_cores()}):
        torch.set_num_threads(threads)
        steps = {lay: stepper(lay, cfg, batch) for lay in ("contiguous", "channels_last")}
        for step in steps.values():
            step()                                              # warm-up: oneDNN picks its kernels
        rates: dict[str, list[float]] = {lay: [] for lay in steps}
        for _ in range(a.rounds):
            for lay, step in steps.items():
                t0 = time.perf_counter()
                for _ in range(a.steps):
                    step()
                rates[lay].append(a.steps * batch / (time.perf_counter() - t0))
        med = {lay: statistics.median(v) for lay, v in rates.items()}
        rows.append({"profile": a.profile, "threads": threads, "batch": batch, "contiguous_img_s": med["contiguous"],
                     "channels_last_img_s": med["channels_last"], "ratio": med["channels_last"] / med["contiguous"]})
    print(f"{'profile':>8} {'threads':>7} {'contiguous img/s':>17} {'channels_last img/s':>20} {'ratio':>6}")
    for r in rows:
        print(f"{r['profile']:>8} {r['threads']:>7} {r['contiguous_img_s']:>17.1f} {r['channels_last_img_s']:>20.1f} "
              f"{r['ratio']:>5.2f}x")
    if a.json:
        a.json.write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
