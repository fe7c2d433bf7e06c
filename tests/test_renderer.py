"""The renderer as part of what a dataset is: TinyRenderer and PyBullet's EGL plug-in draw different frames from the
same physics; the header says which drew, resume and merge refuse a mix, a model is refused on the other's frames
unless told, and `auto` picks by frame size, falling back to TinyRenderer where EGL does not load."""
from __future__ import annotations

import json
import warnings
from pathlib import Path

import gymnasium as gym
import h5py
import numpy as np
import pytest
from helpers import cli_here, one_line_error, run_cli

import workbench.envs  # noqa: F401
from workbench import render
from workbench.errors import WorkbenchError
from workbench.policies.expert import ExpertPolicy

EGL = render.egl_renderer()
needs_egl = pytest.mark.skipif(EGL is None, reason="PyBullet's EGL plug-in does not load on this machine "
                                                   "(no libegl1 / GL driver): the EGL checks need it")
TINY = ("--resolution", "32x24", "--quiet", "--workers", "1", "--seed", "3")


def collect(out: Path, renderer: str, *extra: str) -> Path:
    """A small collection in a process of its own, as a user's command runs (an EGL world a process)."""
    run_cli("collect", "--tasks", "pour", "take_spoon", "--simple", "1", "--complex", "0", *TINY,
            "--renderer", renderer, "--out", str(out), *extra, check=True)
    return out


@pytest.fixture(scope="module")
def pair(tmp_path_factory) -> tuple[Path, Path]:
    if EGL is None:
        pytest.skip("PyBullet's EGL plug-in does not load on this machine: the pair needs it")
    d = tmp_path_factory.mktemp("renderers")
    return collect(d / "tiny.hdf5", "tiny"), collect(d / "egl.hdf5", "egl")


def env_kwargs(path: Path) -> dict:
    with h5py.File(path) as f:
        return json.loads(f["data"].attrs["env_args"])["env_kwargs"]


@needs_egl
def test_both_renderers_give_the_same_physics_and_other_frames(pair):
    tiny, egl = pair
    with h5py.File(tiny) as a, h5py.File(egl) as b:
        assert sorted(a["data"]) == sorted(b["data"])
        for d in a["data"]:
            ga, gb = a["data"][d], b["data"][d]
            for key in ("states", "actions", "obs/joint_pos", "obs/tcp_pos"):
                np.testing.assert_array_equal(ga[key][()], gb[key][()], err_msg=f"{d} {key}")
            assert json.loads(ga.attrs["ep_meta"]) == json.loads(gb.attrs["ep_meta"])    # labels and outcomes
            frames_a, frames_b = ga["obs/agentview_image"][()], gb["obs/agentview_image"][()]
            assert frames_a.shape == frames_b.shape
            assert np.abs(frames_a.astype(int) - frames_b).mean() > 5                        # another renderer


@needs_egl
def test_the_header_names_the_renderer_and_info_says_it(pair):
    tiny, egl = pair
    assert env_kwargs(tiny)["renderer"] == "ER_TINY_RENDERER" and "gl_renderer" not in env_kwargs(tiny)
    assert env_kwargs(egl)["renderer"] == "ER_BULLET_HARDWARE_OPENGL" and env_kwargs(egl)["gl_renderer"] == EGL
    said = cli_here("info", str(egl)).stdout
    assert f"drawn by egl ({EGL})" in said


@needs_egl
def test_a_finished_file_and_a_merge_refuse_the_other_renderer(pair, tmp_path):
    tiny, _ = pair
    line = one_line_error(cli_here("collect", "--tasks", "pour", "take_spoon", "--simple", "1", "--complex", "0",
                                   *TINY, "--renderer", "egl", "--out", str(tiny)))
    assert "drawn by tiny" in line and "egl" in line
    shards = []
    for k, r in ((0, "tiny"), (1, "egl")):
        shards.append(collect(tmp_path / f"s{k}.hdf5", r, "--shard", f"{k}/2"))
    line = one_line_error(cli_here("merge", *map(str, shards), "--out", str(tmp_path / "m.hdf5")))
    assert "another collection" in line and "one renderer" in line


@needs_egl
def test_resumed_parts_of_the_other_renderer_are_refused(tmp_path):
    out = tmp_path / "r.hdf5"
    parts = tmp_path / "r.hdf5.parts"
    parts.mkdir()
    from workbench.collect import CollectConfig, header
    from workbench.scenes.catalogue import load_catalogue

    cfg = CollectConfig(tasks=("pour", "take_spoon"), counts=(("simple", 1),), seed=3, resolution=(32, 24))
    (parts / "job.json").write_text(json.dumps(header(cfg, load_catalogue(), None), sort_keys=True))
    line = one_line_error(cli_here("collect", "--tasks", "pour", "take_spoon", "--simple", "1", "--complex", "0",
                                   *TINY, "--renderer", "egl", "--out", str(out)))
    assert "different collection" in line and "drawn by tiny" in line


def test_auto_picks_by_frame_size_and_falls_back_where_egl_cannot_load(monkeypatch):
    assert render.resolve("auto", (160, 120)) == "tiny"
    assert render.resolve("tiny", (1920, 1080)) == "tiny"
    big = (1280, 960)
    assert big[0] * big[1] >= render.EGL_FROM_PIXELS > 640 * 480
    if EGL is not None:
        assert render.resolve("auto", big) == "egl"
    monkeypatch.setattr(render, "egl_renderer", lambda: None)
    render._warn_once.cache_clear()
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        assert render.resolve("auto", big) == "tiny"
        assert render.resolve("auto", big) == "tiny"
    assert len([w for w in said if "TinyRenderer" in str(w.message)]) == 1            # said once
    with pytest.raises(render.RendererError, match="did not load"):
        render.resolve("egl", big)
    with pytest.raises(WorkbenchError, match="unknown renderer"):
        render.resolve("vulkan", big)


def test_a_model_on_the_other_renderers_frames_is_refused_unless_told():
    assert render.mismatch(None, "tiny", False) is None                    # a checkpoint from before the record
    assert render.mismatch("egl", "egl", False) is None
    with pytest.raises(WorkbenchError, match="out of distribution.*--allow-renderer-mismatch"):
        render.mismatch(None, "egl", False)
    assert render.mismatch("tiny", "egl", True) == {"trained": "tiny", "scored": "egl"}


@needs_egl
def test_evaluate_refuses_a_tiny_model_on_egl_frames_and_marks_it_when_told(smoke_run, pair, tmp_path):
    _, egl = pair
    line = one_line_error(cli_here("evaluate", "--checkpoint", str(smoke_run / "best.pt"), "--dataset", str(egl),
                                   "--split", "all", "--out", str(tmp_path / "e")))
    assert "trained on tiny frames" in line and "egl" in line
    proc = cli_here("evaluate", "--checkpoint", str(smoke_run / "best.pt"), "--dataset", str(egl), "--split", "all",
                    "--out", str(tmp_path / "e"), "--allow-renderer-mismatch")
    assert proc.returncode == 0, proc.stderr
    result = json.loads((tmp_path / "e" / "results.json").read_text())
    assert result["renderer_mismatch"] == {"trained": "tiny", "scored": "egl"}


@needs_egl
def test_the_environment_draws_with_egl_and_steps_the_same_physics():
    runs = {}
    for r in ("tiny", "egl"):
        env = gym.make("workbench/TakeSpoon-v0", resolution=(32, 24), renderer=r)
        policy = ExpertPolicy(env)
        obs, _ = env.reset(seed=5)
        policy.reset()
        frames, joints = [obs["pixels"]["agentview"]], [obs["agent_pos"]]
        for _ in range(6):
            obs, *_ = env.step(policy.act(obs))
            frames.append(obs["pixels"]["agentview"])
            joints.append(obs["agent_pos"])
        assert env.unwrapped.renderer == r
        runs[r] = (np.array(frames), np.array(joints))
        env.close()
    np.testing.assert_array_equal(runs["tiny"][1], runs["egl"][1])
    assert np.abs(runs["tiny"][0].astype(int) - runs["egl"][0]).mean() > 5
    with pytest.raises(ValueError, match="renderer must be one of"):
        gym.make("workbench/TakeSpoon-v0", renderer="vulkan")


@needs_egl
def test_egl_frames_do_not_depend_on_the_workers_history(tmp_path):
    """A worker's later demos are drawn as a fresh worker draws them (the plug-in's first frames of a new scene
    still show the last one: render.EGL_WARM_FRAMES are thrown away)."""
    runs = {}
    for workers in ("1", "2"):
        out = tmp_path / f"w{workers}.hdf5"
        run_cli("collect", "--tasks", "pour", "--simple", "2", "--complex", "1", "--resolution", "96x72",
                "--quiet", "--seed", "900", "--renderer", "egl", "--workers", workers, "--out", str(out), check=True)
        with h5py.File(out) as f:
            runs[workers] = {d: f["data"][d]["obs/agentview_image"][()] for d in f["data"]}
    assert runs["1"].keys() == runs["2"].keys()
    for d in runs["1"]:
        np.testing.assert_array_equal(runs["1"][d], runs["2"][d], err_msg=d)
