"""The reproduce grid's trainings side by side against one after another, same data, measured in one run.

Three timings of the same 8 trainings (Tables I-III) at the given profile and epochs:
  sequential   one after another, torch's own threads (all cores): what `reproduce` does by default
  sequential1  one after another, one thread each: the same arithmetic as side by side
  parallel     --parallel N side by side, one thread each (or --backend ray, N CPUs)
Target: parallel >= 1.4x faster than sequential. Identical tables need identical arithmetic, which the thread
count changes (oneDNN's reductions), so the checkpoints of parallel are compared with sequential1's: equal
weights give equal evaluations and so equal tables.

    python benchmarks/grid_parallel.py --dataset runs/reproduce-cpu/cm.hdf5 [--profile cpu] [--epochs 3]
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path


def timed_grid(runs: Path, dataset: Path, profile: str, epochs: int, resources) -> float:
    from workbench.analysis.studies.reproduce import _train_grid

    t0 = time.perf_counter()
    _train_grid(runs, dataset, profile, 0, epochs, {}, False, lambda *_: None, resources)
    return time.perf_counter() - t0


def same_checkpoints(a: Path, b: Path, names: list[str]) -> bool:
    import torch

    for n in names:
        wa = torch.load(a / n / "best.pt", weights_only=False)["model"]
        wb = torch.load(b / n / "best.pt", weights_only=False)["model"]
        if wa.keys() != wb.keys() or not all(torch.equal(wa[k], wb[k]) for k in wa):
            return False
    return True


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--dataset", type=Path, required=True)
    ap.add_argument("--profile", default="cpu")
    ap.add_argument("--epochs", type=int, default=3)
    ap.add_argument("--parallel", type=int, default=2)
    ap.add_argument("--backend", choices=("local", "ray"), default="local")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()

    import torch

    from workbench.analysis.studies.reproduce import RUNS
    from workbench.analysis.studies.scheduler import Resources

    threads = torch.get_num_threads()
    out: dict = {"profile": args.profile, "epochs": args.epochs, "parallel": args.parallel, "backend": args.backend}
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        out["parallel_s"] = timed_grid(root / "parallel", args.dataset, args.profile, args.epochs,
                                       Resources(args.backend, args.parallel, 1))
        out["sequential1_s"] = timed_grid(root / "sequential1", args.dataset, args.profile, args.epochs,
                                          Resources("local", 1, 1))
        torch.set_num_threads(threads)
        out["sequential_s"] = timed_grid(root / "sequential", args.dataset, args.profile, args.epochs,
                                         Resources("local", 1, None))
        names = [r.name for r in RUNS]
        out["identical_to_sequential1"] = same_checkpoints(root / "parallel", root / "sequential1", names)
        out["identical_to_sequential"] = same_checkpoints(root / "parallel", root / "sequential", names)
    out["speedup"] = out["sequential_s"] / out["parallel_s"]
    out["speedup_vs_sequential1"] = out["sequential1_s"] / out["parallel_s"]
    print(f"{args.profile} grid, {args.epochs} epochs: sequential {out['sequential_s']:.0f} s ({threads} threads), "
          f"one thread {out['sequential1_s']:.0f} s, {args.parallel} side by side ({args.backend}) "
          f"{out['parallel_s']:.0f} s -> {out['speedup']:.2f}x (target >= 1.4); checkpoints identical to the "
          f"one-thread sequential grid: {out['identical_to_sequential1']}, to the default: "
          f"{out['identical_to_sequential']}")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
