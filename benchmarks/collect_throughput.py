"""Collection throughput against the render bound, for 1 and 2 workers, measured in one run.

The render bound is a bare `getCameraImage` loop over the same kind of scene at the same resolution:
nothing can record frames faster than that. Targets: collection >= 0.8x the render bound
per worker, and 2 workers >= 1.8x one worker. Prints a small table and writes JSON with --json.

    python benchmarks/collect_throughput.py [--demos 9] [--frames 60] [--resolution 640x480] [--cameras a,b]

With several --cameras a recorded frame is one render per camera, in the bound as in collection; the
cost of each added view on its own is benchmarks/views_cost.py.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import tempfile
import time
from pathlib import Path


def _render_loop(args: tuple[int, int, int, tuple[str, ...]]) -> float:
    """Frames per second of a bare render loop in this process (a frame: one render per camera)."""
    frames, w, h, cameras = args
    from workbench.arm import PlanarIK, load_arm
    from workbench.scenes.catalogue import load_catalogue
    from workbench.tasks import TASKS
    from workbench.world import World

    cat = load_catalogue()
    ik = PlanarIK(load_arm())
    world = World(cat, (w, h), cameras=cameras)
    specs = [TASKS[t].sample(s, "complex" if s % 2 else "simple", cat, ik) for t in TASKS for s in range(2)]
    spent = 0.0
    for n in range(frames):
        if n % 10 == 0:
            world.build(specs[(n // 10) % len(specs)])     # building is not rendering: not timed
        t0 = time.perf_counter()
        for view, proj in world.matrices.values():
            world.bc.getCameraImage(w, h, view, proj, renderer=world.bc.ER_TINY_RENDERER,
                                    flags=world.bc.ER_NO_SEGMENTATION_MASK, shadow=0)
        spent += time.perf_counter() - t0
    return frames / spent


def render_bound(workers: int, frames: int, w: int, h: int, cameras: tuple[str, ...] = ("agentview",)) -> float:
    """Aggregate frames/s of `workers` bare render loops running at once."""
    ctx = mp.get_context("spawn")
    with ctx.Pool(workers) as pool:
        # the pool is warm once every worker has imported pybullet
        pool.map(_render_loop, [(2, w, h, cameras)] * workers)
        return sum(pool.map(_render_loop, [(frames, w, h, cameras)] * workers))


def collection(workers: int, demos_per_task: int, w: int, h: int, cameras: tuple[str, ...] = ("agentview",)) -> dict:
    from workbench.collect import CollectConfig, collect

    cfg = CollectConfig(counts=(("simple", demos_per_task - demos_per_task // 2), ("complex", demos_per_task // 2)),
                        seed=1000 + workers, resolution=(w, h), cameras=cameras)
    with tempfile.TemporaryDirectory() as tmp:
        s = collect(cfg, Path(tmp) / "bench.hdf5", workers, progress=False)
    return {"frames": s["frames"], "seconds": s["collect_s"], "fps": s["frames"] / s["collect_s"],
            "demos": s["made_now"], "bytes": s["size_bytes"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--demos", type=int, default=4, help="demos per task per worker")
    ap.add_argument("--frames", type=int, default=80, help="frames per bare render loop")
    ap.add_argument("--resolution", default="640x480")
    ap.add_argument("--cameras", default="agentview", help="comma-separated, agentview first")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    w, h = (int(v) for v in a.resolution.split("x"))
    cameras = tuple(a.cameras.split(","))
    rows = {}
    for workers in (1, 2):
        bound = render_bound(workers, a.frames, w, h, cameras)
        coll = collection(workers, a.demos * workers, w, h, cameras)
        rows[workers] = {"render_bound_fps": bound, "collection_fps": coll["fps"],
                         "ratio_to_bound": coll["fps"] / bound, **coll}
    scaling = rows[2]["collection_fps"] / rows[1]["collection_fps"]
    print(f"{'workers':>7} {'render bound fps':>17} {'collection fps':>15} {'collection/bound':>17}")
    for k, r in rows.items():
        print(f"{k:>7} {r['render_bound_fps']:>17.2f} {r['collection_fps']:>15.2f} {r['ratio_to_bound']:>17.2f}")
    print(f"2 workers / 1 worker (collection): {scaling:.2f}x   "
          f"(render bound: {rows[2]['render_bound_fps'] / rows[1]['render_bound_fps']:.2f}x)")
    if a.json:
        a.json.write_text(json.dumps({"resolution": [w, h], "cameras": list(cameras), "workers": rows,
                                      "scaling": scaling}, indent=2))


if __name__ == "__main__":
    main()
