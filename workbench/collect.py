"""`workbench collect`: the job plan, its seeds, the worker pool, resuming, shards and the final merge.

A demo's content depends only on (seed, task, scene, slot): its seed is drawn from a SeedSequence
keyed by those, and a failed expert attempt moves on to the next attempt's seed. So the data are the
same whatever the number of workers, the order they finish in, or how often the run was resumed.
"""
from __future__ import annotations

import hashlib
import json
import multiprocessing as mp
import os
import shlex
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from workbench import __version__
from workbench.arm import PlanarIK, load_arm
from workbench.cameras import DEFAULT_CAMERAS, camera_record, recorded_views
from workbench.device import available_cores
from workbench.errors import WorkbenchError
from workbench.expert import run_expert
from workbench.lock import hold_folder
from workbench.recorders.hdf5 import (
    READ_ERRORS,
    SCHEMA_VERSION,
    check_dataset,
    copy_part,
    demo_index,
    demo_name,
    merge,
    open_dataset,
    planned_demos,
    read_header,
    write_part,
)
from workbench.scenes.catalogue import Catalogue, load_catalogue
from workbench.tasks import SCENE_TYPES, TASK_NAMES, TASKS
from workbench.urdf import urdf_dir

MAX_ATTEMPTS = 25
PAPER_COUNTS = {"simple": 100, "complex": 40}   # per task: the CM dataset, 420 demos


@dataclass(frozen=True)
class CollectConfig:
    """Everything that decides a dataset's content; two runs with equal configs write equal data."""
    tasks: tuple[str, ...] = TASK_NAMES
    counts: tuple[tuple[str, int], ...] = tuple(PAPER_COUNTS.items())   # scene -> demos per task
    seed: int = 0
    resolution: tuple[int, int] = (640, 480)
    record_hz: float = 10.0
    depth: bool = False
    cameras: tuple[str, ...] = DEFAULT_CAMERAS       # agentview (the paper's) first; each renders every frame

    def env_args(self, cat: Catalogue) -> dict:
        digests = {p.name: hashlib.sha256(p.read_bytes()).hexdigest()[:16] for p in sorted(urdf_dir().glob("*.urdf"))}
        c = cat.camera
        arm = load_arm()
        w, h = self.resolution
        return {"env_name": "workbench-coffee-maker", "type": "workbench",
                "env_kwargs": {"camera": {"name": "agentview", "eye": c.eye, "target": c.target, "up": c.up,
                                          "fov": c.fov, "near": c.near, "far": c.far},
                               "cameras": [camera_record(n, cat.cameras[n], w, h, self.depth) for n in self.cameras],
                               "resolution": list(self.resolution), "record_hz": self.record_hz,
                               "depth": self.depth, "physics_hz": 240, "renderer": "ER_TINY_RENDERER",
                               "actions": {"type": "joint_position", "normalized": "2 (q - low) / (high - low) - 1",
                                           "joints": list(arm.names), "low": arm.lower.tolist(),
                                           "high": arm.upper.tolist()},
                               "catalogue": {"version": cat.version, "sha256": cat.digest},
                               "urdf_sha256": digests}}

    def job(self) -> dict:
        # counts stay an ordered list: the plan's order (and so every demo's name) follows it
        return {"tasks": list(self.tasks), "counts": [[scene, n] for scene, n in self.counts], "seed": self.seed}


@dataclass(frozen=True)
class Slot:
    """One demo to make: its global index names it `demo_<index>`."""
    index: int
    task: str
    scene: str
    slot: int


def plan_slots(cfg: CollectConfig) -> list[Slot]:
    """Every demo of the job, in a fixed order: task (paper order), scene, slot."""
    out, k = [], 0
    for task in cfg.tasks:
        for scene, n in cfg.counts:
            for i in range(n):
                out.append(Slot(k, task, scene, i))
                k += 1
    return out


def attempt_seed(cfg: CollectConfig, s: Slot, attempt: int) -> int:
    key = (TASKS[s.task].index, SCENE_TYPES.index(s.scene), s.slot, attempt)
    return int(np.random.SeedSequence(cfg.seed, spawn_key=key).generate_state(1, np.uint32)[0])


def split_masks(cfg: CollectConfig, slots: list[Slot]) -> dict[str, list[str]]:
    """train/valid/test 80/10/10 within every (task, scene) stratum, plus per-scene and per-task masks."""
    masks: dict[str, list[str]] = {k: [] for k in ("train", "valid", "test", *SCENE_TYPES, *cfg.tasks)}
    for task in cfg.tasks:
        for scene, n in cfg.counts:
            names = [demo_name(s.index) for s in slots if s.task == task and s.scene == scene]
            rng = np.random.default_rng(np.random.SeedSequence(cfg.seed, spawn_key=(
                TASKS[task].index, SCENE_TYPES.index(scene), 99)))
            order = [names[i] for i in rng.permutation(len(names))]
            n_valid = int(round(0.1 * n)) if n >= 10 else int(n >= 3)
            n_test = int(round(0.1 * n)) if n >= 10 else int(n >= 2)
            n_train = n - n_valid - n_test
            masks["train"] += order[:n_train]
            masks["valid"] += order[n_train:n_train + n_valid]
            masks["test"] += order[n_train + n_valid:]
            masks[scene] += names
            masks[task] += names
    return {k: sorted(v, key=lambda d: int(d[5:])) for k, v in masks.items()}


def header(cfg: CollectConfig, cat: Catalogue, shard: tuple[int, int] | None) -> dict:
    return {"env_args": json.dumps(cfg.env_args(cat), sort_keys=True), "job": json.dumps(cfg.job(), sort_keys=True),
            "shard": json.dumps(list(shard) if shard else None), "schema_version": SCHEMA_VERSION,
            "workbench_version": __version__}


# --- the worker --------------------------------------------------------------------------------
_WORKER: dict = {}


def _init_worker(cfg: CollectConfig, parts: str, head: dict) -> None:
    from workbench.world import World

    cat = load_catalogue()
    _WORKER.update(cfg=cfg, cat=cat, ik=PlanarIK(load_arm()), parts=Path(parts), header=head,
                   world=World(cat, cfg.resolution, cfg.depth, cfg.cameras))


def _init_pool_worker(cfg: CollectConfig, parts: str, head: dict) -> None:
    """A pool process: it dies with its parent (a kill -9 of `collect` leaves no worker to print BrokenPipe
    tracebacks into the terminal) and leaves Ctrl-C to the parent, which stops the pool."""
    import ctypes
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)      # PR_SET_PDEATHSIG (Linux)
    except (OSError, AttributeError):
        pass                                                          # elsewhere: orphans finish their demo
    _init_worker(cfg, parts, head)


def make_demo(s: Slot) -> dict:
    """Try seeds for this slot until the expert succeeds; write the demo as a part file."""
    cfg, cat, ik, world = _WORKER["cfg"], _WORKER["cat"], _WORKER["ik"], _WORKER["world"]
    task = TASKS[s.task]
    for attempt in range(MAX_ATTEMPTS):
        seed = attempt_seed(cfg, s, attempt)
        spec = task.sample(seed, s.scene, cat, ik)
        plan = task.plan(spec, cat, ik)
        if plan is None:
            continue
        world.build(spec)
        ep = run_expert(world, spec, plan, cfg.record_hz)
        if not ep.kept:
            continue
        meta = spec.meta() | {"attempts": attempt + 1, "goal_tcp": ep.goal_tcp.tolist(),
                              "goal_error": ep.goal_error, "expert_success": True,
                              "object_order": [o.role for o in spec.objects] + (["held"] if spec.held else [])}
        attrs = {"task": task.index, "task_name": task.name, "scene": s.scene, "seed": seed,
                 "slot": s.slot, "ep_meta": json.dumps(meta)}
        name = demo_name(s.index)
        write_part(_WORKER["parts"] / f"{name}.hdf5", name, ep, attrs, _WORKER["header"])
        return {"index": s.index, "attempts": attempt + 1, "frames": len(ep)}
    raise WorkbenchError(f"{demo_name(s.index)} ({s.task}, {s.scene}): no expert success in {MAX_ATTEMPTS} attempts; "
                         "the parts made so far are kept")


# --- the job -----------------------------------------------------------------------------------
def resolve_out(out: Path) -> Path:
    """The file an --out that is a symlink names, resolved once before anything is written: the parts folder,
    the lock and the final rename then happen beside the real file, so the link is kept and its target written
    (a rename onto the link itself would replace the link with a regular file). A link into a folder that is
    not there (an unmounted disk, a moved tree) or a loop is refused in one line: nothing to write through to."""
    if not out.is_symlink():
        return out
    try:
        target = out.resolve(strict=False)
    except (RuntimeError, OSError):                  # Python 3.11 raises RuntimeError on a loop, 3.13 OSError
        target = None
    if target is None or target.is_symlink():
        raise WorkbenchError(f"{out}: a symlink loop; point it at a file or remove it")
    if not target.parent.is_dir():
        raise WorkbenchError(f"{out}: a dangling symlink to {target}, whose folder {target.parent} does not exist; "
                             "mount or make that folder, or point the link elsewhere")
    return target


def parts_dir(out: Path) -> Path:
    return out.with_name(out.name + ".parts")


def _check_parts(parts: Path, head: dict) -> set[int]:
    """Demos already made by an earlier, interrupted run of the same job; stale temp files removed."""
    job_file = parts / "job.json"
    if job_file.exists():
        try:
            theirs = json.loads(job_file.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError):
            raise WorkbenchError(f"{job_file}: corrupt (not JSON); the parts beside it cannot be trusted to belong to "
                                 "this job: remove the folder to start afresh") from None
        if theirs != head:
            raise WorkbenchError(f"{parts}: holds parts of a different collection; remove it or change --out")
    else:
        job_file.write_text(json.dumps(head, sort_keys=True))
    done = set()
    for p in parts.glob("demo_*.hdf5"):
        try:
            with open_dataset(p):
                pass
            done.add(demo_index(p.stem))
        except (WorkbenchError, ValueError):
            p.unlink()                       # a part is renamed into place only when whole; be safe
    for p in parts.glob("*.tmp"):
        p.unlink()
    return done


def collect(cfg: CollectConfig, out: Path, workers: int, shard: tuple[int, int] | None = None,
            progress: bool = True, backend: str = "local", address: str | None = None, repair: bool = False) -> dict:
    """Make (or finish making) the dataset at `out` with a local process pool of `workers` or as Ray tasks (on
    the cluster at `address`, or a local Ray of `workers` CPUs); returns a summary with timings. With `repair`,
    a damaged `out` of this job keeps its good demos, is moved to OUT.damaged, and only its bad demos are made."""
    from workbench.ray_backend import check_backend

    check_backend(backend, address)
    out = resolve_out(out)
    cat = load_catalogue()
    head = header(cfg, cat, shard)
    if out.exists() and not repair:
        return _finished(out, head)
    slots = plan_slots(cfg)
    if shard:
        k, n = shard
        slots = [s for s in slots if s.index % n == k]
    parts = parts_dir(out)
    with hold_folder(parts, str(out), where=out.parent):
        if repair and out.exists():
            kept = _salvage(out, head, parts)
            if kept is None:
                return _finished(out, head)            # nothing to repair: whole, and said so
        return _collect_locked(cfg, out, workers, progress, head, slots, parts, backend, address)


def _salvage(out: Path, head: dict, parts: Path) -> int | None:
    """Copy every good demo of a damaged `out` into its parts folder, then move `out` to OUT.damaged (kept byte
    for byte); the collection then makes only what is missing. None when `out` is whole."""
    damaged = out.with_name(out.name + ".damaged")
    try:
        with open_dataset(out) as f:
            if read_header(f) != head:
                raise WorkbenchError(f"{out}: exists with another configuration; --repair mends a file of this job only")
            report = check_dataset(f, checksums=True)
            if report.ok:
                return None
            if damaged.exists():
                raise WorkbenchError(f"{damaged}: exists; move it away before repairing {out} again")
            _check_parts(parts, head)
            good = [n for n in planned_demos(head) or sorted(f["data"], key=demo_index)
                    if n not in report.bad and n in f["data"] and not (parts / f"{n}.hdf5").exists()]
            for name in good:
                try:
                    copy_part(parts / f"{name}.hdf5", f["data"][name], head)
                except READ_ERRORS:                   # read back whole a moment ago; if not now, remake it too
                    continue
    except WorkbenchError as exc:
        raise WorkbenchError(f"{exc}; cannot repair: move it away and run the same command without --repair "
                             f"({REMAKE})") from None
    os.replace(out, damaged)
    return len(good)


REMAKE = "collection is deterministic, so it remakes identical data"


def _finished(out: Path, head: dict) -> dict:
    """An existing file of this job is "complete" only once every planned demo is there and matches its
    checksum; a damaged one is named in one line and left exactly as it is (the good data are the user's)."""
    hint = (f"run the same command with --repair (keeps the good demos, moves the file to {out.name}.damaged, "
            f"remakes the rest), or move it away and run it again: {REMAKE}")
    try:
        with open_dataset(out) as f:
            same = read_header(f) == head
            report = check_dataset(f, checksums=True) if same else None
    except WorkbenchError as exc:
        raise WorkbenchError(f"{exc}; if this command made it, {hint}") from None
    if report is None:
        raise WorkbenchError(f"{out}: exists with another configuration; choose another --out or remove it")
    if not report.ok:
        raise WorkbenchError(f"{report.line(out)}; nothing was changed; {hint}")
    return {"out": str(out), "status": "complete already", "demos": 0, "checked": report.planned}


def remake_command(head: dict, out: Path) -> str:
    """The `workbench collect` command that makes this file's content again (from its header's job)."""
    cfg = config_from_header(head)
    counts = dict(cfg.counts)
    shard = json.loads(head.get("shard", "null"))
    return " ".join(["workbench collect --tasks", *cfg.tasks, f"--simple {counts.get('simple', 0)}",
                     f"--complex {counts.get('complex', 0)}", f"--seed {cfg.seed}",
                     f"--resolution {cfg.resolution[0]}x{cfg.resolution[1]}", f"--record-hz {cfg.record_hz:g}",
                     *(["--depth"] if cfg.depth else []),
                     *([f"--cameras {','.join(cfg.cameras)}"] if cfg.cameras != DEFAULT_CAMERAS else []),
                     *([f"--shard {shard[0]}/{shard[1]}"] if shard else []),
                     f"--out {shlex.quote(str(out))}"])


def recovery_hint(head: dict, out: Path) -> str:
    """How to get a whole file back without touching the damaged one: move it away, make it again."""
    try:
        command = remake_command(head, out)
    except (KeyError, TypeError, ValueError):
        return f"move {out} away and run the command that made it again: {REMAKE}"
    return f"move it away (e.g. mv {out} {out}.damaged) and run `{command}`: {REMAKE}"


def _collect_locked(cfg: CollectConfig, out: Path, workers: int, progress: bool, head: dict, slots: list,
                    parts: Path, backend: str = "local", address: str | None = None) -> dict:
    if out.exists():                       # another run finished it while this one waited for the lock
        return _finished(out, head)
    done = _check_parts(parts, head)
    todo = [s for s in slots if s.index not in done]
    t0 = time.perf_counter()
    results = _run(cfg, todo, parts, head, workers, progress, len(slots), len(done), backend, address)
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


def _run(cfg, todo, parts, head, workers, progress, total, done, backend="local", address=None) -> list[dict]:
    from tqdm import tqdm

    results: list[dict] = []
    bar = tqdm(total=total, initial=done, unit="demo", disable=not progress, dynamic_ncols=True)

    def tick(r: dict) -> None:
        results.append(r)
        bar.update(1)
        att = sum(x["attempts"] for x in results)
        bar.set_postfix(expert_success=f"{len(results) / att:.0%}", frames=sum(x["frames"] for x in results))

    try:
        workers = min(workers, len(todo))       # never more processes than demos to make
        if backend == "ray" and todo:
            from workbench.ray_backend import make_demos
            make_demos(cfg, head, todo, parts, tick, address, max(1, workers))
        elif workers <= 1 or len(todo) <= 1:
            _init_worker(cfg, str(parts), head)
            for s in todo:
                tick(make_demo(s))
        else:
            ctx = mp.get_context("spawn")
            quiet_resource_tracker()
            with ctx.Pool(workers, initializer=_init_pool_worker, initargs=(cfg, str(parts), head)) as pool:
                for r in pool.imap_unordered(make_demo, todo):
                    tick(r)
    finally:
        bar.close()
    return results


TRACKER_FILTER = "ignore:resource_tracker:UserWarning"


def quiet_resource_tracker() -> None:
    """After a kill -9 of `collect`, multiprocessing's resource tracker reports the pool's semaphores as leaked
    (and cleans them up): a warning about our own death, not the user's to act on. The tracker takes its
    warning filters from this interpreter's -W options, so add one before the pool starts it."""
    import sys

    if TRACKER_FILTER not in sys.warnoptions:
        sys.warnoptions.append(TRACKER_FILTER)


def default_workers() -> int:
    return available_cores()


def config_from_header(head: dict) -> CollectConfig:
    """Rebuild the collection config a file was made with (for merging and resuming)."""
    job, env = json.loads(head["job"]), json.loads(head["env_args"])["env_kwargs"]
    cameras, depth = recorded_views(env)
    return CollectConfig(tasks=tuple(job["tasks"]), counts=tuple((scene, int(n)) for scene, n in job["counts"]), seed=job["seed"],
                         resolution=tuple(env["resolution"]), record_hz=env["record_hz"], depth=depth, cameras=cameras)


def merge_shards(shards: list[Path], out: Path) -> int:
    """Join the shard files of one collection (`--shard K/N`) into one dataset with global masks. Every shard is
    checked whole first (structure and checksums): a damaged demo is named with its shard before anything is
    written, not found later in the merged file where only remaking everything would mend it."""
    target = resolve_out(out)
    if target.exists():
        raise WorkbenchError(f"{out}: exists; choose another --out")
    _require_folder(target)
    heads = [_shard_header(path) for path in shards]          # the cheap checks first: one collection, all there
    base = {k: v for k, v in heads[0].items() if k != "shard"}
    for path, h in zip(shards, heads):
        if {k: v for k, v in h.items() if k != "shard"} != base:
            raise WorkbenchError(f"{path}: belongs to another collection than {shards[0]}")
    present: set[str] = set()
    for path, h in zip(shards, heads):
        present |= _whole_shard(path, h)
    cfg = config_from_header(heads[0])
    expected = {demo_name(s.index) for s in plan_slots(cfg)}
    if expected - present:
        raise WorkbenchError(f"{len(expected - present)} demos missing (e.g. {sorted(expected - present)[0]}): "
                             "are all shards given and finished?")
    head = base | {"shard": json.dumps(None)}
    return merge(list(shards), target, split_masks(cfg, plan_slots(cfg)), head,
                 [demo_name(s.index) for s in plan_slots(cfg)])


def _require_folder(out: Path) -> None:
    """The folder the merged file goes to must be there and take a new file, said before the shards are checked
    (a probe file, not os.access: root passes that test where sysfs still refuses)."""
    folder = out.parent
    if not folder.is_dir():
        raise WorkbenchError(f"{out}: the folder {folder} does not exist")
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".workbench-probe-"):
            pass
    except OSError as exc:
        raise WorkbenchError(f"{out}: cannot write there ({exc.strerror or exc})") from None


def _shard_header(path: Path) -> dict:
    """A shard's header; a file that no `collect` job made (no job to plan its demos from) is refused."""
    with open_dataset(path) as f:
        head = read_header(f)
    try:
        config_from_header(head)
    except (KeyError, TypeError, ValueError):
        raise WorkbenchError(f"{path}: not a file of a `workbench collect` job (its header names no job)") from None
    return head


def _whole_shard(path: Path, head: dict) -> set[str]:
    """The demos of a shard in which every demo is present and matches its checksum; else one line naming the
    shard and its damaged demos, and how to make that shard again."""
    with open_dataset(path) as f:
        report = check_dataset(f, checksums=True)
        names = set(f["data"]) if report.ok else set()
    if not report.ok:
        raise WorkbenchError(f"{report.line(path)}; nothing was merged; {recovery_hint(head, path)}")
    return names
