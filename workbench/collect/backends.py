"""Where the demos are made: in this process, a local process pool, or as Ray tasks (on a cluster, or a local Ray).

Why Ray's demos travel as bytes: on a cluster the workers do not share the driver's disk, so a task makes its
demo's part file in a temporary folder on its own node and returns it whole; the driver renames it into
OUT.parts exactly as the local pool's workers do, so resuming, the integrity checks and the final merge are
the same code for both backends, and a demo's content still depends only on (seed, task, scene, slot).
The Ray connection (`RayCluster`, `check_backend`, `task_error`) serves the reproduce grid's scheduler too.
"""
from __future__ import annotations

import multiprocessing as mp
import socket
import tempfile
from itertools import islice
from pathlib import Path
from typing import Callable

import workbench.collect.worker as worker
from workbench.atomic import write_bytes
from workbench.collect.config import CollectConfig
from workbench.collect.plan import Slot
from workbench.device import available_cores
from workbench.errors import WorkbenchError, first_line
from workbench.recorders.meta import demo_name

BACKENDS = ("local", "ray")    # where collection and the reproduce grid run: this machine, or Ray
RAY_MISSING = "Ray is not installed: pip install 'msrnet-workbench[ray]' (or pip install ray)"
IN_FLIGHT_PER_CPU = 2          # tasks queued per cluster CPU: enough to keep every worker busy, few bytes waiting
PROBE_TIMEOUT_S = 5.0          # Ray itself waits minutes for a head that is not there
TRACKER_FILTER = "ignore:resource_tracker:UserWarning"


def default_workers() -> int:
    return available_cores()


def run(cfg: CollectConfig, todo: list[Slot], parts: Path, head: dict, workers: int, progress: bool, total: int,
        done: int, backend: str = "local", address: str | None = None) -> list[dict]:
    """Make every slot of `todo` into a part file in `parts` on `backend`, with a progress bar over the job's
    `total` demos (`done` of them made before); each made demo's summary (index, attempts, frames)."""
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
            make_demos(cfg, head, todo, parts, tick, address, max(1, workers))
        elif workers <= 1 or len(todo) <= 1:
            worker.init_worker(cfg, str(parts), head)
            for s in todo:
                tick(worker.make_demo(s))
        else:
            ctx = mp.get_context("spawn")
            quiet_resource_tracker()
            with ctx.Pool(workers, initializer=worker.init_pool_worker, initargs=(cfg, str(parts), head)) as pool:
                for r in pool.imap_unordered(worker.make_demo, todo):
                    tick(r)
    finally:
        bar.close()
    return results


def quiet_resource_tracker() -> None:
    """After a kill -9 of `collect`, multiprocessing's resource tracker reports the pool's semaphores as leaked
    (and cleans them up): a warning about our own death, not the user's to act on. The resource tracker takes
    its warning filters from this interpreter's -W options, so add one before the pool starts it."""
    import sys

    if TRACKER_FILTER not in sys.warnoptions:
        sys.warnoptions.append(TRACKER_FILTER)


# --- Ray ---------------------------------------------------------------------------------------------------
def import_ray():
    try:
        import ray
    except ImportError:
        raise WorkbenchError(RAY_MISSING) from None
    return ray


def check_backend(backend: str, address: str | None) -> None:
    """Refuse an unknown backend or an address without Ray, and a missing Ray extra, before any work is done."""
    if backend not in BACKENDS:
        raise WorkbenchError(f"unknown backend {backend!r} (choose from {', '.join(BACKENDS)})")
    if address and backend != "ray":
        raise WorkbenchError("--address names a Ray cluster; it needs --backend ray")
    if backend == "ray":
        import_ray()


def probe(address: str) -> None:
    """Refuse at once a host:port (or ray://host:port) where nothing listens; "auto" is Ray's to resolve."""
    hostport = address.split("://", 1)[-1]
    host, _, port = hostport.rpartition(":")
    if not host or not port.isdigit():
        return
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=PROBE_TIMEOUT_S).close()
    except OSError as exc:
        raise WorkbenchError(f"no Ray cluster answered at {address}: {exc.strerror or exc}") from None


class RayCluster:
    """`with RayCluster(address, cpus) as ray:` a connection to the cluster at `address` ("auto": the one this
    node belongs to), or a local instance of `cpus` CPUs started for this job and shut down after it."""

    def __init__(self, address: str | None, cpus: int | None = None):
        self.address, self.cpus, self.started = address, cpus, False

    def __enter__(self):
        ray = import_ray()
        if ray.is_initialized():
            return ray
        try:
            if self.address:
                probe(self.address)
                ray.init(address=self.address, logging_level="ERROR", log_to_driver=False)
            else:
                ray.init(num_cpus=self.cpus, include_dashboard=False, logging_level="ERROR", log_to_driver=False)
        except (ConnectionError, RuntimeError, ValueError, TimeoutError, OSError) as exc:
            where = f"no Ray cluster answered at {self.address}" if self.address else "could not start a local Ray"
            raise WorkbenchError(f"{where}: {first_line(exc)}") from None
        self.started = True
        return ray

    def __exit__(self, *exc) -> None:
        if self.started:
            import_ray().shutdown()


def task_error(ray, exc: BaseException) -> WorkbenchError:
    """A failed Ray task as the one-line error its own code would have raised."""
    cause = getattr(exc, "cause", None)
    if isinstance(cause, WorkbenchError):
        return WorkbenchError(str(cause))
    if isinstance(exc, ray.exceptions.RayTaskError) and cause is not None:
        return WorkbenchError(f"a Ray task failed: {type(cause).__name__}: {first_line(cause)}")
    return WorkbenchError(f"a Ray task failed: {type(exc).__name__}: {first_line(exc)}")


def _demo_task(cfg: CollectConfig, head: dict, slot: Slot) -> tuple[dict, bytes]:
    """On a Ray worker: make one demo (the local pool's code) and return its part file's bytes."""
    if worker.WORKER.get("cfg") != cfg or worker.WORKER.get("header") != head:
        worker.init_worker(cfg, tempfile.mkdtemp(prefix="workbench-ray-"), head)
    result = worker.make_demo(slot)
    part = Path(worker.WORKER["parts"]) / f"{demo_name(slot.index)}.hdf5"
    data = part.read_bytes()
    part.unlink()
    return result, data


def make_demos(cfg: CollectConfig, head: dict, todo: list[Slot], parts: Path, tick: Callable[[dict], None],
               address: str | None, cpus: int) -> None:
    """Every slot of `todo` as a Ray task of one CPU, results written into `parts` as they arrive."""
    with RayCluster(address, cpus) as ray:
        task = ray.remote(num_cpus=1, max_retries=1)(_demo_task)
        window = max(2, IN_FLIGHT_PER_CPU * int(ray.cluster_resources().get("CPU", 1)))
        slots = iter(todo)
        pending = [task.remote(cfg, head, s) for s in islice(slots, window)]
        error: WorkbenchError | None = None
        try:
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                try:
                    result, data = ray.get(ready[0])
                except ray.exceptions.RayError as exc:
                    error = error or task_error(ray, exc)     # launch no more; keep what the others finish
                    continue
                name = demo_name(result["index"])
                write_bytes(parts / f"{name}.hdf5", data)
                tick(result)
                if error is None:
                    pending += [task.remote(cfg, head, s) for s in islice(slots, 1)]
        finally:
            for ref in pending:                               # interrupted: nothing left running on the cluster
                ray.cancel(ref, force=True)
        if error is not None:
            raise error
