"""Tasks as plug-ins: the registry's rules, and a task from outside the package collected, trained on, evaluated
and rolled out with no change to the workbench (tests/plugin_task: a module and the dist-info an install leaves)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import zlib

import h5py
import pytest
import torch

from tests.helpers import ROOT, installed_plugin, one_line_error, run_cli, with_path
from workbench.errors import WorkbenchError
from workbench.tasks import PAPER_TASKS, TASKS
from workbench.tasks.registry import PLUGIN_INDEX_BASE, TaskRegistry, env_name
from workbench.tasks.stir import Stir

PLUGIN = ROOT / "tests" / "plugin_task"


def test_builtin_tasks_are_registered_in_order():
    names = list(TASKS)
    assert tuple(names[:3]) == PAPER_TASKS and [TASKS[n].index for n in names[:6]] == [1, 2, 3, 4, 5, 6]
    assert set(names) >= {"add_sugar", "stow_spoon", "place_cup"}
    assert env_name("take_spoon") == "TakeSpoon" and TASKS.ordered({"stir", "pour"}) == ("pour", "stir")


def test_registry_refuses_what_it_cannot_keep():
    reg = TaskRegistry()
    reg._loaded = True                          # this registry reads no entry points
    reg.register(Stir)
    assert reg.register(Stir) is Stir           # the same class again is no conflict

    class Again(Stir):
        name = "stir"
    with pytest.raises(WorkbenchError, match="registered twice"):
        reg.register(Again)

    class Clash(Stir):
        name = "stir_twice"
        index = 3
    with pytest.raises(WorkbenchError, match="index 3"):
        reg.register(Clash)

    class Bad(Stir):
        name = "Stir Me"
    with pytest.raises(WorkbenchError, match="lower_case"):
        reg.register(Bad)
    with pytest.raises(WorkbenchError, match="Task subclass"):
        reg.register(dict)                      # type: ignore[arg-type]

    class Own(Stir):
        name = "stir_again"                    # no index of its own: a stable one from the name
    reg.register(Own)
    assert reg["stir_again"].index == PLUGIN_INDEX_BASE + zlib.crc32(b"stir_again") % 1_000_000
    with pytest.raises(WorkbenchError, match="unknown task 'nope'"):
        reg.ordered({"nope"})


BROKEN_TASKS = {
    "missing": "broken = no_such_module:Task",
    "not a task": "broken = workbench.constants:PAPER_TASKS",
    "raises": "broken = workbench.registry:no_such_attribute",
    "repeats a name": "broken = workbench.tasks.stir:Stir",
}


@pytest.mark.parametrize("kind", list(BROKEN_TASKS))
def test_a_broken_task_plugin_breaks_only_itself(tmp_path, kind: str):
    """Left out with one warning naming its distribution; every other command works; a command that needs it
    fails in one line naming it."""
    env = installed_plugin(tmp_path, "broken-task", "workbench.tasks", BROKEN_TASKS[kind])
    helped = run_cli("--help", env=env)
    assert helped.returncode == 0 and "rollout" in helped.stdout
    warned = [ln for ln in helped.stderr.splitlines() if "PluginWarning" in ln]
    assert len(warned) == 1 and "task plugin 'broken'" in warned[0] and "broken-task" in warned[0], helped.stderr
    if kind == "missing":                                # a command that needs it: one line (once is enough)
        proc = run_cli("collect", "--tasks", "broken", "--out", str(tmp_path / "x.hdf5"), env=env)
        assert proc.returncode == 2 and "broken" in proc.stderr.splitlines()[-1] and "Traceback" not in proc.stderr


def test_a_good_plugin_survives_a_broken_one_read_before_it(tmp_path):
    """Two plug-ins: "aaa" is broken and sorts first; the good one's task and environment are there all the same."""
    env = installed_plugin(tmp_path / "bad", "aaa-task", "workbench.tasks", "aaa = no_such_module:Task")
    env["PYTHONPATH"] = os.pathsep.join([str(PLUGIN), env["PYTHONPATH"]])
    code = ("import warnings; warnings.simplefilter('ignore'); import gymnasium as gym, workbench.envs; "
            "from workbench.tasks import TASKS; print('tap_cup' in TASKS, 'tap_cup' in TASKS, "
            "'workbench/TapCup-v0' in gym.registry)")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["True", "True", "True"], out.stderr


@pytest.mark.slow
def test_a_task_from_outside_runs_end_to_end(tmp_path):
    """collect (with a built-in new task), train at the smoke profile, evaluate, roll out in its own environment."""
    env = with_path(PLUGIN)
    data, run = tmp_path / "d.hdf5", tmp_path / "run"
    run_cli("collect", "--tasks", "tap_cup", "add_sugar", "--simple", "4", "--complex", "0", "--resolution", "64x48",
            "--workers", "2", "--quiet", "--out", str(data), check=True, env=env)
    with h5py.File(data, "r") as f:
        tasks = {f["data"][d].attrs["task_name"]: int(f["data"][d].attrs["task"]) for d in f["data"]}
    assert tasks == {"add_sugar": 4, "tap_cup": PLUGIN_INDEX_BASE + zlib.crc32(b"tap_cup") % 1_000_000}

    run_cli("train", "--dataset", str(data), "--profile", "smoke", "--epochs", "1", "--out", str(run), "--quiet", check=True, env=env)
    ck = torch.load(run / "best.pt", map_location="cpu", weights_only=False)
    assert ck["config"]["model"]["tasks"] == ["add_sugar", "tap_cup"]        # the file's tasks, in index order

    run_cli("train", "--dataset", str(data), "--profile", "smoke", "--tasks", "add_sugar", "--epochs", "1",
            "--out", str(tmp_path / "one"), "--quiet", check=True, env=env)
    one = torch.load(tmp_path / "one" / "best.pt", map_location="cpu", weights_only=False)
    assert one["config"]["model"]["tasks"] == ["add_sugar"]                   # --tasks: a subset of the file's
    line = one_line_error(run_cli("train", "--dataset", str(data), "--profile", "smoke", "--tasks", "stir",
                                  "--out", str(tmp_path / "none"), env=env))
    assert "no training demos of stir" in line

    run_cli("evaluate", "--checkpoint", str(run / "best.pt"), "--out", str(tmp_path / "ev"), check=True, env=env)
    res = json.loads((tmp_path / "ev" / "results.json").read_text())
    assert set(res["per_task"]) == {"add_sugar", "tap_cup"}

    run_cli("rollout", "--env", "workbench/TapCup-v0", "--policy", "expert", "--episodes", "2", "--videos", "0",
            "--resolution", "64x48", "--out", str(tmp_path / "roll"), "--quiet", check=True, env=env)
    info = json.loads((tmp_path / "roll" / "eval_info.json").read_text())
    assert [t["task"] for t in info["per_task"]] == ["tap_cup"]
    assert info["overall"]["pc_success"] == 100.0

    # without the plug-in installed its data and its model are refused in one line, naming the task
    line = one_line_error(run_cli("evaluate", "--checkpoint", str(run / "best.pt"), "--out", str(tmp_path / "ev2")))
    assert "tap_cup" in line and "install" in line
