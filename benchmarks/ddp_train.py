"""Data-parallel training on CPU: 2 gloo processes (one thread each) against one process (all threads), one run.

Both train the same cpu-profile MSRnet on the same demos for the same epochs, alternating which goes first;
images/s is training demos x epochs over the run's training time (its validations included). Also prints the
first-epoch training loss of each (equal to a tolerance; on CPU each rank's BatchNorm sees its share).

    python benchmarks/ddp_train.py --dataset data/cm-cpu.hdf5 [--demos-per-task 100] [--epochs 2]
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path


def run(dataset: Path, out: Path, nproc: int, demos: int, epochs: int) -> dict:
    import torch

    from workbench.train.config import TrainConfig
    from workbench.train.distributed import spawn
    from workbench.train.trainer import train

    cfg = TrainConfig(dataset=str(dataset), out=str(out), scenes="simple", profile="cpu", epochs=epochs,
                      demos_per_task=demos, clutter=0.0)
    t0 = time.perf_counter()
    if nproc == 1:
        torch.set_num_threads(2)
        result = train(cfg, progress=False)
    else:
        result = spawn(nproc, train, cfg, False)
    wall = time.perf_counter() - t0
    images = epochs * result["train_demos"]
    return {"nproc": nproc, "wall_s": wall, "train_s": result["wall_s"], "images_per_s": images / result["wall_s"],
            "first_epoch_loss": result["history"][0]["train"]["total"], "train_demos": result["train_demos"]}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--dataset", type=Path, required=True)
    ap.add_argument("--demos-per-task", type=int, default=100)
    ap.add_argument("--epochs", type=int, default=2)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for i, n in enumerate((1, 2, 2, 1)):
            r = run(args.dataset, Path(tmp) / f"run{i}", n, args.demos_per_task, args.epochs)
            if n not in rows or r["images_per_s"] > rows[n]["images_per_s"]:
                rows[n] = r
    ratio = rows[2]["images_per_s"] / rows[1]["images_per_s"]
    rel = abs(rows[2]["first_epoch_loss"] - rows[1]["first_epoch_loss"]) / rows[1]["first_epoch_loss"]
    print(f"{rows[1]['train_demos']} training demos, {args.epochs} epochs (validation included in the time): "
          f"1 process {rows[1]['images_per_s']:.1f} img/s, 2 gloo processes {rows[2]['images_per_s']:.1f} img/s "
          f"-> {ratio:.2f}x; first-epoch loss {rows[1]['first_epoch_loss']:.4f} vs {rows[2]['first_epoch_loss']:.4f} "
          f"({rel:.1%} apart)")
    if args.json:
        args.json.write_text(json.dumps({"rows": rows, "ratio": ratio, "first_epoch_loss_rel_diff": rel}, indent=1))


if __name__ == "__main__":
    main()
