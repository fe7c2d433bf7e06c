"""A roofline of MSRnet's training step: how many FLOPs a step computes, how many per second it achieves at each
precision (and with fused AdamW, torch.compile), against the machine's measured peak (a large matmul at fp32 and
bf16, same threads), and what the data loader feeds with the model removed. Every figure of a table comes from
one run, so the ratios hold on a shared, noisy machine.

    python benchmarks/train_roofline.py --dataset data/cm-cpu.hdf5 [--profiles cpu paper] [--compile]
        [--steps 12] [--json out.json]

Each row times, in rounds interleaved with the other rows, `workbench.policies.goal.training.train_on_batch` (the real
step: autocast forward, fp32 loss, backward, optimiser, schedule) on batches of the real loader held in memory, so
the loader's cost is measured apart.
"""
from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import torch
from torch.utils.flop_counter import FlopCounterMode

from workbench.policies.goal import training as goal
from workbench.train import trainer
from workbench.train.augment import epoch_generator, paste_clutter
from workbench.train.config import TrainConfig
from workbench.train.optim import make_optimizer, make_scheduler
from workbench.train.precision import autocast
from workbench.train.profiles import PROFILES

# (label, precision, fused AdamW, torch.compile): the configurations a row is measured at
CONFIGS = [("fp32", "fp32", False, False), ("fp32 + fused AdamW", "fp32", True, False),
           ("bf16", "bf16", False, False), ("bf16 + fused AdamW", "bf16", True, False)]
COMPILED = [("fp32 + fused + compile", "fp32", True, True), ("bf16 + fused + compile", "bf16", True, True)]


def peak_gflops(dtype: torch.dtype, n: int = 2048, reps: int = 10) -> float:
    """GFLOP/s of an n x n matmul at `dtype`: what the cores reach on the kindest dense work there is."""
    a, b = torch.randn(n, n).to(dtype), torch.randn(n, n).to(dtype)
    a @ b
    t0 = time.perf_counter()
    for _ in range(reps):
        a @ b
    return 2 * n**3 * reps / (time.perf_counter() - t0) / 1e9


def session(dataset: Path, profile: str, precision: str, fused: bool, compiled: bool, out: Path,
            batch: int | None, backbone: str = "inception_v3") -> trainer.Session:
    variant = "msrnet" if backbone == "inception_v3" else "msrnet-nossp"        # Table III's rows
    cfg = TrainConfig(dataset=str(dataset), out=str(out), scenes="simple", profile=profile,
                              backbone=backbone, variant=variant,
                              precision=precision, compile=compiled, batch_size=batch, overwrite=True)
    s = trainer.build(cfg)
    if fused != bool(s.opt.defaults.get("fused")):     # the other AdamW kernel, on the same groups and schedule
        s.opt = make_optimizer(s.model, s.recipe, fused=fused)
        s.sched = make_scheduler(s.opt, s.recipe, s.recipe.epochs * len(s.train_dl))
    return s


def step_flops(s: trainer.Session, x: torch.Tensor, j: torch.Tensor, t: torch.Tensor) -> int:
    """FLOPs of one training step (forward and backward; the optimiser's are counted too, and are negligible)."""
    counter = FlopCounterMode(display=False)
    with counter:
        goal.train_on_batch(s, x, j, t)
    return int(counter.get_total_flops())


def first_step(s: trainer.Session, batches: list) -> float:
    """Seconds of the first two steps (the compile's, where there is one): outside the rates."""
    t0 = time.perf_counter()
    for b in batches[:2]:
        goal.train_on_batch(s, *b)
    return time.perf_counter() - t0


def interleaved_rates(sessions: list[trainer.Session], batches: list, steps: int, rounds: int) -> list[float]:
    """Seconds per step of each session: the median over `rounds` rounds, each timing `steps` steps of every
    session in turn, so that a noisy neighbour slows all of them alike."""
    times: list[list[float]] = [[] for _ in sessions]
    for _ in range(rounds):
        for k, s in enumerate(sessions):
            t0 = time.perf_counter()
            for i in range(steps):
                goal.train_on_batch(s, *batches[i % len(batches)])
            times[k].append((time.perf_counter() - t0) / steps)
    return [statistics.median(t) for t in times]


def eval_rates(s: trainer.Session, batches: list, rounds: int) -> dict[str, float]:
    """Images/s of batched prediction (evaluate's: eval mode, no gradients, batches of 16) at fp32 and bf16, the
    two interleaved in rounds."""
    x = torch.cat([b[0] for b in batches])[:16]
    s.model.eval()
    times: dict[str, list[float]] = {"fp32": [], "bf16": []}
    with torch.no_grad():
        for _ in range(rounds + 1):
            for p in times:
                t0 = time.perf_counter()
                for _ in range(3):
                    with autocast(p, s.device):
                        s.model(x)
                times[p].append((time.perf_counter() - t0) / 3)
    return {p: len(x) / statistics.median(t[1:]) for p, t in times.items()}


def loader_rate(s: trainer.Session, clutter: float, batches: int) -> float:
    """Samples/s the real loader delivers with the model removed: its in-memory cache warm, the recipe's clutter
    painted, as an epoch of training reads it."""
    for _ in s.train_dl:                                 # warm the profile's cache of first frames
        pass
    gen = epoch_generator(0, 0)
    n, t0 = 0, time.perf_counter()
    for k, (x, _, _) in enumerate(s.train_dl):
        if clutter > 0:
            x = paste_clutter(x, clutter, gen)
        n += len(x)
        if k + 1 >= batches:
            break
    return n / (time.perf_counter() - t0)


def epoch_rates(dataset: Path, tmp: Path, epochs: int) -> list[dict]:
    """Samples/s of whole training epochs of the cpu profile's MSRnet (the real loader, its clutter, the step, and
    the epoch's validation; not the checkpoint writes), today's fp32 against the new defaults, epochs interleaved."""
    configs = [("fp32 (per-tensor AdamW)", "fp32", False), ("fp32 + fused AdamW", "fp32", True),
               ("bf16 (the default)", "bf16", False)]
    sessions = [session(dataset, "cpu", p, f, False, tmp / f"e{k}", None) for k, (_, p, f) in enumerate(configs)]
    times: list[list[float]] = [[] for _ in sessions]
    for epoch in range(epochs + 1):                      # the first epoch fills each loader's cache: not counted
        for k, s in enumerate(sessions):
            t0 = time.perf_counter()
            trainer.run_epoch(s, None, epoch)
            trainer.validate(s)
            if epoch:
                times[k].append(time.perf_counter() - t0)
    n = len(sessions[0].train_s)
    rows = [{"config": label, "epoch_s": statistics.median(t), "samples_s": n / statistics.median(t)}
            for (label, _, _), t in zip(configs, times)]
    print(f"\nwhole epochs, cpu profile MSRnet, {n} training demos, median of {epochs} interleaved:")
    for r in rows:
        r["speedup"] = r["samples_s"] / rows[0]["samples_s"]
        print(f"{r['config']:>34} {r['epoch_s']:>7.2f} s an epoch {r['samples_s']:>7.1f} samples/s {r['speedup']:>6.2f}x")
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dataset", type=Path, required=True, help="a collection with simple scenes (e.g. data/cm-cpu.hdf5)")
    ap.add_argument("--profiles", nargs="+", default=["cpu", "paper"], choices=list(PROFILES))
    ap.add_argument("--steps", type=int, default=4, help="timed steps per row and round (the paper profile: 1)")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved rounds; a rate is their median")
    ap.add_argument("--backbones", nargs="+", default=["inception_v3"],
                    help="also darknet53 and vgg16_bn: the grid's costliest trainings (Table III, without SSP)")
    ap.add_argument("--compile", action="store_true", help="also time torch.compile (minutes of compiling per row)")
    ap.add_argument("--epochs", type=int, default=3, help="interleaved whole epochs of each default (0: none)")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    threads = torch.get_num_threads()
    peaks = {"fp32": peak_gflops(torch.float32), "bf16": peak_gflops(torch.bfloat16)}
    print(f"threads {threads}; peak (2048^2 matmul): fp32 {peaks['fp32']:.0f} GFLOP/s, bf16 {peaks['bf16']:.0f} GFLOP/s")
    report: dict = {"threads": threads, "peak_gflops": peaks, "profiles": {}}
    configs = CONFIGS + (COMPILED if a.compile else [])
    with tempfile.TemporaryDirectory() as tmp:
        for name, backbone in [(n, b) for n in a.profiles for b in a.backbones]:
            prof = PROFILES[name]
            batch = None if name != "paper" else 4                  # the paper's batch 10 at 640x480 is minutes a step
            steps = a.steps if name != "paper" else 1
            base = session(a.dataset, name, "fp32", False, False, Path(tmp) / "base", batch, backbone)
            rows, it = [], iter(base.train_dl)
            batches = [next(it) for _ in range(4)]
            flops = step_flops(base, *batches[0])
            loader = loader_rate(base, base.recipe.clutter, 40)
            evals = eval_rates(base, batches, a.rounds)
            sessions = [session(a.dataset, name, precision, fused, compiled, Path(tmp) / f"c{k}", batch, backbone)
                        for k, (_, precision, fused, compiled) in enumerate(configs)]
            firsts = [first_step(s, batches) for s in sessions]
            per_steps = interleaved_rates(sessions, batches, steps, a.rounds)
            size = len(batches[0][0])
            for (label, precision, _, _), first, per_step in zip(configs, firsts, per_steps):
                rows.append({"config": label, "samples_s": size / per_step, "step_ms": 1e3 * per_step,
                             "first_steps_s": first, "gflops_s": flops / per_step / 1e9,
                             "of_peak": flops / per_step / 1e9 / peaks["bf16" if precision == "bf16" else "fp32"]})
            ref = rows[0]["samples_s"]
            print(f"\n{backbone} ({base.mcfg.variant}), profile {name}: {prof.input_size[0]}x{prof.input_size[1]}, "
                  f"width {prof.width}, batch {size}; {flops / 1e9:.1f} GFLOP a step ({flops / 1e9 / size:.2f} a sample); "
                  f"loader alone (cache warm, clutter {base.recipe.clutter}): {loader:.0f} samples/s; prediction "
                  f"(batch 16): fp32 {evals['fp32']:.0f} images/s, bf16 {evals['bf16']:.0f} ({evals['bf16'] / evals['fp32']:.2f}x)")
            print(f"{'config':>24} {'samples/s':>10} {'x fp32':>7} {'ms/step':>8} {'GFLOP/s':>8} {'of peak':>8} "
                  f"{'2 first steps s':>15}")
            for r in rows:
                r["speedup"] = r["samples_s"] / ref
                print(f"{r['config']:>24} {r['samples_s']:>10.1f} {r['speedup']:>6.2f}x {r['step_ms']:>8.0f} "
                      f"{r['gflops_s']:>8.1f} {r['of_peak']:>7.1%} {r['first_steps_s']:>15.1f}")
            report["profiles"][f"{name}/{backbone}"] = {"backbone": backbone, "input_size": list(prof.input_size), "width": prof.width,
                                        "batch": size, "step_gflop": flops / 1e9,
                                        "loader_samples_s": loader, "predict_images_s": evals, "rows": rows}
        if a.epochs:
            report["epochs"] = epoch_rates(a.dataset, Path(tmp), a.epochs)
    if a.json:
        a.json.write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
