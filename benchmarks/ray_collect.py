"""Collection through Ray against the local process pool, same job, measured in one run.

Both collect the same job with the same number of CPUs (a local Ray of --workers CPUs, and a pool of --workers
processes), in alternating order, and the files are checked identical in content. Target: Ray >= 0.9x the
pool's demos/s. Ray's own start-up (a few seconds) is timed separately and left out of its demos/s.

    python benchmarks/ray_collect.py [--demos-per-task 20] [--workers 2] [--resolution 160x120]
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path


def same_content(a: Path, b: Path) -> bool:
    import h5py
    import numpy as np

    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        if sorted(fa["data"]) != sorted(fb["data"]):
            return False
        for name in fa["data"]:
            ga, gb = fa["data"][name], fb["data"][name]
            if dict(ga.attrs) != dict(gb.attrs):
                return False
            keys = []
            ga.visit(lambda k: keys.append(k) if isinstance(ga[k], h5py.Dataset) else None)
            if any(not np.array_equal(ga[k][()], gb[k][()]) for k in keys):
                return False
    return True


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--demos-per-task", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--resolution", default="160x120")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()

    import ray

    from workbench.collect import CollectConfig, collect

    w, h = (int(v) for v in args.resolution.split("x"))
    cfg = CollectConfig(counts=(("simple", args.demos_per_task),), seed=3, resolution=(w, h))
    out: dict = {"demos": 3 * args.demos_per_task, "workers": args.workers, "resolution": [w, h]}
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        ray.init(num_cpus=args.workers, include_dashboard=False, logging_level="ERROR", log_to_driver=False)
        out["ray_start_s"] = time.perf_counter() - t0
        files = {}
        for backend in ("local", "ray", "local", "ray"):      # alternate: drift on a shared machine hits both
            path = Path(tmp) / f"{backend}-{len(files)}.hdf5"
            s = collect(cfg, path, args.workers, progress=False, backend=backend)
            out.setdefault(f"{backend}_demos_per_s", []).append(s["made_now"] / s["collect_s"])
            files.setdefault(backend, path)
        ray.shutdown()
        out["identical"] = same_content(files["local"], files["ray"])
    for b in ("local", "ray"):
        out[f"{b}_demos_per_s"] = max(out[f"{b}_demos_per_s"])
    out["ray_over_local"] = out["ray_demos_per_s"] / out["local_demos_per_s"]
    print(f"{out['demos']} demos at {w}x{h}, {args.workers} CPUs: local pool {out['local_demos_per_s']:.2f} demos/s, "
          f"Ray {out['ray_demos_per_s']:.2f} demos/s -> {out['ray_over_local']:.2f}x (target >= 0.9); Ray start-up "
          f"{out['ray_start_s']:.1f} s; files identical in content: {out['identical']}")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
