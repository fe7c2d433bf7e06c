"""`workbench collect`: the job, one module for each concept it ties together.

config (the header codec), plan (slots, seeds, masks), worker (making one demo), backends (this process, a local
pool, or Ray tasks), resume (parts, an existing or damaged file), shards (joining a sharded job), hints (the
command that remakes a file). A demo's content depends only on (seed, task, scene, slot) (plan.py), so the data
are the same whatever the backend, the number of workers, or how often the run was resumed.
"""
from __future__ import annotations

import shutil
import time
from pathlib import Path

from workbench.collect.backends import check_backend, default_workers, run
from workbench.collect.config import PAPER_COUNTS, CollectConfig, config_from_header, header
from workbench.collect.hints import REMAKE, recovery_hint, remake_command
from workbench.collect.plan import Slot, attempt_seed, plan_slots, split_masks
from workbench.collect.resume import check_parts, finished, parts_dir, resolve_out, salvage
from workbench.collect.shards import merge_shards
from workbench.collect.worker import MAX_ATTEMPTS, make_demo
from workbench.lock import hold_folder
from workbench.recorders.hdf5 import merge
from workbench.recorders.meta import demo_name
from workbench.scenes.catalogue import load_catalogue

__all__ = ["MAX_ATTEMPTS", "PAPER_COUNTS", "REMAKE", "CollectConfig", "Slot", "attempt_seed", "collect", "config_from_header",
           "default_workers", "header", "make_demo", "merge_shards", "parts_dir", "plan_slots", "recovery_hint",
           "remake_command", "resolve_out", "split_masks"]


def collect(cfg: CollectConfig, out: Path, workers: int, shard: tuple[int, int] | None = None,
            progress: bool = True, backend: str = "local", address: str | None = None, repair: bool = False) -> dict:
    """Make (or finish making) the dataset at `out` with a local process pool of `workers` or as Ray tasks (on
    the cluster at `address`, or a local Ray of `workers` CPUs); returns a summary with timings. With `repair`,
    a damaged `out` of this job keeps its good demos, is moved to OUT.damaged, and only its bad demos are made."""
    check_backend(backend, address)
    cfg = cfg.resolved()
    out = resolve_out(out)
    cat = load_catalogue()
    head = header(cfg, cat, shard)
    if out.exists() and not repair:
        return finished(out, head)
    slots = plan_slots(cfg)
    if shard:
        k, n = shard
        slots = [s for s in slots if s.index % n == k]
    parts = parts_dir(out)
    with hold_folder(parts, str(out), where=out.parent):
        if repair and out.exists():
            kept = salvage(out, head, parts)
            if kept is None:
                return finished(out, head)            # nothing to repair: whole, and said so
        return _collect_locked(cfg, out, workers, progress, head, slots, parts, backend, address)


def _collect_locked(cfg: CollectConfig, out: Path, workers: int, progress: bool, head: dict, slots: list[Slot],
                    parts: Path, backend: str = "local", address: str | None = None) -> dict:
    """The job under its folder's lock: the parts still to make, then one file assembled from all of them (`merge`,
    looked up here: a test stands in a kill for it)."""
    if out.exists():                       # another run finished it while this one waited for the lock
        return finished(out, head)
    done = check_parts(parts, head)
    todo = [s for s in slots if s.index not in done]
    t0 = time.perf_counter()
    results = run(cfg, todo, parts, head, workers, progress, len(slots), len(done), backend, address)
    collect_s = time.perf_counter() - t0
    masks = split_masks(cfg, plan_slots(cfg))
    n = merge(sorted(parts.glob("demo_*.hdf5")), out, masks, head, [demo_name(s.index) for s in slots])
    shutil.rmtree(parts)
    attempts = sum(r["attempts"] for r in results)
    return {"out": str(out), "status": "written", "demos": n, "made_now": len(results),
            "resumed_from": len(done), "attempts": attempts,
            "expert_success_rate": (len(results) / attempts) if attempts else None,
            "frames": sum(r["frames"] for r in results), "collect_s": collect_s,
            "total_s": time.perf_counter() - t0, "size_bytes": out.stat().st_size}
