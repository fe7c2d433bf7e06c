"""`workbench train`, what it refuses: an occupied --out, what a checkpoint saw, split
leaks, untrusted labels and images, --task on a multi-task model, and the command printed after Ctrl-C."""
from __future__ import annotations

import hashlib
import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import time
from argparse import Namespace
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch

from tests.helpers import ROOT, one_line_error, one_line_here, run_cli
from workbench.cli import interrupted_hint
from workbench.errors import WorkbenchError
from workbench.recorders.hdf5 import CHECKSUM_ATTR, mask_names, stored_digest
from workbench.train.checkpoint import load_checkpoint
from workbench.train.config import TrainConfig
from workbench.train.data import check_demos, seen_identity, select_demos
from workbench.train.trainer import reconcile_log, train

pytestmark = pytest.mark.slow          # collections, trainings or whole studies: `make test-fast` leaves them out

SMOKE = ["--profile", "smoke", "--epochs", "1", "--quiet"]


def smoke(dataset: Path, out: Path, **kw) -> dict:
    kw = {"epochs": 1} | kw
    return train(TrainConfig(dataset=str(dataset), out=str(out), profile="smoke", **kw), progress=False)


def cli_train(dataset: Path, out: Path, *extra: str) -> subprocess.CompletedProcess:
    return run_cli("train", "--dataset", str(dataset), "--out", str(out), *SMOKE, *extra)


def train_refusal(dataset: Path, out: Path, *extra: str) -> str:
    """The one line `cli_train` refuses with, run in this interpreter (no start-up to pay for a refusal)."""
    return one_line_here("train", "--dataset", str(dataset), "--out", str(out), *SMOKE, *extra)


def digests(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir()) if p.is_file()}


@pytest.fixture(scope="module")
def finished(train_dataset, tmp_path_factory) -> Path:
    """A finished one-epoch run, to copy from."""
    out = tmp_path_factory.mktemp("finished") / "run"
    smoke(train_dataset, out)
    return out


# -- 1. an occupied --out ---------------------------------------------------------------------------------------
def test_a_run_without_last_pt_is_refused_and_kept_byte_identical(train_dataset, finished, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(finished, run)
    (run / "last.pt").unlink()                                  # best.pt, metrics.jsonl, config.json remain
    before = digests(run)
    line = one_line_error(cli_train(train_dataset, run))          # once as a user meets it, in its own process
    assert "holds a training run already" in line and "best.pt" in line and "--overwrite" in line
    assert "--resume to continue" not in line                    # it cannot be resumed: no last.pt
    line = train_refusal(train_dataset, run, "--resume")
    assert "no last.pt to resume from" in line and "--overwrite" in line
    assert digests(run) == before


def test_resume_without_any_run_is_refused_and_makes_no_folder(train_dataset, tmp_path):
    line = train_refusal(train_dataset, tmp_path / "none", "--resume")
    assert "no last.pt to resume from" in line and "drop --resume" in line
    assert not (tmp_path / "none").exists()


def test_a_resumable_run_is_refused_without_resume_and_resume_with_overwrite_is_refused(train_dataset, finished,
                                                                                         tmp_path):
    run = tmp_path / "run"
    shutil.copytree(finished, run)
    before = digests(run)
    line = train_refusal(train_dataset, run)
    assert "holds a training run already" in line and "--resume" in line
    assert "give one of them" in train_refusal(train_dataset, run, "--resume", "--overwrite")
    assert digests(run) == before


def test_overwrite_replaces_the_runs_files(train_dataset, finished, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(finished, run)
    (run / "last.pt").unlink()
    (run / "done.json").write_text("{}")                         # reproduce's record of the old run
    old_best = (run / "best.pt").read_bytes()
    (run / "metrics.jsonl").write_text((run / "metrics.jsonl").read_text() * 3)
    proc = cli_train(train_dataset, run, "--overwrite", "--seed", "3")
    assert proc.returncode == 0, proc.stderr
    assert (run / "best.pt").read_bytes() != old_best and (run / "last.pt").exists()
    assert not (run / "done.json").exists()
    assert [json.loads(x)["epoch"] for x in (run / "metrics.jsonl").read_text().splitlines()] == [1]
    assert load_checkpoint(run / "best.pt")["config"]["train"]["seed"] == 3


def test_a_run_killed_in_its_first_epoch_starts_again_with_the_same_command(train_dataset, tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text("{}")                       # what a run writes before its first epoch ends
    (run / "metrics.jsonl").write_text("")
    assert smoke(train_dataset, run)["epochs"] == 1
    assert load_checkpoint(run / "last.pt")["epoch"] == 1


# -- 2. what the checkpoint saw; split leaks ---------------------------------------------------------------------
def test_every_checkpoint_records_the_demos_it_was_trained_and_selected_on(train_dataset, finished):
    with h5py.File(train_dataset, "r") as f:
        names = mask_names(f, "train") + mask_names(f, "valid")
        want_digests = [f["data"][n].attrs[CHECKSUM_ATTR] for n in names]
        want_keys = [f"{int(f['data'][n].attrs['seed'])}/{f['data'][n].attrs['task_name']}/{f['data'][n].attrs['scene']}"
                     for n in names]
        tested = [f"{int(f['data'][n].attrs['seed'])}/{f['data'][n].attrs['task_name']}/{f['data'][n].attrs['scene']}"
                  for n in mask_names(f, "test")]
    for name in ("best.pt", "last.pt"):
        ck = torch.load(finished / name, map_location="cpu", weights_only=True)       # plain strings and ints
        seen = ck["seen"]
        assert set(seen) == {"fingerprint", "seed", "digests", "keys"}
        assert seen["fingerprint"] == ck["dataset"]["fingerprint"] and seen["seed"] == 11
        assert sorted(seen["digests"]) == sorted(want_digests) and len(seen["digests"]) == 15
        assert sorted(seen["keys"]) == sorted(want_keys) and not set(tested) & set(seen["keys"])
        assert all(len(d) == 64 for d in seen["digests"])


def test_seen_identity_is_one_function_for_training_and_evaluation(train_dataset, tmp_path):
    samples = select_demos(train_dataset, "test")
    with h5py.File(train_dataset, "r") as f:
        g = f["data"][samples[0].demo]
        assert seen_identity(g) == (samples[0].digest, samples[0].key)
        assert samples[0].key == f"{int(g.attrs['seed'])}/{samples[0].task}/{samples[0].scene}"
    bare = tmp_path / "bare.hdf5"
    with h5py.File(bare, "w") as f:
        g = f.create_group("data/demo_0")
        g.attrs["task_name"], g.attrs["scene"] = "pour", "simple"
        assert seen_identity(g) == ("", "")                       # no digest, no seed: nothing to match on


def test_a_fine_tune_and_a_smaller_run_record_what_they_saw(train_dataset, finished, tmp_path):
    smoke(train_dataset, tmp_path / "ft", scenes="complex", init_from=str(finished / "best.pt"))
    source = load_checkpoint(finished / "best.pt")["seen"]
    seen = load_checkpoint(tmp_path / "ft" / "best.pt")["seen"]
    assert set(source["keys"]) <= set(seen["keys"])              # the source model's demos are in these weights
    assert len(seen["keys"]) == len(set(zip(seen["digests"], seen["keys"]))) == 15
    smoke(train_dataset, tmp_path / "small", scenes="simple", demos_per_task=1)
    small = load_checkpoint(tmp_path / "small" / "best.pt")["seen"]
    train_s = select_demos(train_dataset, "train", "simple")
    valid_s = select_demos(train_dataset, "valid", "simple")
    assert sorted(small["keys"]) == sorted([s.key for s in train_s if s.slot < 1] + [s.key for s in valid_s])


def test_a_checkpoint_with_a_malformed_seen_record_is_refused(finished, tmp_path):
    ck = torch.load(finished / "best.pt", weights_only=True)
    for bad in ({"fingerprint": "x"}, ck["seen"] | {"digests": ["a"]}, ck["seen"] | {"seed": "11"}):
        torch.save(ck | {"seen": bad}, tmp_path / "bad.pt")
        with pytest.raises(WorkbenchError, match="'seen'"):
            load_checkpoint(tmp_path / "bad.pt")


def edited(dataset: Path, folder: Path, name: str, edit) -> Path:
    """A copy of `dataset` with `edit(file)` applied, every demo's digest recomputed (a hostile but tidy edit:
    checksums alone would not catch it)."""
    out = folder / f"{name}.hdf5"
    shutil.copyfile(dataset, out)
    with h5py.File(out, "r+") as f:
        edit(f)
        for g in f["data"].values():
            g.attrs[CHECKSUM_ATTR] = stored_digest(g)
    return out


def first(f: h5py.File, split: str) -> str:
    return mask_names(f, split)[0]


def test_a_split_leak_is_refused_naming_the_demo(train_dataset, tmp_path):
    def leak(f):
        test_demo = first(f, "test")
        train = mask_names(f, "train") + [test_demo]
        del f["mask/train"]
        f.create_dataset("mask/train", data=np.array(train, dtype="S"))
        f.attrs["leaked"] = test_demo
    bad = edited(train_dataset, tmp_path, "leak", leak)
    with h5py.File(bad, "r") as f:
        demo = f.attrs["leaked"]
    line = train_refusal(bad, tmp_path / "run")
    assert "leak" in line and f"{demo}" in line and "mask/train" in line and "mask/test" in line
    assert not (tmp_path / "run").exists()


# -- 6. labels and images are checked once, up front ------------------------------------------------------------
def _replace(g: h5py.Group, key: str, data: np.ndarray) -> None:
    del g[key]
    g.create_dataset(key, data=data)


def _set_label(split: str, value):
    def edit(f):
        g = f["data"][first(f, split)]
        _replace(g, "goal_joints", np.asarray(value, dtype=np.float32))
    return edit


def _set_image(transform):
    def edit(f):
        g = f["data"][first(f, "train")]
        _replace(g, "obs/agentview_image", transform(g["obs/agentview_image"][()]))
    return edit


def _set_task(f):
    f["data"][first(f, "train")].attrs["task_name"] = "juggle"


def _set_meta(text: str):
    def edit(f):
        f["data"][first(f, "train")].attrs["ep_meta"] = text
    return edit


BAD_DEMOS = [
    ("huge_label", _set_label("train", [0, 1e6, 0, 0, 0, 0]), "shoulder_lift = 1e+06 rad, outside its URDF limits"),
    ("short_label", _set_label("train", [0, 0, 0]), "goal_joints of shape (3,), not (6,)"),
    ("nan_valid_label", _set_label("valid", [0, float("nan"), 0, 0, 0, 0]), "non-finite goal_joints"),
    ("unknown_task", _set_task, "task_name 'juggle'"),
    ("broken_ep_meta", _set_meta("{"), "ep_meta is not valid JSON"),          # the labels' own checks, first
    ("nan_target", _set_meta('{"target_xyz": [0.1, NaN, 0.1], "height_ref": 0.08}'), "fail their checksum"),
    ("float_images", _set_image(lambda x: x.astype(np.float32)), "dtype float32, not uint8"),
    ("gray_images", _set_image(lambda x: x[..., :1]), "1 channel, not 3"),
    ("small_images", _set_image(lambda x: np.ascontiguousarray(x[:, ::2, ::2])), "frames of 48x36, not the header's "
                                                                                   "resolution 96x72"),
]


@pytest.mark.parametrize("name,edit,words", BAD_DEMOS, ids=[b[0] for b in BAD_DEMOS])
def test_a_bad_label_or_image_is_named_in_one_line_before_training(train_dataset, tmp_path, name, edit, words):
    bad = edited(train_dataset, tmp_path, name, edit)
    split = "valid" if "valid" in name else "train"
    with h5py.File(bad, "r") as f:
        demo = first(f, split)
    line = train_refusal(bad, tmp_path / "run")
    assert f"{demo} " in line and words in line, line
    assert "--lr" not in line
    assert not (tmp_path / "run").exists()                     # refused before anything was written


def test_another_tasks_bad_demo_does_not_stop_a_task_specific_run(train_dataset, tmp_path):
    def edit(f):                                                # a stir demo's label: pour's model never reads it
        stir = [n for n in mask_names(f, "train") if f["data"][n].attrs["task_name"] == "stir"][0]
        _replace(f["data"][stir], "goal_joints", np.full(6, np.nan, dtype=np.float32))
    bad = edited(train_dataset, tmp_path, "stir_nan", edit)
    proc = cli_train(bad, tmp_path / "run", "--variant", "task-specific", "--task", "pour")
    assert proc.returncode == 0, proc.stderr
    assert "non-finite" in train_refusal(bad, tmp_path / "all")


def test_depth_frames_are_checked_for_dtype_channels_and_finite_first_frame(tmp_path):
    path = tmp_path / "depth.hdf5"
    goal = np.zeros(6, dtype=np.float32)
    goal[5] = 0.5
    with h5py.File(path, "w") as f:
        f.create_group("data").attrs["env_args"] = json.dumps({"env_kwargs": {"resolution": [8, 6]}})
        for i, depth in enumerate([np.ones((2, 6, 8, 1), np.float32), np.ones((2, 6, 8, 1), np.uint8),
                                   np.full((2, 6, 8, 1), np.nan, np.float32), np.ones((2, 6, 8, 2), np.float32)]):
            g = f.create_group(f"data/demo_{i}")
            g.create_dataset("obs/agentview_image", data=np.zeros((2, 6, 8, 3), np.uint8))
            g.create_dataset("obs/agentview_depth", data=depth)
            g.create_dataset("goal_joints", data=goal)
            g.attrs.update({"task_name": "pour", "scene": "simple",
                            "ep_meta": json.dumps({"target_xyz": [0.2, 0.0, 0.1], "height_ref": 0.1})})
    samples = select_demos(path, "all")
    check_demos(path, samples[:1], depth=True)
    check_demos(path, samples, depth=False)                     # a model without depth never reads them
    for s, words in zip(samples[1:], ("dtype uint8, not floating point", "non-finite depth", "2 channels, not 1")):
        with pytest.raises(WorkbenchError, match=words):
            check_demos(path, [s], depth=True)


def test_a_non_finite_validation_is_one_line_not_a_traceback(train_dataset, tmp_path, monkeypatch):
    import workbench.policies.goal.training as goal

    real = goal.validation_metrics
    monkeypatch.setattr(goal, "validation_metrics", lambda *a: real(*a) | {"prediction_loss": float("nan")})
    with pytest.raises(WorkbenchError, match="validation turned non-finite in epoch 1.*no checkpoint"):
        smoke(train_dataset, tmp_path / "run")
    assert not (tmp_path / "run" / "last.pt").exists()


# -- 9. --task on a model of every task ------------------------------------------------------------------------------
@pytest.mark.parametrize("variant", ["msrnet", "msrnet-nossp"])
def test_task_on_a_multi_task_model_is_refused(train_dataset, tmp_path, variant):
    line = train_refusal(train_dataset, tmp_path / "run", "--variant", variant, "--task", "pour")
    assert "--task pour is for --variant task-specific" in line and variant in line
    assert not (tmp_path / "run").exists()


# -- 10a. the command printed after Ctrl-C ----------------------------------------------------------------------
def test_after_ctrl_c_train_prints_the_command_that_resumes(train_dataset, tmp_path):
    out = tmp_path / "run"
    argv = ["train", "--dataset", str(train_dataset), "--out", str(out), "--profile", "smoke", "--epochs", "400",
            "--quiet"]
    proc = subprocess.Popen([sys.executable, "-m", "workbench.cli", *argv], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=os.environ | {"PYTHONFAULTHANDLER": "1"},
                            # a suite started in the background (`cmd &`) ignores SIGINT, and Python leaves an
                            # inherited SIG_IGN alone: give the child the default a user's terminal gives it
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 300
        while not (out / "last.pt").exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.1)
        assert (out / "last.pt").exists(), proc.poll()
        stderr = None
        for _ in range(12):         # a Ctrl-C that lands in a finaliser is swallowed by Python: press it again
            proc.send_signal(signal.SIGINT)
            try:
                _, stderr = proc.communicate(timeout=10)
                break
            except subprocess.TimeoutExpired:
                continue
        if stderr is None:          # it never exited: abort it, so that faulthandler shows where it was stuck
            proc.send_signal(signal.SIGABRT)
            _, where = proc.communicate(timeout=60)
            raise AssertionError(f"train ignored Ctrl-C for 120 s; its threads when aborted:\n{where[-6000:]}")
    finally:
        proc.kill()
    assert proc.returncode == 130 and stderr is not None, stderr
    line = stderr.strip().splitlines()[-1]
    assert line.startswith("workbench train: interrupted; resume with: workbench train ") and "--resume" in line
    command = shlex.split(line.split("resume with: ", 1)[1])
    assert command[0] == "workbench" and command[1:-1] == argv and command[-1] == "--resume"
    done = load_checkpoint(out / "last.pt")["epoch"]
    again = run_cli(*command[1:], "--stop-after", "1")             # the printed command works (one epoch of it)
    assert again.returncode == 0, again.stderr
    assert load_checkpoint(out / "last.pt")["epoch"] == done + 1


def test_the_ctrl_c_hint_before_the_first_epoch_and_after_overwrite(tmp_path):
    out = tmp_path / "run"
    argv = ["train", "--dataset", "d.hdf5", "--out", str(out), "--overwrite"]
    args = Namespace(command="train", out=out, resume=False)
    started = time.time()
    assert "run the same command again to start over" in interrupted_hint(args, argv, started)
    out.mkdir()
    (out / "last.pt").write_bytes(b"the old run's")                 # older than this command: not this run's
    assert "start over" in interrupted_hint(args, argv, started + 10)
    hint = interrupted_hint(args, argv, started - 10)               # written by this run
    assert hint.endswith(f"workbench train --dataset d.hdf5 --out {out} --resume")
    resumed = Namespace(command="train", out=out, resume=True)
    assert interrupted_hint(resumed, argv[:-1] + ["--resume"], started).endswith(f"--out {out} --resume")
    assert interrupted_hint(Namespace(command="collect"), [], started) == "run the same command again to resume"


# -- a resume mends what a kill between an epoch's writes cut short ---------------------------------------------------
def test_a_resume_after_a_kill_between_last_pt_and_best_pt_and_the_log_mends_both(train_dataset, tmp_path):
    run = tmp_path / "run"
    kw = {"epochs": 2, "select": "last"}                            # every epoch improves: best.pt follows last.pt
    smoke(train_dataset, run, stop_after=1, **kw)
    epoch1_best = (run / "best.pt").read_bytes()
    smoke(train_dataset, run, resume=True, **kw)
    lines = (run / "metrics.jsonl").read_text().splitlines()
    last = (run / "last.pt").read_bytes()
    # as if killed right after last.pt of epoch 2: best.pt and the log still at epoch 1
    (run / "best.pt").write_bytes(epoch1_best)
    (run / "metrics.jsonl").write_text(lines[0] + "\n")
    smoke(train_dataset, run, resume=True, **kw)                    # nothing left to train: only the mending
    assert (run / "best.pt").read_bytes() == last == (run / "last.pt").read_bytes()
    assert (run / "metrics.jsonl").read_text().splitlines() == lines
    # and as if killed by the older order, after epoch 3's line but before its last.pt: the line is dropped
    (run / "metrics.jsonl").write_text("\n".join(lines) + '\n{"epoch": 3, "stale": true}\n')
    smoke(train_dataset, run, resume=True, **kw)
    assert (run / "metrics.jsonl").read_text().splitlines() == lines


def test_reconcile_log_keeps_each_epoch_once_and_leaves_a_whole_log_alone(tmp_path):
    log = tmp_path / "metrics.jsonl"
    log.write_text('{"epoch": 1, "a": 1}\n{"epoch": 2, "a": 2}\n{"epoch": 3, "a": "killed"}\n{"epo')
    reconcile_log(log, 2, {"epoch": 2, "a": "ck"})
    assert log.read_text() == '{"epoch": 1, "a": 1}\n{"epoch": 2, "a": 2}\n'
    before = log.stat().st_mtime_ns
    reconcile_log(log, 2, {"epoch": 2, "a": "ck"})
    assert log.stat().st_mtime_ns == before
    reconcile_log(log, 3, {"epoch": 3, "a": "ck"})
    assert [json.loads(x)["a"] for x in log.read_text().splitlines()] == [1, 2, "ck"]
