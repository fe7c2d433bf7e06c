"""`workbench export --format lerobot`: the LeRobot v3.0 dataset read back with pyarrow, pandas and PyAV alone
equals the HDF5 file (states and actions to float32, frames within 2 levels at their timestamps, episodes, tasks
and splits as in the source, stats as computed from the source), passes lerobot-doctor, and is written
deterministically and whole or not at all."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import av
import h5py
import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from tests.helpers import one_line_here, run_cli
from workbench.export import stats as st

TOLERANCE_S = 1e-4                 # LeRobot's frame lookup tolerance


@pytest.fixture(scope="module")
def source(tmp_path_factory) -> Path:
    """Two cameras and depth, the three tasks, every split represented; at 160x120, the quickstart's size (yuv420p's
    halved colour alone costs 2.6 levels at 64x48, 1.8 at 160x120)."""
    out = tmp_path_factory.mktemp("export") / "d.hdf5"
    run_cli("collect", "--simple", "2", "--complex", "1", "--seed", "11", "--workers", "2", "--resolution", "160x120",
            "--cameras", "agentview,sideview", "--depth", "--water", "none", "--out", str(out), "--quiet", check=True)
    return out


@pytest.fixture(scope="module")
def exported(source: Path, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("lerobot") / "ds"
    run_cli("export", str(source), "--format", "lerobot", "--out", str(out), "--quiet", check=True)
    return out


def demos_in_order(source: Path) -> list[tuple[str, str]]:
    with h5py.File(source, "r") as f:
        masks = {s: [n.decode() for n in f[f"mask/{s}"][()]] for s in ("train", "valid", "test")}
        order = sorted(f["data"], key=lambda n: int(n.split("_")[1]))
    return [(d, s) for s in ("train", "valid", "test") for d in order if d in masks[s]]


def test_the_layout_and_info_are_lerobots_v3(exported: Path, source: Path):
    info = json.loads((exported / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == 10
    for key in ("robot_type", "total_episodes", "total_frames", "total_tasks", "chunks_size", "data_files_size_in_mb",
                "video_files_size_in_mb", "splits", "data_path", "video_path", "features"):
        assert key in info, key
    feats = info["features"]
    assert feats["observation.state"]["names"][0] == "shoulder_pan" and feats["action"]["shape"] == [6]
    for cam in ("agentview", "sideview"):
        v = feats[f"observation.images.{cam}"]
        assert v["dtype"] == "video" and v["shape"] == [120, 160, 3] and v["info"]["video.pix_fmt"] == "yuv420p"
        assert feats[f"observation.images.{cam}_depth"]["info"]["is_depth_map"] is True
    for k in ("timestamp", "frame_index", "episode_index", "index", "task_index", "next.reward", "next.done"):
        assert feats[k]["shape"] == [1]
    order = demos_in_order(source)
    assert info["total_episodes"] == len(order) == 9
    counts = [sum(s == split for _, s in order) for split in ("train", "valid", "test")]
    ends = np.cumsum(counts)
    assert info["splits"] == {split: f"{e - c}:{e}" for split, c, e in zip(("train", "valid", "test"), counts, ends) if c}
    tasks = pd.read_parquet(exported / "meta" / "tasks.parquet")
    assert tasks.index.name == "task" and list(tasks["task_index"]) == list(range(3))
    assert "pour the water into the cup of coffee powder" in tasks.index


def test_every_frame_equals_the_hdf5_files(exported: Path, source: Path):
    data = pq.read_table(sorted((exported / "data").glob("*/*.parquet"))[0]).to_pandas()
    eps = pq.read_table(exported / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pandas()
    tasks = list(pd.read_parquet(exported / "meta" / "tasks.parquet").index)
    assert list(data["index"]) == list(range(len(data))) and list(eps["episode_index"]) == list(range(len(eps)))
    with h5py.File(source, "r") as f:
        for i, (demo, split) in enumerate(demos_in_order(source)):
            g, row = f["data"][demo], eps.iloc[i]
            assert row["workbench/demo"] == demo and row["workbench/split"] == split
            rows = data[data["episode_index"] == i]
            n = int(g.attrs["num_samples"])
            assert row["length"] == n == len(rows)
            assert (row["dataset_from_index"], row["dataset_to_index"]) == (rows["index"].iloc[0], rows["index"].iloc[-1] + 1)
            assert np.array_equal(np.stack(rows["observation.state"]), g["obs/joint_pos"][()].astype(np.float32))
            assert np.array_equal(np.stack(rows["action"]), g["actions"][()].astype(np.float32))
            assert tasks[rows["task_index"].iloc[0]] == row["tasks"][0]
            key = "observation.images.agentview"
            video = exported / "videos" / key / f"chunk-{row[f'videos/{key}/chunk_index']:03d}" / \
                f"file-{row[f'videos/{key}/file_index']:03d}.mp4"
            frames = decode_at(video, row[f"videos/{key}/from_timestamp"] + rows["timestamp"].to_numpy(np.float64))
            err = np.abs(frames.astype(float) - g["obs/agentview_image"][()].astype(float)).mean()
            assert err <= 2.0, (demo, err)


def decode_at(video: Path, times: np.ndarray) -> np.ndarray:
    """The frames shown at `times` (s), each matched within LeRobot's tolerance, as LeRobot's pyav backend does."""
    with av.open(str(video)) as box:
        decoded = [(float(fr.pts * fr.time_base), fr.to_ndarray(format="rgb24")) for fr in box.decode(video=0)]
    ts = np.array([t for t, _ in decoded])
    out = []
    for t in times:
        k = int(np.argmin(np.abs(ts - t)))
        assert abs(ts[k] - t) <= TOLERANCE_S, (t, ts[k])
        out.append(decoded[k][1])
    return np.stack(out)


def test_the_stats_are_those_of_the_source(exported: Path, source: Path):
    stats = json.loads((exported / "meta" / "stats.json").read_text())
    with h5py.File(source, "r") as f:
        q = np.concatenate([f["data"][d]["obs/joint_pos"][()] for d, _ in demos_in_order(source)]).astype(np.float32)
    s = stats["observation.state"]
    assert np.allclose(s["min"], q.min(0), atol=1e-6) and np.allclose(s["max"], q.max(0), atol=1e-6)
    assert np.allclose(s["mean"], q.mean(0), atol=1e-5) and np.allclose(s["std"], q.std(0), atol=1e-5)
    assert s["count"] == [len(q)] and set(s) == set(st.STATS)
    img = stats["observation.images.agentview"]
    assert np.asarray(img["mean"]).shape == (3, 1, 1) and 0.0 <= np.asarray(img["min"]).min() <= 1.0


def test_lerobot_doctor_finds_no_failure(exported: Path):
    doctor = shutil.which("lerobot-doctor", path=str(Path(sys.executable).parent)) or shutil.which("lerobot-doctor")
    if doctor is None:
        pytest.skip("lerobot-doctor is not installed (pip install 'msrnet-workbench[test]')")
    proc = subprocess.run([doctor, "check", str(exported.resolve()), "--ci"], capture_output=True, text=True,
                          env=os.environ | {"HF_HUB_OFFLINE": "1"}, timeout=600)
    report = json.loads(proc.stdout)
    failed = [(c["name"], m["message"]) for c in report["checks"] for m in c["messages"] if m["severity"] == "fail"]
    assert proc.returncode == 0 and not failed, failed


def test_export_is_deterministic_and_selects(source: Path, tmp_path: Path):
    outs = [tmp_path / "some", tmp_path / "again"]
    for out in outs:
        run_cli("export", str(source), "--out", str(out), "--split", "train", "--episodes", "2", "--cameras",
                "agentview", "--quiet", check=True)
    for rel in ("meta/info.json", "meta/stats.json", "meta/tasks.parquet", "meta/episodes/chunk-000/file-000.parquet",
                "data/chunk-000/file-000.parquet"):
        assert (outs[0] / rel).read_bytes() == (outs[1] / rel).read_bytes(), rel
    info = json.loads((outs[0] / "meta" / "info.json").read_text())
    assert info["total_episodes"] == 2 and info["splits"] == {"train": "0:2"}
    assert "observation.images.sideview" not in info["features"]


@pytest.mark.parametrize("args, says", [
    (["--format", "zarr"], "--format"),
    (["--cameras", "topview"], "not topview"),
])
def test_bad_export_input_is_one_line(source: Path, tmp_path: Path, args: list[str], says: str):
    assert says in one_line_here("export", str(source), "--out", str(tmp_path / "o"), *args)
    assert not list(tmp_path.iterdir())


def test_an_existing_out_or_a_damaged_file_is_refused_and_nothing_half_written(source: Path, tmp_path: Path):
    (tmp_path / "o").mkdir()
    assert "exists" in one_line_here("export", str(source), "--out", str(tmp_path / "o"))
    bad = tmp_path / "bad.hdf5"
    bad.write_bytes(source.read_bytes())
    with h5py.File(bad, "r+") as f:
        g = f["data"][sorted(f["data"])[0]]
        g["actions"][0] = g["actions"][0] + 1.0
    assert "fails its checksum" in one_line_here("export", str(bad), "--out", str(tmp_path / "x"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.hdf5", "o"]


def test_only_successful_leaves_out_failed_demos_and_counts_them(source: Path, tmp_path: Path):
    """A demo whose physical outcome failed (written here into a copy, its label digest made anew as collect
    would have made it) is left out and counted; one not judged (no water) is kept."""
    from workbench.recorders.meta import LABELS_ATTR, labels_digest

    copy = tmp_path / "one_failed.hdf5"
    copy.write_bytes(source.read_bytes())
    with h5py.File(copy, "r+") as f:
        g = f["data"][demos_in_order(source)[0][0]]
        meta = json.loads(g.attrs["ep_meta"])
        meta["outcome"] = {"success": False}
        g.attrs["ep_meta"] = json.dumps(meta)
        g.attrs[LABELS_ATTR] = labels_digest(g.attrs)
    proc = run_cli("export", str(copy), "--out", str(tmp_path / "ok"), "--only-successful", "--cameras", "agentview",
                   "--quiet", check=True)
    assert "1 failed demos left out" in proc.stdout
    info = json.loads((tmp_path / "ok" / "meta" / "info.json").read_text())
    assert info["total_episodes"] == len(demos_in_order(source)) - 1
