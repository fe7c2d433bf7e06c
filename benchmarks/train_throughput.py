"""Training throughput (images/s) of MSRnet and of its bare backbone, and the data loader against it.

Measured in one run, at the `cpu` and `paper` profiles' input sizes and widths. Target: the
loader delivers batches at least 10x faster than training consumes them, so it never bounds training.

    python benchmarks/train_throughput.py --dataset data/cm.hdf5 [--steps 3] [--json out.json]
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch
from torch.utils.data import DataLoader

from workbench.arm import load_arm
from workbench.device import fast_layout
from workbench.models.backbones import make_backbone
from workbench.policies.msrnet.config import ModelConfig
from workbench.policies.msrnet.model import MSRnet
from workbench.tasks import PAPER_TASKS
from workbench.train.data import CMDataset, select_demos
from workbench.train.loss import LossConfig, combined_loss
from workbench.train.profiles import PROFILES

TASKS = PAPER_TASKS


def step_rate(model: torch.nn.Module, size: tuple[int, int], batch: int, steps: int, msrnet: bool,
              x: torch.Tensor | None = None) -> float:
    """Images/s (samples/s, for a multi-view `x`) of SGD steps (forward, backward, update) on random input."""
    opt = torch.optim.SGD(model.parameters(), lr=1e-3, momentum=0.9)
    x = torch.randn(batch, 3, size[1], size[0]) if x is None else x
    j = torch.rand(batch, 6) * 2 - 1
    t = torch.randint(0, 3, (batch,))
    model.train()

    def one():
        if msrnet:
            loss = combined_loss(model(x), j, t, LossConfig())["total"]
        else:
            feats, _ = model.body(model.stem(x))
            loss = feats.pow(2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()

    one()                                       # warm-up
    t0 = time.perf_counter()
    for _ in range(steps):
        one()
    return steps * batch / (time.perf_counter() - t0)


def loader_rates(dataset: Path, size: tuple[int, int], batch: int) -> tuple[float, float]:
    """Images/s of the real loader over the train split: a cold pass (HDF5 reads and resizes), then
    a second pass with the profile's in-memory cache of first frames warm."""
    samples = select_demos(dataset, "train")
    ds = CMDataset(dataset, samples, TASKS, size, cache=True)
    rates = []
    for _ in range(2):
        t0 = time.perf_counter()
        n = 0
        for x, _, _ in DataLoader(ds, batch_size=batch, shuffle=True, generator=torch.Generator().manual_seed(0)):
            n += len(x)
        rates.append(n / (time.perf_counter() - t0))
    return rates[0], rates[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dataset", type=Path, required=True)
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--profiles", nargs="+", default=["cpu", "paper"])
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    torch.manual_seed(0)
    arm = load_arm()
    rows = []
    for name in a.profiles:
        prof = PROFILES[name]
        batch = prof.recipe.batch_size if name != "paper" else 2          # the paper size is slow on a CPU
        cfg = ModelConfig(width=prof.width, input_size=prof.input_size, joints=arm.names)
        msr = step_rate(fast_layout(MSRnet(cfg)), prof.input_size, batch, a.steps, True)     # as training runs it
        bare = step_rate(fast_layout(make_backbone("inception_v3", 3, prof.width)), prof.input_size, batch, a.steps,
                         False)
        cold, warm = loader_rates(a.dataset, prof.input_size, prof.recipe.batch_size)
        rows.append({"profile": name, "input": list(prof.input_size), "width": prof.width, "batch": batch,
                     "msrnet_img_s": msr, "backbone_img_s": bare, "loader_cold_img_s": cold,
                     "loader_cached_img_s": warm, "cold_over_msrnet": cold / msr, "cached_over_msrnet": warm / msr})
    print(f"{'profile':>8} {'input':>9} {'width':>6} {'MSRnet img/s':>13} {'backbone img/s':>15} "
          f"{'loader cold':>12} {'cached':>9} {'cold/MSRnet':>12} {'cached/MSRnet':>14}")
    for r in rows:
        print(f"{r['profile']:>8} {r['input'][0]:>4}x{r['input'][1]:<4} {r['width']:>6} {r['msrnet_img_s']:>13.2f} "
              f"{r['backbone_img_s']:>15.2f} {r['loader_cold_img_s']:>12.1f} {r['loader_cached_img_s']:>9.0f} "
              f"{r['cold_over_msrnet']:>11.1f}x {r['cached_over_msrnet']:>13.0f}x")
    if a.json:
        a.json.write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
