"""A study's trainings as jobs: one after another, side by side in a local process pool, or as Ray tasks.

Why: a study's runs (the grid's, the scaling study's, the views study's) are independent except a fine-tune,
which starts from the run it names. On a 2-core machine small convolutions scale poorly over two threads, so two
runs of one thread each finish sooner than the same runs one after another; on a cluster each run is a Ray task
that declares its CPUs and GPUs. A finished run (its done.json) is skipped in every mode; a run that fails is
reported with its log, the runs that do not depend on it carry on, and the call then ends in one line naming it
(exit 2).
"""
from __future__ import annotations

import contextlib
import multiprocessing as mp
import traceback
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from workbench.analysis.studies.plan import DONE, train_once
from workbench.collect.backends import check_backend
from workbench.errors import WorkbenchError, first_line

if TYPE_CHECKING:                  # the trainer (torch) is imported by the workers alone
    from workbench.train.config import TrainConfig

LOG = "train.log"


@dataclass(frozen=True)
class Job:
    name: str
    cfg: TrainConfig
    after: str | None = None       # the job whose best.pt this one starts from
    what: str = ""                 # how the log names it
    cost: float = 1.0              # relative training time: side by side, the costliest ready job starts first


@dataclass(frozen=True)
class Resources:
    backend: str = "local"
    parallel: int = 1              # runs side by side (local); Ray: as many as the cluster's resources allow
    cpus_per_run: int | None = None  # torch threads of each run (and its Ray CPU request); None: one a run side
                                     # by side, torch's default one after another
    gpus_per_run: float = 0.0
    address: str | None = None

    def validate(self) -> None:
        check_backend(self.backend, self.address)
        if self.backend == "local" and self.gpus_per_run:
            raise WorkbenchError("--gpus-per-run is a Ray resource request; it needs --backend ray")

    @property
    def sequential(self) -> bool:
        return self.backend == "local" and self.parallel == 1

    @property
    def threads(self) -> int:
        return self.cpus_per_run or 1


def _job_in_worker(job: Job, threads: int) -> dict:
    """In a pool process or a Ray worker: train one job with its own thread count, its output in its log."""
    import torch

    torch.set_num_threads(max(1, threads))
    out = Path(job.cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / LOG, "a") as log, contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
        try:
            record = train_once(job.cfg, progress=False, log=print, starting=f"training {job.what}",
                                skipping="done already")
            return {"ok": True, "record": record}
        except WorkbenchError as exc:
            print(f"error: {exc}")
            return {"ok": False, "error": str(exc)}
        except Exception as exc:           # noqa: BLE001 - a run's crash is reported, the others carry on
            traceback.print_exc()
            return {"ok": False, "error": f"{type(exc).__name__}: {first_line(exc)}"}


def _ready(jobs: list[Job], finished: set[str], started: set[str], failed: set[str]) -> list[Job]:
    """The jobs that may start now, costliest first (longest-processing-time order: the long runs do not
    end alone on one core while the others idle); equal costs keep the list's order."""
    ready = [j for j in jobs if j.name not in started and (j.after is None or j.after in finished)
             and j.after not in failed]
    return sorted(ready, key=lambda j: -j.cost)


def run_jobs(jobs: list[Job], res: Resources, progress: bool = True, log=print, tag: str = "reproduce") -> dict[str, float]:
    """Every job, dependencies first; returns name -> training wall time (s) of each finished run. `tag` starts
    the log's lines: the command the jobs run under."""
    res.validate()
    if res.sequential:
        if res.cpus_per_run:
            import torch

            torch.set_num_threads(res.cpus_per_run)   # the same numbers as runs side by side of as many threads
        return {j.name: train_once(j.cfg, progress, log, starting=f"[{tag}] training {j.what}",
                                   skipping=f"[{tag}] {j.name}: done already")["wall_s"] for j in jobs}
    records: dict[str, dict] = {}
    failures: dict[str, str] = {}
    for j in jobs:                         # finished runs need no worker
        done = Path(j.cfg.out) / DONE
        if done.exists():
            log(f"[{tag}] {j.name}: done already")
            records[j.name] = train_once(j.cfg, False, lambda *_: None)
    todo = [j for j in jobs if j.name not in records]
    if todo:
        runner = _run_ray if res.backend == "ray" else _run_pool
        runner(todo, res, set(records), records, failures, log, tag)
    if failures:
        first = next(iter(failures))
        more = f" (and {len(failures) - 1} more: {', '.join(list(failures)[1:])})" if len(failures) > 1 else ""
        skipped = [j.name for j in todo if j.name not in records and j.name not in failures]
        rest = f"; not started: {', '.join(skipped)}" if skipped else ""
        raise WorkbenchError(f"run {first} failed: {failures[first]}{more}; its log: "
                             f"{Path(next(j for j in jobs if j.name == first).cfg.out) / LOG}{rest}; the finished "
                             "runs are kept, the same command carries on")
    return {name: r["wall_s"] for name, r in records.items()}


def _settle(job: Job, outcome: dict, records: dict, failures: dict, log, tag: str) -> None:
    if outcome["ok"]:
        records[job.name] = outcome["record"]
        log(f"[{tag}] {job.name}: trained in {outcome['record']['wall_s']:.0f} s")
    else:
        failures[job.name] = outcome["error"]
        log(f"[{tag}] {job.name}: FAILED ({outcome['error']}); log: {Path(job.cfg.out) / LOG}")


def _run_pool(todo: list[Job], res: Resources, finished: set[str], records: dict, failures: dict, log, tag: str) -> None:
    started: set[str] = set()
    with ProcessPoolExecutor(max_workers=res.parallel, mp_context=mp.get_context("spawn")) as pool:
        running: dict[Future[dict], Job] = {}
        while True:
            for j in _ready(todo, finished | set(records), started, set(failures)):
                if len(running) >= res.parallel:
                    break
                log(f"[{tag}] training {j.what} (log: {Path(j.cfg.out) / LOG})")
                running[pool.submit(_job_in_worker, j, res.threads)] = j
                started.add(j.name)
            if not running:
                return
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for fut in done:
                j = running.pop(fut)
                try:
                    outcome = fut.result()
                except Exception as exc:   # noqa: BLE001 - the worker process itself died (killed, out of memory)
                    outcome = {"ok": False, "error": f"its worker died ({type(exc).__name__})"}
                _settle(j, outcome, records, failures, log, tag)


def _run_ray(todo: list[Job], res: Resources, finished: set[str], records: dict, failures: dict, log, tag: str) -> None:
    from workbench.collect.backends import RayCluster, task_error

    cpus = None if res.address else res.parallel * res.threads
    with RayCluster(res.address, cpus) as ray:
        remote = ray.remote(num_cpus=res.threads, num_gpus=res.gpus_per_run, max_retries=0)(_job_in_worker)
        started: set[str] = set()
        running: dict = {}
        while True:
            for j in _ready(todo, finished | set(records), started, set(failures)):
                log(f"[{tag}] training {j.what} as a Ray task (log: {Path(j.cfg.out) / LOG})")
                running[remote.remote(j, res.threads)] = j
                started.add(j.name)
            if not running:
                return
            ready, _ = ray.wait(list(running), num_returns=1)
            j = running.pop(ready[0])
            try:
                outcome = ray.get(ready[0])
            except ray.exceptions.RayError as exc:
                outcome = {"ok": False, "error": str(task_error(ray, exc))}
            _settle(j, outcome, records, failures, log, tag)
