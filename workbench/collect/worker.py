"""One collection worker: the scene world it builds once per process, and `make_demo`, which makes one slot's demo
as a part file (the local pool's processes, this process and the Ray tasks all run this code)."""
from __future__ import annotations

import json
from pathlib import Path

from workbench import perturb
from workbench.arm import PlanarIK, load_arm
from workbench.cameras import camera_record
from workbench.collect.config import CollectConfig
from workbench.collect.plan import Slot, attempt_seed
from workbench.errors import WorkbenchError
from workbench.expert import run_expert
from workbench.recorders.hdf5 import write_part
from workbench.recorders.meta import DatasetMeta, demo_name
from workbench.scenes.catalogue import load_catalogue
from workbench.tasks import TASKS

MAX_ATTEMPTS = 25
WORKER: dict = {}            # this process's config, catalogue, IK, world, parts folder and header (init_worker)


def init_worker(cfg: CollectConfig, parts: str, head: dict) -> None:
    from workbench.world import World

    cat = cfg.catalogue(load_catalogue())
    WORKER.update(cfg=cfg, cat=cat, ik=PlanarIK(load_arm()), parts=Path(parts), header=head, looks=cfg.looks(),
                  world=World(cat, cfg.resolution, cfg.depth, cfg.cameras, cfg.renderer))
    drew, recorded = WORKER["world"].gl_renderer, DatasetMeta(head).env_kwargs.get("gl_renderer")
    if drew != recorded:                  # a Ray node whose GL stack is not the one the header names: no mix
        raise WorkbenchError(f"this worker's EGL renderer is {drew!r}, the collection's header says {recorded!r}: "
                             "one dataset is drawn by one renderer")


def init_pool_worker(cfg: CollectConfig, parts: str, head: dict) -> None:
    """A pool process: it dies with its parent (a kill -9 of `collect` leaves no worker to print BrokenPipe
    tracebacks into the terminal) and leaves Ctrl-C to the parent, which stops the pool."""
    import ctypes
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)      # PR_SET_PDEATHSIG (Linux)
    except (OSError, AttributeError):
        pass                                                          # elsewhere: orphans finish their demo
    init_worker(cfg, parts, head)


def make_demo(s: Slot) -> dict:
    """Try seeds for this slot until the expert succeeds; write the demo as a part file."""
    cfg, cat, ik, world = WORKER["cfg"], WORKER["cat"], WORKER["ik"], WORKER["world"]
    task = TASKS[s.task]
    for attempt in range(MAX_ATTEMPTS):
        seed = attempt_seed(cfg, s, attempt)
        spec = task.sample(seed, s.scene, cat, ik)
        plan = task.plan(spec, cat, ik)
        if plan is None:
            continue
        pert = perturb.draw(seed, WORKER["looks"], cat, spec)
        world.build(spec, pert)
        ep = run_expert(world, spec, plan, cfg.record_hz)
        if not ep.kept or ep.goal_tcp is None:      # a kept episode reached its goal, so it has a goal TCP
            continue
        meta = spec.meta() | {"attempts": attempt + 1, "goal_tcp": ep.goal_tcp.tolist(),
                              "goal_error": ep.goal_error, "expert_success": True,
                              "outcome": ep.outcome.meta() if ep.outcome else None,
                              "object_order": [o.role for o in spec.objects] + (["held"] if spec.held else [])}
        if pert is not None:            # a clean demo's ep_meta is as it was before there were factors
            w, h = cfg.resolution
            meta["perturb"] = pert.meta() | {"cameras": [camera_record(c, world.camera(c), w, h, cfg.depth)
                                                          for c in cfg.cameras]}
        attrs = {"task": task.index, "task_name": task.name, "scene": s.scene, "seed": seed,
                 "slot": s.slot, "ep_meta": json.dumps(meta)}
        name = demo_name(s.index)
        write_part(WORKER["parts"] / f"{name}.hdf5", name, ep, attrs, WORKER["header"])
        return {"index": s.index, "attempts": attempt + 1, "frames": len(ep)}
    raise WorkbenchError(f"{demo_name(s.index)} ({s.task}, {s.scene}): no expert success in {MAX_ATTEMPTS} attempts; "
                         "the parts made so far are kept")
