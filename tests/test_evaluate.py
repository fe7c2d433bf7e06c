"""Evaluation: FK equals PyBullet's TCP, repeatable results, closed loop, reproduce, tables, heatmap, errors."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from tests.helpers import SMOKE_GRID, cli_here, copy_run, one_line_error, one_line_here, one_line_in_process, pybullet_tcp, run_cli
from workbench.analysis.eval.closed_loop import drive_to
from workbench.analysis.eval.evaluate import evaluate
from workbench.recorders.hdf5 import mask_names
from workbench.train.config import TrainConfig
from workbench.train.trainer import train

pytestmark = pytest.mark.slow          # collections, trainings or whole studies: `make test-fast` leaves them out


@pytest.fixture(scope="module")
def checkpoint(smoke_run, tmp_path_factory) -> Path:
    return copy_run(smoke_run, tmp_path_factory.mktemp("ck") / "msrnet") / "best.pt"


def test_results_format_and_fk_equals_pybullet(checkpoint, train_dataset, tmp_path):
    proc = run_cli("evaluate", "--checkpoint", str(checkpoint), "--out", str(tmp_path / "ev"), check=True)
    assert "Pre-rate(4.5)" in proc.stdout and "overall" in proc.stdout
    res = json.loads((tmp_path / "ev" / "results.json").read_text())
    assert res["format"] == "workbench-results" and res["version"] == 1 and res["split"] == "test"
    assert res["radii_cm"] == [4.5, 2.25] and res["dataset"] == str(train_dataset)
    import h5py
    with h5py.File(train_dataset, "r") as f:
        assert sorted(s["demo"] for s in res["samples"]) == sorted(mask_names(f, "test"))
    s0 = res["samples"][0]
    assert set(s0) >= {"demo", "task", "scene", "target_xyz", "pred_joints", "pred_tcp_xyz", "distance_xy",
                       "pred_task", "success"}
    assert set(s0["success"]) == {"4.5", "2.25"}
    for agg in [res["overall"], *res["per_task"].values()]:
        assert set(agg["pre_rate"]) == {"4.5", "2.25"} and len(agg["pre_rate"]["4.5"]["ci95"]) == 2
    assert res["overall"]["n"] == len(res["samples"]) == sum(a["n"] for a in res["per_task"].values())
    joints = np.array([s["pred_joints"] for s in res["samples"]])
    pb = pybullet_tcp(joints)
    assert np.abs(np.array([s["pred_tcp_xyz"] for s in res["samples"]]) - pb).max() < 1e-5
    assert (tmp_path / "ev" / "samples.csv").read_text().count("\n") == len(res["samples"]) + 1


def test_evaluated_twice_gives_identical_results(checkpoint):
    a = evaluate(checkpoint, radii=[4.5, 2.25, 1.0])
    b = evaluate(checkpoint, radii=[4.5, 2.25, 1.0])
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    assert set(a["overall"]["pre_rate"]) == {"4.5", "2.25", "1"}


def test_closed_loop_reaches_the_labels_and_is_reported(checkpoint, train_dataset):
    import h5py
    with h5py.File(train_dataset, "r") as f:
        demos = mask_names(f, "test")
        goals = np.array([f["data"][d]["goal_joints"][()] for d in demos], dtype=float)
        targets = np.array([json.loads(f["data"][d].attrs["ep_meta"])["goal_tcp"] for d in demos])
    reached, outcomes = drive_to(train_dataset, demos, goals)
    # driving to the label from the first state lands where the expert's TCP was, within 1.5 cm
    assert np.linalg.norm(reached - targets, axis=1).max() < 0.015
    res = evaluate(checkpoint, closed_loop=True)
    assert "closed_loop" in res["overall"] and "closed_loop" in res["samples"][0]
    assert all(o["success"] for o in outcomes)               # the labels, performed to the end, do their tasks
    assert res["overall"]["task_done"]["n"] == len(res["samples"]) and "outcome" in res["samples"][0]["closed_loop"]


def test_task_specific_is_scored_on_its_own_task(train_dataset, tmp_path):
    out = tmp_path / "ts"
    train(TrainConfig(dataset=str(train_dataset), out=str(out), profile="smoke", epochs=1,
                      variant="task-specific", task="stir"), progress=False)
    res = evaluate(out / "best.pt")
    assert {s["task"] for s in res["samples"]} == {"stir"} and res["overall"]["rea_rate"] is None


def test_reproduce_smoke_writes_three_tables_comparisons_and_a_heatmap(smoke_grid, train_dataset, small_dataset,
                                                                       tmp_path):
    runs = copy_run(smoke_grid, tmp_path / "runs")      # conftest's grid, made by the same command as `base`
    base = ["reproduce", "--dataset", str(train_dataset), "--test-dataset", str(small_dataset), "--runs", str(runs),
            *SMOKE_GRID]
    scaling = json.loads((runs / "scaling" / "scaling.json").read_text())
    assert [r["demos_per_task"] for r in scaling["rows"]] == [2] and (runs / "scaling" / "msrnet_2" / "done.json").exists()
    for name in ("tables.md", "table_1.png", "table_2.png", "table_3.png", "heatmap_msrnet.png", "reproduce.json",
                 "plan.json"):
        assert (runs / name).exists(), name
    md = (runs / "tables.md").read_text()
    for label in ("task-specific model 2", "MSRnet without SSP", "Complex scenes + fine-tune", "Darknet53",
                  "InceptionV3 + SSP", "per-task mean (floor)", "labels, closed loop (ceiling)",
                  "held-out test set", "own test split", "small.hdf5 all/simple", "train.hdf5 test/simple"):
        assert label in md, label
    vgg = json.loads((runs / "vgg16" / "config.json").read_text())["model"]
    assert "Vgg16 (BatchNorm, pooled)" in md and "InceptionV3 vs Vgg16 (BatchNorm, pooled)" in md
    assert vgg["backbone"] == "vgg16_bn" and json.loads((runs / "plan.json").read_text())["backbones"] == {"vgg16": "vgg16_bn"}
    assert "83.3" in md                                     # the paper's numbers, in percent as the paper prints them
    assert "McNemar" in md and "multi-task MSRnet vs task-specific 1-3" in md
    # the ceiling row is 100% at both radii on every test set
    index = json.loads((runs / "reproduce.json").read_text())
    for key in ("heldout", "cm"):
        for scenes in ("simple", "complex"):
            res = json.loads((runs / index["ceiling"][key][scenes]).read_text())
            assert all(res["overall"]["pre_rate"][r]["rate"] == 1.0 for r in ("4.5", "2.25")), (key, scenes)
            assert res["overall"]["task_done"]["n"] == res["overall"]["n"], (key, scenes)   # performed to the end
    assert "task done (physics) %" in md                   # the column appears where the closed loop was run
    again = run_cli(*base, check=True)
    assert again.stdout.count("done already") == 9         # resumable: nothing is trained twice (8 + scaling)
    csv = run_cli("tables", "--runs", str(runs), "--format", "csv", "--no-figures", check=True).stdout
    tex = run_cli("tables", "--runs", str(runs), "--format", "tex", "--no-figures", check=True).stdout
    assert csv.count("\n") >= 30 and "\\begin{tabular}" in tex
    # the same folder with other settings is refused, never mixed
    other = [a if a != "--epochs" else "--seed" for a in base]
    assert "--force" in one_line_error(run_cli(*other))
    # the grid's trainings on Ray (dependencies, one thread each) are test_scheduler's [ray] case: not repeated here

def test_bad_inputs(checkpoint, train_dataset, tmp_path, capsys):
    ck = torch.load(checkpoint, weights_only=True)
    other_arm = dict(ck, config=dict(ck["config"], model=dict(ck["config"]["model"], joints=["j1"] * 6)))
    torch.save(other_arm, tmp_path / "arm.pt")
    assert "another arm" in one_line_in_process(capsys, "evaluate", "--checkpoint", str(tmp_path / "arm.pt"))
    other_tasks = dict(ck, config=dict(ck["config"], model=dict(ck["config"]["model"], tasks=["a", "b", "c"])))
    torch.save(other_tasks, tmp_path / "tasks.pt")
    assert "task set" in one_line_in_process(capsys, "evaluate", "--checkpoint", str(tmp_path / "tasks.pt"))

    import h5py
    notest = tmp_path / "notest.hdf5"
    notest.write_bytes(train_dataset.read_bytes())
    with h5py.File(notest, "a") as f:
        del f["mask/test"]
    assert "mask/test" in one_line_in_process(capsys, "evaluate", "--checkpoint", str(checkpoint), "--dataset", str(notest))

    other = tmp_path / "other.json"
    other.write_text(json.dumps({"format": "lerobot-eval", "version": 1}))
    assert "not workbench results" in one_line_in_process(capsys, "heatmap", "--results", str(other))
    (tmp_path / "broken.json").write_text("{not json")
    assert "not JSON" in one_line_in_process(capsys, "heatmap", "--results", str(tmp_path / "broken.json"))
    assert "reproduce.json" in one_line_in_process(capsys, "tables", "--runs", str(tmp_path))
    assert "radii" in one_line_in_process(capsys, "evaluate", "--checkpoint", str(checkpoint), "--radii", "-1")
    assert "BACKBONE=PATH" in one_line_in_process(capsys, "reproduce", "--runs", str(tmp_path / "r"), "--pretrained",
                                                     "resnet50=weights.pth")


def test_evaluate_never_overwrites_results_of_another_test_set_unasked(checkpoint, tmp_path):
    out = ["--checkpoint", str(checkpoint), "--out", str(tmp_path / "ev")]
    run_cli("evaluate", *out, check=True)
    before = (tmp_path / "ev" / "results.json").read_bytes()
    assert cli_here("evaluate", *out).returncode == 0                      # the same evaluation again: fine
    assert "another split" in one_line_here("evaluate", *out, "--split", "valid")
    assert (tmp_path / "ev" / "results.json").read_bytes() == before      # untouched
    assert cli_here("evaluate", *out, "--split", "valid", "--overwrite").returncode == 0
    assert json.loads((tmp_path / "ev" / "results.json").read_text())["split"] == "valid"


def test_a_closed_pipe_is_not_a_traceback(train_dataset):
    """`workbench info FILE | head`: when the reader has gone, the CLI exits quietly (141), no BrokenPipeError."""
    import subprocess
    import sys

    script = ("import sys, workbench.cli as c\n"
              "def info(args):\n    raise BrokenPipeError(32, 'Broken pipe')\n"
              "c.cmd_info = info\n"
              f"sys.exit(c.main(['info', {str(train_dataset)!r}]))\n")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 141 and proc.stderr == "", proc.stderr
