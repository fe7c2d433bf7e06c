"""Shared fixtures: small datasets made once per session, at a small resolution so the suite stays fast."""
from __future__ import annotations

from pathlib import Path

import pytest

from tests.helpers import SMALL, collect_job, run_cli


@pytest.fixture(scope="session")
def small_dataset(tmp_path_factory) -> Path:
    """2 simple + 2 complex demos per task, collected with 2 workers."""
    out = tmp_path_factory.mktemp("small") / "small.hdf5"
    run_cli("collect", "--simple", "2", "--complex", "2", "--seed", "7", "--workers", "2", "--out", str(out),
            *SMALL, check=True)
    return out


@pytest.fixture(scope="session")
def train_dataset(tmp_path_factory) -> Path:
    """4 simple + 3 complex demos per task: every stratum has a train, a valid and a test demo."""
    out = tmp_path_factory.mktemp("train") / "train.hdf5"
    run_cli("collect", "--simple", "4", "--complex", "3", "--seed", "11", "--workers", "2", "--out", str(out),
            *SMALL, check=True)
    return out


@pytest.fixture(scope="session")
def original(tmp_path_factory) -> Path:
    """The integrity tests' job (tests.helpers.INTEGRITY_JOB): 9 demos, about 250 KB, never changed by a test."""
    out = tmp_path_factory.mktemp("integrity") / "cm.hdf5"
    collect_job(out, check=True)
    return out


@pytest.fixture
def copy(original, tmp_path) -> Path:
    """A copy of `original` for a test to damage."""
    out = tmp_path / "cm.hdf5"
    out.write_bytes(original.read_bytes())
    return out
