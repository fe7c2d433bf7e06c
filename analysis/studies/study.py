"""One pipeline for every study (the Tables I-III grid, the data-scaling study, the views study): its datasets,
its plan, its trainings, its evaluations and its report, in that order (`run_study`).

Each step is done one way for all of them: the held-out set is checked before any training, a runs folder made
with another plan is refused, a finished run or a written evaluation is not repeated (an interrupted call goes
on where it stopped). A study says only what it collects, plans, trains, scores and reports (`Study`).
"""
from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any, Protocol

from workbench.analysis.eval.evaluate import evaluate, require_held_out
from workbench.analysis.eval.floor import per_task_mean_results
from workbench.analysis.eval.results import load_results, write_results
from workbench.analysis.studies.plan import check_plan
from workbench.analysis.studies.profile_collections import COLLECT, TEST_SEED_OFFSET, Collections, StudyData
from workbench.analysis.studies.scheduler import Job, Resources, run_jobs
from workbench.device import pick_device
from workbench.errors import WorkbenchError
from workbench.recorders.meta import dataset_fingerprint
from workbench.train.precision import resolve_precision
from workbench.train.profiles import get_profile


def ensure_datasets(runs: Path, data: StudyData | None, dataset: Path | None, test_dataset: Path | None, seed: int,
                    workers: int, progress: bool) -> tuple[Path, Path]:
    """The training collection and the held-out test set: the given ones, or collected into `runs/` (the held-out
    one with seed + TEST_SEED_OFFSET); one that shares the training demos is refused here, before any training."""
    for given in (dataset, test_dataset):
        if given is not None and not given.exists():
            raise WorkbenchError(f"{given}: no such file")
    if dataset is None or test_dataset is None:
        if data is None:
            raise WorkbenchError("this study collects nothing itself: give it --dataset and --test-dataset")
        from workbench.collect import CollectConfig, collect

        recording: dict[str, Any] = {"resolution": data.resolution, "depth": data.depth}
        if data.cameras is not None:
            recording["cameras"] = data.cameras
        if data.tasks is not None:
            recording["tasks"] = data.tasks
        if dataset is None:
            dataset = runs / data.files[0]
            collect(CollectConfig(counts=data.train.counts, seed=seed, **recording), dataset, workers, progress=progress)
        if test_dataset is None:
            test_dataset = runs / data.files[1]
            collect(CollectConfig(counts=data.test.counts, seed=seed + TEST_SEED_OFFSET, **recording), test_dataset,
                    workers, progress=progress)
    require_held_out(dataset, test_dataset)
    return dataset, test_dataset


@dataclass(frozen=True)
class StudyRun:
    """What every step of one study's call sees: its folder, profile, seed and epochs, and its two datasets."""
    runs: Path
    profile: str
    seed: int
    epochs: int | None             # each training's: the profile's study epochs unless given
    dataset: Path                  # the training collection
    test_dataset: Path             # the held-out test set
    progress: bool = True
    log: Callable[..., object] = print
    force: bool = False            # clear a runs folder made with another plan, instead of refusing it
    t0: float = 0.0                # time.perf_counter() when the call began (before any collection)

    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def plan_settings(self) -> dict:
        """What every study's plan records first: the profile, its recipe and precision (as this machine resolves it:
        tables of one precision), the epochs, the seed and both datasets' fingerprints (a study adds its own keys)."""
        prof = get_profile(self.profile)
        return {"profile": self.profile, "recipe": prof.recipe.to_dict(),
                "precision": resolve_precision(prof.precision, pick_device("auto")), "epochs": self.epochs,
                "seed": self.seed, "dataset": dataset_fingerprint(self.dataset),
                "test_dataset": dataset_fingerprint(self.test_dataset)}

    def floor_evaluation(self, test_set: Path, split: str, scenes: str, folder: Path,
                         demos_per_task: int | None = None, closed_loop: bool = False) -> Evaluation:
        """The per-task-mean floor on `split`/`scenes` of a test set, into `folder`: the means of the training
        collection's simple scenes (its first `demos_per_task` slots, as the study's models saw them); `closed_loop`:
        also performed in physics (a floor written without it is made again)."""
        return Evaluation(folder, partial(per_task_mean_results, self.dataset, "simple", test_set, split, scenes,
                                          demos_per_task=demos_per_task, closed_loop=closed_loop),
                          closed_loop=closed_loop)


def start_study(runs: Path, profile: str, data: Callable[[Collections], StudyData] | None, dataset: Path | None,
                test_dataset: Path | None, seed: int, epochs: int | None, workers: int, progress: bool, log,
                force: bool, resources: Resources) -> StudyRun:
    """The first step of every study: its epochs, its resources (a missing Ray extra is said before any work), its
    folder and its datasets. `data` picks the study's collections from the profile's row of the table."""
    epochs = get_profile(profile).epochs_for_study(epochs)
    resources.validate()
    runs.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    dataset, test_dataset = ensure_datasets(runs, data(COLLECT[profile]) if data else None, dataset, test_dataset,
                                            seed, workers, progress)
    return StudyRun(runs, profile, seed, epochs, dataset, test_dataset, progress, log, force, t0)


@dataclass(frozen=True)
class Plan:
    """A runs folder's plan (plan.json), checked before any training: what made it, what it owns, what may grow."""
    folder: Path
    settings: dict
    owned: list[Path]              # cleared by --force when the plan differs
    grows: tuple[str, ...] = ()    # keys that may differ by models added at the end


@dataclass(frozen=True)
class Evaluation:
    """One results.json a study needs, made once: where it goes and what makes it."""
    folder: Path
    make: Callable[[], dict]
    announce: str = ""             # logged before it is made
    closed_loop: bool = False      # one written without closed-loop rates (and task done) is made again

    @property
    def path(self) -> Path:
        return self.folder / "results.json"

    def done(self) -> bool:
        return self.path.exists() and (not self.closed_loop or "task_done" in load_results(self.path)["overall"])

    def ensure(self, log) -> Path:
        """Its results.json, made now unless it is there already (a resumed study scores nothing twice)."""
        if not self.done():
            if self.announce:
                log(self.announce)
            write_results(self.make(), self.folder)
        return self.path


def checkpoint_evaluation(run: Path, test_set: Path, split: str, scenes: str, folder: str, announce: str = "",
                          closed_loop: bool = False) -> Evaluation:
    """A trained run's best.pt scored on `split`/`scenes` of a test set, into run/<folder>."""
    def make() -> dict:
        return evaluate(run / "best.pt", test_set, split, scenes, closed_loop=closed_loop)

    return Evaluation(run / folder, make, announce, closed_loop)


class Scoring(Protocol):
    """What a study scores its models by: a file made once (an Evaluation's results.json, a rollout's
    eval_info.json: analysis/bc_study.py)."""

    def ensure(self, log) -> Path: ...


class Study(Protocol):
    """A study: what it plans, trains, scores and reports; `run_study` takes these steps in order."""
    tag: str                       # how the scheduler's log lines name it: the command it runs under

    @property
    def ctx(self) -> StudyRun: ...

    def plans(self) -> list[Plan]: ...

    def jobs(self) -> list[Job]: ...

    def evaluations(self) -> Sequence[Scoring]: ...

    def report(self, trained: dict[str, float]) -> dict:
        """Write the study's files from its evaluations; `trained`: job name -> training wall time (s)."""
        ...


def run_study(study: Study, resources: Resources) -> dict:
    """A study's steps after its datasets (`start_study`): the plans checked and recorded, the trainings through
    the scheduler, every evaluation, the report; returns the report's index."""
    ctx = study.ctx
    for plan in study.plans():
        check_plan(plan.folder, plan.settings, ctx.force, plan.owned, plan.grows)
    trained = run_jobs(study.jobs(), resources, ctx.progress, ctx.log, tag=study.tag)
    for evaluation in study.evaluations():
        evaluation.ensure(ctx.log)
    return study.report(trained)
