"""Every subcommand against each class of bad input: exit 2, one line, no traceback, and the good files that
were there before are byte-identical afterwards (a table of cases, so a new one is one more row)."""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

import h5py
import pytest

from tests.helpers import cli_here, copy_run, one_line_error, one_line_in_process, run_cli

pytestmark = pytest.mark.slow          # collections, trainings or whole studies: `make test-fast` leaves them out


@pytest.fixture(scope="module")
def world(train_dataset, small_dataset, smoke_run, tmp_path_factory) -> dict[str, Path]:
    """A trained smoke run, its evaluation, a foreign HDF5 and hand-edited JSON, beside the dataset."""
    root = tmp_path_factory.mktemp("fuzz")
    run = copy_run(smoke_run, root / "run")
    run_cli("evaluate", "--checkpoint", str(run / "best.pt"), "--out", str(root / "ev"), check=True)
    with h5py.File(root / "foreign.hdf5", "w") as f:
        f.create_dataset("images", data=[1, 2, 3])
    res = json.loads((root / "ev" / "results.json").read_text())
    del res["overall"]["pre_rate"]
    (root / "edited.json").write_text(json.dumps(res))
    (root / "runs").mkdir()
    (root / "runs" / "reproduce.json").write_text(json.dumps({"tables": {"table_1": {}}}))
    (root / "version_true.json").write_text(json.dumps(res | {"version": True}))
    counted = json.loads((root / "ev" / "results.json").read_text())
    counted["overall"]["n"] += 5
    (root / "n_off.json").write_text(json.dumps(counted))
    (root / "afile").write_text("not a folder")
    for name, attr, value in (("meta_int", "ep_meta", 7), ("meta_text", "ep_meta", "{not json"),
                              ("env_args_int", None, 7)):
        path = root / f"{name}.hdf5"
        path.write_bytes(small_dataset.read_bytes())
        with h5py.File(path, "r+") as f:
            if attr is None:
                f["data"].attrs["env_args"] = value
            else:
                f["data"][sorted(f["data"])[0]].attrs[attr] = value
    return {"data": train_dataset, "small": small_dataset, "run": run, "ck": run / "best.pt", "ev": root / "ev",
            "results": root / "ev" / "results.json", "root": root}


# (argv with {placeholders}, words the one line must hold)
CASES = [
    ("collect --seed -1 --out {root}/c.hdf5", "--seed"),
    ("collect --record-hz nan --out {root}/c.hdf5", "--record-hz"),
    ("collect --record-hz inf --out {root}/c.hdf5", "--record-hz"),
    ("collect --record-hz 1000 --out {root}/c.hdf5", "240"),
    ("collect --demos-per-task 100000000 --out {root}/c.hdf5", "--demos-per-task"),
    ("collect --resolution 10x10 --out {root}/c.hdf5", "--resolution"),
    ("collect --shard 3/2 --out {root}/c.hdf5", "--shard"),
    ("train --dataset {data} --profile smoke --lr nan --out {root}/t", "--lr"),
    ("train --dataset {data} --profile smoke --seed 18446744073709551616 --out {root}/t", "--seed"),
    ("train --dataset {data} --profile smoke --device mps --out {root}/t", "mps"),
    ("train --dataset {data} --profile smoke --optimizer adam9 --out {root}/t", "adam9"),
    ("train --dataset {data} --profile smoke --epochs 0 --out {root}/t", "--epochs"),
    ("train --dataset {data} --profile smoke --resume --backbone vgg16 --out {run}", "cannot resume"),
    ("train --dataset {data} --profile smoke --resume --profile cpu --out {run}", "cannot resume"),
    ("train --dataset {root}/foreign.hdf5 --profile smoke --out {root}/t", "foreign.hdf5"),
    ("train --dataset {data} --profile smoke --init-from {data} --out {root}/t", "checkpoint"),
    ("evaluate --checkpoint {ck} --radii nan", "--radii"),
    ("evaluate --checkpoint {data}", "checkpoint"),
    ("evaluate --checkpoint {ck} --device mps", "mps"),
    ("evaluate --checkpoint {ck} --split valid --out {ev}", "another split"),
    ("heatmap --results {ev}", "folder"),
    ("heatmap --results {results} --cells 100000", "--cells"),
    ("heatmap --results {results} --out {root}/missing/h.png", "does not exist"),
    ("heatmap --results {results} --out {root}", "folder"),
    ("heatmap --results {results} --out {root}/h.jpg", "extension"),
    ("heatmap --results {root}/edited.json", "overall.pre_rate"),
    ("show {data} --out {root}/missing/s.png", "does not exist"),
    ("show {data} --out {root}/s.jpg", "extension"),
    ("show {data} --gif {root}/g.png", "extension"),
    ("info {root}/foreign.hdf5", "foreign.hdf5"),
    ("tables --runs {root}/runs", "reproduce"),
    ("compare {results} {root}/edited.json", "overall.pre_rate"),
    ("scaling --dataset {data} --test-dataset {small} --counts 50 --profile smoke --runs {root}/s", "fewer than"),
    ("reproduce --profile gpu9000 --runs {root}/r", "gpu9000"),
    # -- data integrity --
    ("merge {data} {data} --out {root}/m.hdf5", "more than one source"),
    ("merge {root}/foreign.hdf5 --out {root}/m.hdf5", "no /data group"),
    ("merge {ck} --out {root}/m.hdf5", "not an HDF5 file"),
    ("merge {data} --out {data}", "exists"),
    ("merge {data} --out {root}/missing/m.hdf5", "does not exist"),
    ("verify {root}", "a folder"),
    ("verify {root}/foreign.hdf5", "no /data group"),
    ("verify {ck}", "not an HDF5 file"),
    ("info {root}", "a folder"),
    ("collect --simple 1 --complex 0 --out {data}", "another configuration"),
    # -- the second round: training --
    ("train --dataset {data} --profile smoke --out {run}", "holds a training run already"),
    ("train --dataset {data} --profile smoke --resume --out {root}/never", "no last.pt to resume from"),
    ("train --dataset {data} --profile smoke --resume --overwrite --out {run}", "give one of them"),
    ("train --dataset {data} --profile smoke --task pour --out {root}/t", "for --variant task-specific"),
    ("train --dataset {data} --profile smoke --variant msrnet-nossp --task stir --out {root}/t", "msrnet-nossp"),
    ("train --dataset {data} --profile smoke --resume --out {ev}", "no last.pt to resume from"),
    # -- the second round: evaluation and figures --
    ("evaluate --checkpoint {ck} --split all", "seen in training"),
    ("evaluate --checkpoint {ck} --out {results}", "not a folder"),
    ("evaluate --checkpoint {ck} --closed-loop --out {results}/ev", "not a folder"),
    # -- precision --
    ("train --dataset {data} --profile smoke --precision fp8 --out {root}/p", "--precision"),
    ("train --dataset {data} --profile smoke --precision fp16 --device cpu --out {root}/p", "needs a GPU"),
    ("evaluate --checkpoint {ck} --precision bf8 --out {root}/pe", "--precision"),
    ("evaluate --checkpoint {ck} --precision fp16 --device cpu --out {root}/pe", "needs a GPU"),
    # -- the third round: attributes of the wrong type, files for folders, hand-edited results --
    ("info {root}/meta_int.hdf5", "ep_meta is not JSON text"),
    ("info {root}/meta_text.hdf5", "ep_meta is not valid JSON"),
    ("rollout --policy expert --dataset {root}/meta_text.hdf5 --out {root}/ro", "ep_meta is not valid JSON"),
    ("verify {root}/env_args_int.hdf5", "env_args is not JSON text"),
    ("info {root}/env_args_int.hdf5", "env_args is not JSON text"),
    ("train --dataset {root}/env_args_int.hdf5 --profile smoke --out {root}/ea", "env_args is not JSON text"),
    ("evaluate --checkpoint {ck} --dataset {root}/env_args_int.hdf5 --split all --out {root}/ea",
     "env_args is not JSON text"),
    ("reproduce --profile smoke --runs {root}/afile", "is a file, not a folder"),
    ("scaling --dataset {data} --test-dataset {small} --runs {root}/afile/x", "is a file, not a folder"),
    ("heatmap --results {root}/version_true.json --out {root}/h.png", "version True"),
    ("proxy --results {root}/n_off.json", "overall.n"),
    ("collect --perturb light= --simple 1 --complex 0 --out {root}/pl.hdf5", "give a level after '='"),
    ("collect --tasks all --demos-per-task 100000 --out {root}/big.hdf5", "more than the"),
]


def _digest(paths: list[Path]) -> dict[str, str]:
    return {str(p): hashlib.sha256(p.read_bytes()).hexdigest() for p in paths}


IN_A_PROCESS = 4       # the first cases run as a user runs them, in an interpreter of their own; the rest in this one


def test_every_bad_input_is_one_line_and_exit_2_and_touches_no_good_file(world, capsys):
    good = [world["data"], world["ck"], world["run"] / "last.pt", world["results"]]
    before = _digest(good)
    failures = []
    for i, (argv, words) in enumerate(CASES):
        args = argv.format(**{k: str(v) for k, v in world.items()}).split()
        try:
            line = one_line_error(run_cli(*args)) if i < IN_A_PROCESS else one_line_in_process(capsys, *args)
            if words not in line:
                failures.append(f"{argv}: {line!r} lacks {words!r}")
        except AssertionError as exc:
            failures.append(f"{argv}: {str(exc)[:300]}")
    assert not failures, "\n".join(failures)
    assert _digest(good) == before
    assert len(CASES) >= 43


# every writer with an output where even root may not write (sysfs refuses new files)
READ_ONLY_CASES = [
    "collect --simple 1 --complex 0 --out {ro}/c.hdf5",
    "train --dataset {data} --profile smoke --out {ro}/t",
    "evaluate --checkpoint {ck} --out {ro}/ev",
    "heatmap --results {results} --out {ro}/h.png",
    "show {data} --out {ro}/s.png",
    "merge {data} --out {ro}/m.hdf5",
    "reproduce --profile smoke --dataset {data} --test-dataset {data} --runs {ro}/r",
]


def read_only_folder() -> Path | None:
    for candidate in (Path("/sys"), Path("/proc")):
        try:
            (candidate / "workbench-probe").touch()
        except OSError:
            return candidate
        (candidate / "workbench-probe").unlink()
    return None


def test_a_read_only_output_is_one_line_for_every_writer(world, capsys):
    ro = read_only_folder()
    if ro is None:
        pytest.skip("no folder here refuses writes to this user (as root, only sysfs does, and it is absent)")
    good = [world["data"], world["ck"], world["results"]]
    before = _digest(good)
    failures = []
    for argv in READ_ONLY_CASES:
        args = argv.format(ro=ro, **{k: str(v) for k, v in world.items()}).split()
        try:
            line = one_line_in_process(capsys, *args)
            if str(ro) not in line:
                failures.append(f"{argv}: {line!r} does not name {ro}")
        except AssertionError as exc:
            failures.append(f"{argv}: {str(exc)[:300]}")
    assert not failures, "\n".join(failures)
    assert _digest(good) == before


def test_two_concurrent_collects_on_one_out_one_proceeds_the_other_says_so(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    from tests.helpers import ROOT

    out = tmp_path / "cm.hdf5"
    args = ["collect", "--simple", "1", "--complex", "0", "--resolution", "64x48", "--workers", "1", "--quiet",
            "--out", str(out)]
    first = subprocess.Popen([sys.executable, "-m", "workbench.cli", *args], cwd=ROOT, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    lock = tmp_path / "cm.hdf5.parts" / ".lock"
    for _ in range(600):
        if lock.exists() or first.poll() is not None:
            break
        time.sleep(0.05)
    time.sleep(0.2)                         # the lock file is made a moment before it is locked
    assert first.poll() is None, "the first collect ended before it was seen holding its lock"
    first.send_signal(signal.SIGSTOP)       # paused while it holds the lock: the second meets it whatever the speed
    try:
        second = run_cli(*args)
    finally:
        first.send_signal(signal.SIGCONT)
    stdout, stderr = first.communicate(timeout=600)
    assert first.returncode == 0, stderr
    assert "another run holds it" in one_line_error(second)
    info = run_cli("info", str(out), "--json", check=True)
    assert json.loads(info.stdout)["demos"] == 3


def test_a_checkpoint_tested_on_frames_of_another_resolution_says_so(world, original, tmp_path):
    other = original                                    # the integrity tests' job: frames of 64x48
    out = run_cli("evaluate", "--checkpoint", str(world["ck"]), "--dataset", str(other), "--split", "all",
                  "--out", str(tmp_path / "ev"), check=True).stdout
    assert "note: trained on frames of 96x72, tested on 64x48" in out
    assert json.loads((tmp_path / "ev" / "results.json").read_text())["notes"]
    same = cli_here("evaluate", "--checkpoint", str(world["ck"]), "--out", str(tmp_path / "ev2"))
    assert same.returncode == 0, same.stderr
    assert "note:" not in same.stdout
