"""Shared fixtures: small datasets made once per test run, at a small resolution so the suite stays fast.

Under pytest-xdist every worker would build a session fixture again; `shared` builds each file once for all
workers (the recipe of pytest-xdist's docs: a lock in the run's common temp folder, the first worker makes the
file, the others wait for it and read it). Tests read these files and never change them."""
from __future__ import annotations

import os

if os.environ.get("PYTEST_XDIST_WORKER"):
    # One core a worker: `make test` runs a worker per core, and a torch (or OpenMP) pool of every core in each,
    # inherited by each CLI subprocess, oversubscribes them; on 2 busy cores a smoke training took twice the wall
    # time at 2 threads as at 1. Set before torch or numpy load; a value the user set is kept.
    for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(_var, "1")

import fcntl
import shutil
from pathlib import Path
from typing import Callable

import pytest

from tests.helpers import SMALL, SMOKE_GRID, collect_job, run_cli

# The files that take longest (docs/throughput.md), longest first; `make test` passes --no-loadscope-reorder, so
# pytest-xdist's loadfile hands the files out in this order (its default re-sorts them by their number of tests,
# and the one-test wheel file ran its 2 minutes last and alone while the other core idled). The short files fill
# in behind the long ones. test_evaluate (which makes the shared smoke grid) comes well before test_wheel (which
# reads it), so no worker waits on the other for it.
LONGEST_FIRST = ("test_perturb.py", "test_views.py", "test_evaluate.py", "test_scheduler.py", "test_ray.py",
                 "test_dataset.py", "test_ddp.py", "test_task_plugins.py", "test_precision.py", "test_wheel.py",
                 "test_rollout.py", "test_export.py", "test_rewards.py", "test_scaling.py", "test_training.py",
                 "test_damaged_files.py", "test_held_out.py", "test_cli_fuzz.py", "test_train_refusals.py")


def pytest_collection_modifyitems(items: list) -> None:
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))     # stable: the rest keep their order


def shared(tmp_path_factory, worker_id: str, name: str, make: Callable[[Path], None]) -> Path:
    """The file `name`, made by `make(path)` once for the whole run, whichever worker asks first."""
    if worker_id == "master":                            # no xdist: a session fixture is already once
        out = tmp_path_factory.mktemp(name) / name
        make(out)
        return out
    root = tmp_path_factory.getbasetemp().parent / "shared"
    root.mkdir(exist_ok=True)
    out = root / name
    with open(root / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (root / f"{name}.done").exists():
            if out.is_dir():
                shutil.rmtree(out)
            out.unlink(missing_ok=True)
            make(out)
            (root / f"{name}.done").touch()
    return out


@pytest.fixture(scope="session")
def small_dataset(tmp_path_factory, worker_id) -> Path:
    """2 simple + 2 complex demos per task, collected with 2 workers."""
    return shared(tmp_path_factory, worker_id, "small.hdf5", lambda out: run_cli(
        "collect", "--simple", "2", "--complex", "2", "--seed", "7", "--workers", "2", "--out", str(out), *SMALL,
        check=True))


@pytest.fixture(scope="session")
def train_dataset(tmp_path_factory, worker_id) -> Path:
    """4 simple + 3 complex demos per task: every stratum has a train, a valid and a test demo."""
    return shared(tmp_path_factory, worker_id, "train.hdf5", lambda out: run_cli(
        "collect", "--simple", "4", "--complex", "3", "--seed", "11", "--workers", "2", "--out", str(out), *SMALL,
        check=True))


@pytest.fixture(scope="session")
def smoke_run(tmp_path_factory, worker_id, train_dataset) -> Path:
    """A smoke MSRnet trained one epoch on `train_dataset`, once for the run. Shared: a test that writes beside
    it (evaluate's default --out is the run's folder) takes a copy (`tests.helpers.copy_run`)."""
    from workbench.train.config import TrainConfig
    from workbench.train.trainer import train

    return shared(tmp_path_factory, worker_id, "smoke_run", lambda out: train(
        TrainConfig(dataset=str(train_dataset), out=str(out), profile="smoke", epochs=1), progress=False))


@pytest.fixture(scope="session")
def smoke_grid(tmp_path_factory, worker_id, train_dataset, small_dataset) -> Path:
    """The smoke grid (Tables I-III's eight models, one epoch, and the scaling study at 2 demos a task), reproduced
    once for the run: test_evaluate checks it and test_wheel writes its tables from the wheel. Shared: a test that
    runs the grid again or writes its tables takes a copy (`tests.helpers.copy_run`)."""
    return shared(tmp_path_factory, worker_id, "smoke_grid", lambda out: run_cli(
        "reproduce", "--dataset", str(train_dataset), "--test-dataset", str(small_dataset), "--runs", str(out),
        *SMOKE_GRID, check=True))


@pytest.fixture(scope="session")
def original(tmp_path_factory, worker_id) -> Path:
    """The integrity tests' job (tests.helpers.INTEGRITY_JOB): 9 demos, about 250 KB, never changed by a test."""
    return shared(tmp_path_factory, worker_id, "cm.hdf5", lambda out: collect_job(out, check=True))


@pytest.fixture
def copy(original, tmp_path) -> Path:
    """A copy of `original` for a test to damage."""
    out = tmp_path / "cm.hdf5"
    out.write_bytes(original.read_bytes())
    return out
