"""A wheel built from the repository works on its own: installed non-editable into a fresh virtual environment,
run from outside the source tree, it collects, trains, evaluates and writes the tables (package data
included), and it adds no generic top-level import names (analysis, scenes, urdf, recorders)."""
from __future__ import annotations

import json
import os
import site
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from tests.helpers import ROOT, copy_run

pytestmark = pytest.mark.slow          # collections, trainings or whole studies: `make test-fast` leaves them out


def _run(cmd: list[str], cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)
    assert proc.returncode == 0, f"{' '.join(map(str, cmd))} failed ({proc.returncode}):\n{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}"
    return proc


def test_wheel_in_a_fresh_venv_runs_the_smoke_loop_outside_the_tree(smoke_grid, tmp_path):
    dist = tmp_path / "dist"
    try:
        import setuptools  # noqa: F401  (build here, offline, with the environment's setuptools)
        isolation = ["--no-build-isolation"]
    except ImportError:
        isolation = []
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", *isolation, "-q", "-w", str(dist), str(ROOT)], tmp_path)
    wheel = next(dist.glob("msrnet_workbench-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith((".dist-info", ".data"))}
    assert tops == {"workbench"}, tops                                    # one import name, ours
    for needed in ("workbench/policies/msrnet/model.py", "workbench/train/trainer.py", "workbench/analysis/report/paper_tables.json",
                   "workbench/urdf/so101_arm.urdf", "workbench/scenes/catalogue.toml", "workbench/recorders/hdf5.py"):
        assert needed in names, needed

    # a fresh venv whose third-party packages (torch, pybullet, ...) come from this environment's site-packages,
    # read as a plain path: its .pth files (the editable install of this checkout) are not run
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", str(venv)], tmp_path)
    py = venv / "bin" / "python"
    fresh_site = Path(_run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                           tmp_path).stdout.strip())
    (fresh_site / "deps.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    _run([str(py), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel)], tmp_path)

    away = tmp_path / "elsewhere"
    away.mkdir()
    where = _run([str(py), "-c", "import importlib.util as u, workbench; print(workbench.__file__); "
                  "print([n for n in ('analysis', 'scenes', 'urdf', 'recorders') if u.find_spec(n)])"], away).stdout
    assert where.splitlines()[0].startswith(str(fresh_site)) and where.splitlines()[1] == "[]", where

    wb = str(venv / "bin" / "workbench")
    # the wheel collects, trains and scores a model (`evaluate --floor`: the floor from the training collection),
    # and writes Tables I-III beside the paper's numbers (package data) from conftest's smoke grid, which the
    # source tree reproduced (test_evaluate checks the grid itself; here it is the wheel's reading of it)
    _run([wb, "collect", "--simple", "4", "--complex", "3", "--resolution", "64x48", "--workers", "1", "--quiet",
          "--out", "cm.hdf5"], away)
    _run([wb, "train", "--dataset", "cm.hdf5", "--profile", "smoke", "--epochs", "1", "--out", "run", "--quiet"], away)
    out = _run([wb, "evaluate", "--checkpoint", "run/best.pt", "--floor", "--out", "ev"], away).stdout
    assert "Pre-rate(4.5)" in out and json.loads((away / "ev" / "results.json").read_text())["samples"]
    grid = copy_run(smoke_grid, away / "grid")
    tables = _run([wb, "tables", "--runs", str(grid), "--no-figures"], away).stdout
    assert "83.3" in tables and "InceptionV3 + SSP" in tables          # the paper's numbers: package data
