"""The HDF5 dataset: schema, masks, determinism across workers, resume after kill -9, shards, robomimic."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from tests.helpers import ROOT, SMALL, assert_same_contents, one_line_error, one_line_in_process, run_cli
from workbench.recorders.hdf5 import IMAGE_KEY, mask_names
from workbench.tasks import PAPER_TASKS

pytestmark = pytest.mark.slow          # collections, trainings or whole studies: `make test-fast` leaves them out

TASKS = PAPER_TASKS


def test_schema(small_dataset):
    with h5py.File(small_dataset, "r") as f:
        data = f["data"]
        assert len(data) == 12
        env = json.loads(data.attrs["env_args"])
        assert {"env_name", "type", "env_kwargs"} <= set(env)
        kw = env["env_kwargs"]
        assert kw["resolution"] == [96, 72] and kw["record_hz"] == 10.0
        assert set(kw) >= {"camera", "resolution", "record_hz", "catalogue", "urdf_sha256"}
        assert data.attrs["schema_version"] == 1 and "workbench_version" in data.attrs
        total = 0
        for name in data:
            g = data[name]
            t = int(g.attrs["num_samples"])
            total += t
            img = g[IMAGE_KEY]
            assert img.shape == (t, 72, 96, 3) and img.dtype == np.uint8
            assert img.chunks == (1, 72, 96, 3) and img.compression == "gzip"
            assert g["obs/joint_pos"].shape == (t, 6) and g["obs/joint_pos"].dtype == np.float32
            assert g["obs/tcp_pos"].shape == (t, 3) and g["obs/tcp_quat"].shape == (t, 4)
            assert g["actions"].shape == (t, 6) and g["actions"].dtype == np.float32
            assert g["states"].dtype == np.float64 and g["states"].shape[0] == t
            assert g["rewards"].shape == (t,) and g["dones"].shape == (t,) and g["dones"][-1] == 1
            assert g["goal_joints"].shape == (6,) and g["goal_joints"].dtype == np.float32
            assert g.attrs["task"] in (1, 2, 3) and g.attrs["task_name"] in TASKS
            assert g.attrs["scene"] in ("simple", "complex") and isinstance(int(g.attrs["seed"]), int)
            meta = json.loads(g.attrs["ep_meta"])
            assert meta["expert_success"] and len(meta["target_xyz"]) == 3 and "height_ref" in meta
            assert all({"variant", "xyz", "yaw"} <= set(o) for o in meta["objects"])
            # frame 0 is the initial state: the recorded joints are the home pose
            assert np.allclose(g["obs/joint_pos"][0], meta["home_joints"], atol=1e-5)
            assert img[0].std() > 10          # a real rendered image, not a blank
        assert data.attrs["total"] == total


def test_masks_are_stratified(small_dataset):
    with h5py.File(small_dataset, "r") as f:
        train, valid, test = (set(mask_names(f, k)) for k in ("train", "valid", "test"))
        assert not (train & valid) and not (train & test) and not (valid & test)
        assert train | valid | test == set(f["data"])
        for task in TASKS:
            assert set(mask_names(f, task)) == {d for d in f["data"] if f["data"][d].attrs["task_name"] == task}
        for scene in ("simple", "complex"):
            names = set(mask_names(f, scene))
            assert names == {d for d in f["data"] if f["data"][d].attrs["scene"] == scene}
            for task in TASKS:
                stratum = names & set(mask_names(f, task))
                assert len(stratum & train) == 1 and len(stratum & test) == 1


def test_split_sizes_of_the_paper():
    from workbench.collect import CollectConfig, plan_slots, split_masks

    cfg = CollectConfig()
    masks = split_masks(cfg, plan_slots(cfg))
    assert (len(masks["train"]), len(masks["valid"]), len(masks["test"])) == (336, 42, 42)
    test_simple = set(masks["test"]) & set(masks["simple"])
    assert len(test_simple) == 30                         # the paper tested on 30 simple demos
    assert len(masks["simple"]) == 300 and len(masks["complex"]) == 120


def test_same_data_for_one_and_two_workers(small_dataset, tmp_path):
    out = tmp_path / "one.hdf5"
    run_cli("collect", "--simple", "2", "--complex", "2", "--seed", "7", "--workers", "1", "--out", str(out),
            *SMALL, check=True)
    assert_same_contents(small_dataset, out)


def test_seed_changes_data(small_dataset, tmp_path):
    out = tmp_path / "other.hdf5"
    run_cli("collect", "--tasks", "pour", "--simple", "2", "--complex", "0", "--seed", "8", "--out", str(out),
            *SMALL, check=True)
    with h5py.File(small_dataset, "r") as a, h5py.File(out, "r") as b:
        assert not np.array_equal(a["data/demo_0/goal_joints"][()], b["data/demo_0/goal_joints"][()])


def test_robomimic_reads_the_file(small_dataset):
    pytest.importorskip("robomimic", reason="robomimic 0.3.0 is installed by `make test`")
    import robomimic.utils.obs_utils as ObsUtils
    from robomimic.utils.dataset import SequenceDataset

    ObsUtils.initialize_obs_utils_with_obs_specs({"obs": {"low_dim": ["joint_pos", "tcp_pos"],
                                                          "rgb": ["agentview_image"]}})
    ds = SequenceDataset(hdf5_path=str(small_dataset), obs_keys=("agentview_image", "joint_pos", "tcp_pos"),
                         dataset_keys=("actions", "rewards", "dones"), seq_length=1, load_next_obs=False,
                         hdf5_cache_mode=None, filter_by_attribute="train")
    assert len(ds) > 0
    item = ds[0]
    assert item["obs"]["agentview_image"].shape[-3:] == (1, 72, 96, 3)[-3:] or \
        item["obs"]["agentview_image"].shape[-3:] == (72, 96, 3)
    assert item["actions"].shape[-1] == 6
    script = Path(sys.modules["robomimic"].__file__).parent / "scripts" / "get_dataset_info.py"
    proc = subprocess.run([sys.executable, str(script), "--dataset", str(small_dataset)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "total trajectories: 12" in proc.stdout and "filter key train with 6 demos" in proc.stdout


def test_shards_merge_to_the_full_dataset(small_dataset, tmp_path):
    shards = []
    for k in range(3):
        out = tmp_path / f"shard{k}.hdf5"
        run_cli("collect", "--simple", "2", "--complex", "2", "--seed", "7", "--workers", "1", "--shard",
                f"{k}/3", "--out", str(out), *SMALL, check=True)
        shards.append(out)
    with h5py.File(shards[0], "r") as f:
        assert sorted(f["data"], key=lambda n: int(n[5:])) == ["demo_0", "demo_3", "demo_6", "demo_9"]
    merged = tmp_path / "merged.hdf5"
    run_cli("merge", *map(str, shards), "--out", str(merged), check=True)
    assert_same_contents(small_dataset, merged)
    proc = run_cli("merge", str(shards[0]), str(shards[1]), "--out", str(tmp_path / "partial.hdf5"))
    assert proc.returncode == 2 and "missing" in proc.stderr and not (tmp_path / "partial.hdf5").exists()


def test_resume_after_kill_9(tmp_path):
    args = ["collect", "--tasks", "pour", "stir", "--simple", "3", "--complex", "0", "--seed", "3",
            "--workers", "1", *SMALL]
    reference = tmp_path / "ref.hdf5"
    run_cli(*args, "--out", str(reference), check=True)
    out = tmp_path / "killed.hdf5"
    parts = tmp_path / "killed.hdf5.parts"
    proc = subprocess.Popen([sys.executable, "-m", "workbench.cli", *args, "--out", str(out)], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and len(list(parts.glob("demo_*.hdf5"))) < 2:
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    made = sorted(parts.glob("demo_*.hdf5"))
    assert 2 <= len(made) < 6 and not out.exists()
    for part in made:                       # what was written survives whole and opens
        with h5py.File(part, "r") as f:
            assert len(f["data"]) == 1
    resumed = run_cli(*args, "--out", str(out), check=True)
    assert f"({len(made)} resumed)" in resumed.stdout
    assert_same_contents(reference, out)
    assert not parts.exists()
    again = run_cli(*args, "--out", str(out), check=True)
    assert "nothing to do" in again.stdout


def test_kill_9_of_a_two_worker_collect_leaves_no_worker_and_no_noise(small_dataset, tmp_path):
    psutil = pytest.importorskip("psutil", reason="psutil is installed by `make test`")
    out, parts, log = tmp_path / "k.hdf5", tmp_path / "k.hdf5.parts", tmp_path / "stderr.txt"
    args = ["collect", "--simple", "2", "--complex", "2", "--seed", "7", "--workers", "2", *SMALL]
    with open(log, "w") as err:
        proc = subprocess.Popen([sys.executable, "-m", "workbench.cli", *args, "--out", str(out)], cwd=ROOT,
                                stdout=subprocess.DEVNULL, stderr=err)
        deadline = time.time() + 120
        while time.time() < deadline and len(list(parts.glob("demo_*.hdf5"))) < 2:
            time.sleep(0.05)
        workers = psutil.Process(proc.pid).children(recursive=True)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        gone, alive = psutil.wait_procs(workers, timeout=15)
    assert not alive, alive                               # the pool died with its parent
    time.sleep(1)
    text = log.read_text()
    assert "Traceback" not in text and "BrokenPipe" not in text and "leaked" not in text, text
    run_cli(*args, "--out", str(out), check=True)
    assert_same_contents(small_dataset, out)


@pytest.mark.parametrize("args", [
    ["collect", "--scenes", "kitchen"],
    ["collect", "--resolution", "640by480"],
    ["collect", "--demos-per-task", "-3"],
    ["collect", "--workers", "0"],
    ["collect", "--shard", "3/3"],
    ["collect", "--record-hz", "0"],
    ["collect", "--tasks", "juggle"],
    ["collect", "--demos-per-task", "2", "--simple", "3"],
    ["collect", "--demos-per-task", "0"],
    ["info", "/nonexistent/file.hdf5"],
])
def test_bad_arguments(args, capsys):
    one_line_in_process(capsys, *args)


def test_unwritable_path(tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if os.access(locked, os.W_OK):
            target = Path("/proc/workbench/cm.hdf5")     # root ignores modes; /proc refuses everyone
        else:
            target = locked / "cm.hdf5"
        one_line_in_process(capsys, "collect", "--demos-per-task", "1", "--out", str(target), *SMALL)
    finally:
        locked.chmod(0o700)


def test_existing_file_of_another_configuration_is_kept(small_dataset, tmp_path):
    out = tmp_path / "copy.hdf5"
    out.write_bytes(small_dataset.read_bytes())
    before = out.read_bytes()
    proc = run_cli("collect", "--simple", "2", "--complex", "2", "--seed", "8", "--out", str(out), *SMALL)
    one_line_error(proc)
    assert "another configuration" in proc.stderr and out.read_bytes() == before


def test_corrupt_file_is_named_and_kept(small_dataset, tmp_path):
    bad = tmp_path / "bad.hdf5"
    bad.write_bytes(small_dataset.read_bytes()[:5000])
    before = bad.read_bytes()
    for args in (["info", str(bad)], ["show", str(bad)],
                 ["collect", "--demos-per-task", "1", "--out", str(bad), *SMALL]):
        proc = run_cli(*args)
        one_line_error(proc)
        assert "corrupt" in proc.stderr and str(bad) in proc.stderr
    assert bad.read_bytes() == before


def test_info_and_show(small_dataset, tmp_path):
    info = run_cli("info", str(small_dataset), check=True).stdout
    assert "12 demos" in info and "pour/simple 2" in info and "96x72" in info and "train 6" in info
    sheet, gif = tmp_path / "sheet.png", tmp_path / "demo.gif"
    run_cli("show", str(small_dataset), "--out", str(sheet), "--gif", str(gif), "--demo", "demo_5", check=True)
    from PIL import Image

    img = Image.open(sheet)
    assert img.size[1] == 6 * round(256 * 72 / 96)       # six rows: three tasks x two scene types
    anim = Image.open(gif)
    with h5py.File(small_dataset, "r") as f:
        n = int(f["data/demo_5"].attrs["num_samples"])
    # Pillow folds identical consecutive frames into one longer frame: compare the running time
    total_ms = 0
    for i in range(anim.n_frames):
        anim.seek(i)
        total_ms += anim.info["duration"]
    assert 1 < anim.n_frames <= n and total_ms == n * 100


def test_depth_is_recorded_in_metres(tmp_path):
    out = tmp_path / "depth.hdf5"
    run_cli("collect", "--tasks", "stir", "--simple", "1", "--complex", "0", "--depth", "--resolution", "64x48",
            "--quiet", "--out", str(out), check=True)
    with h5py.File(out, "r") as f:
        g = f["data/demo_0"]
        depth = g["obs/agentview_depth"]
        assert depth.shape == (g.attrs["num_samples"], 48, 64, 1) and depth.dtype == np.float32
        assert depth.chunks == (1, 48, 64, 1)
        d0 = depth[0]
        eye = np.array(json.loads(f["data"].attrs["env_args"])["env_kwargs"]["camera"]["eye"])
        # the table and the arm lie between 0.3 m and the far corner of the table from the camera
        assert 0.3 < float(d0.min()) and float(np.median(d0)) < np.linalg.norm(eye) + 0.8
        assert float(d0.std()) > 0.02
    info = json.loads(run_cli("info", str(out), "--json", check=True).stdout)
    assert info["depth"] is True and info["demos"] == 1 and "obs/agentview_depth" in info["demo_schema"]
