"""The Gymnasium environments: they pass gymnasium's own checker, an episode of seed s starts as the recorded demo
of seed s does, a demo's actions replayed reach its outcome, and `workbench rollout` scores any policy (the
expert, a replay, MSRnet, a user's module:factory) into a LeRobot-shaped eval_info.json."""
from __future__ import annotations

import json
import warnings
from pathlib import Path

import gymnasium as gym
import h5py
import numpy as np
import pytest
from conftest import run_cli
from gymnasium.utils.env_checker import check_env
from helpers import one_line_in_process

import workbench.envs  # noqa: F401
from workbench.envs.coffee import env_ids
from workbench.policies.expert import ExpertPolicy
from workbench.policies.replay import ReplayPolicy

REFERENCE = Path(__file__).parent / "reference"
RES = (64, 48)


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("env") / "d.hdf5"
    run_cli("collect", "--simple", "2", "--complex", "1", "--seed", "41", "--workers", "1", "--out", str(out),
            "--resolution", "64x48", "--quiet", check=True)
    return out


def episode(env, policy, seed: int | None = None, options: dict | None = None) -> tuple[dict, int, bool]:
    obs, info = env.reset(seed=seed, options=options)
    policy.reset()
    steps = 0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy.act(obs))
        steps += 1
        if terminated or truncated:
            return info, steps, terminated


@pytest.mark.parametrize("env_id", list(env_ids()))
def test_every_environment_passes_gymnasiums_checker(env_id):
    env = gym.make(env_id, resolution=RES, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")              # the checker's warnings too (unbounded spaces, dtypes...)
        check_env(env.unwrapped)
    obs, info = env.reset(seed=3)
    assert set(obs) == {"pixels", "agent_pos"} and obs["pixels"]["agentview"].shape == (48, 64, 3)
    assert obs["agent_pos"].dtype == np.float32 and info["task"] == (env_ids()[env_id] or info["task"])
    assert env.render().shape == (48, 64, 3) and env.metadata["render_fps"] == 10.0
    env.close()


def test_an_episode_starts_as_the_demo_of_its_seed_and_a_replay_reaches_its_outcome(demos):
    env = gym.make("workbench/CoffeeMaker-v0", resolution=RES)
    done = 0
    with h5py.File(demos, "r") as f:
        names = sorted(f["data"])
        for name in names:
            g = f["data"][name]
            meta = json.loads(g.attrs["ep_meta"])
            options = {"task": meta["task"], "scene": meta["scene"]}
            obs, _ = env.reset(seed=int(g.attrs["seed"]), options=options)
            assert np.array_equal(obs["pixels"]["agentview"], g["obs/agentview_image"][0]), name
            assert np.allclose(obs["agent_pos"], g["obs/joint_pos"][0], atol=1e-6)
            info, _, terminated = episode(env, ReplayPolicy(g["actions"][()]), int(g.attrs["seed"]), options)
            assert terminated and info["task"] == meta["task"]
            done += info["is_success"] == meta["outcome"]["success"]
    assert done == len(names)
    env.close()


def test_the_expert_succeeds_and_a_policy_that_does_nothing_is_truncated():
    env = gym.make("workbench/TakeSpoon-v0", resolution=RES, max_episode_steps=40)
    info, steps, terminated = episode(env, ExpertPolicy(env), seed=2)
    assert terminated and info["is_success"] and info["outcome"]["held_s"] >= 1.0
    still = type("Still", (), {"reset": lambda self: None, "act": lambda self, obs: np.zeros(6, np.float32)})()
    info, steps, terminated = episode(env, still, seed=2)
    assert not terminated and steps == 40 and info["is_success"] is False
    env.close()


def test_the_task_of_coffeemaker_is_drawn_from_the_seed():
    env = gym.make("workbench/CoffeeMaker-v0", resolution=RES)
    tasks = [env.reset(seed=s)[1]["task"] for s in range(12)]
    assert len(set(tasks)) == 3 and tasks == [env.reset(seed=s)[1]["task"] for s in range(12)]
    env.close()


def test_rollout_writes_eval_info_and_videos(tmp_path: Path, demos: Path):
    out = tmp_path / "expert"
    run_cli("rollout", "--policy", "expert", "--episodes", "3", "--seed", "7", "--resolution", "64x48",
            "--videos", "1", "--video-format", "gif", "--out", str(out), "--quiet", check=True)
    info = json.loads((out / "eval_info.json").read_text())
    assert info["overall"]["n_episodes"] == 3 and info["overall"]["pc_success"] == 100.0
    assert info["overall"]["pc_success_ci95"][1] == 100.0 and info["overall"]["pc_success_ci95"][0] < 100.0
    assert sum(b["n_episodes"] for b in info["per_task"]) == 3
    assert [e["seed"] for e in info["per_episode"]] == [7, 8, 9]
    assert info["overall"]["eval_ep_s"] > 0 and (out / "videos" / "eval_episode_0.gif").exists()
    assert not (out / "videos" / "eval_episode_1.gif").exists()
    rep = tmp_path / "replay"
    run_cli("rollout", "--policy", "replay", "--dataset", str(demos), "--env", "workbench/Pour-v0", "--out", str(rep),
            "--videos", "0", "--quiet", check=True)
    r = json.loads((rep / "eval_info.json").read_text())
    assert [t["task"] for t in r["per_task"]] == ["pour"] and r["overall"]["n_episodes"] == 2
    assert r["overall"]["pc_success"] == 100.0
    assert {e["scene"] for e in r["per_episode"]} == {"simple"}            # --scene (default simple) picks the demos


def test_msrnet_rolls_out(tmp_path: Path):
    ms = tmp_path / "msrnet"
    run_cli("rollout", "--policy", "msrnet", "--checkpoint", str(REFERENCE / "checkpoint_before_views.pt"),
            "--episodes", "1", "--resolution", "96x80", "--videos", "0", "--out", str(ms), "--quiet", check=True)
    ep = json.loads((ms / "eval_info.json").read_text())["per_episode"][0]
    assert ep["pred_task"] in ("pour", "take_spoon", "stir") and ep["steps"] >= 1


@pytest.mark.parametrize("kwargs, says", [
    ({"resolution": (0, 0)}, "resolution"),
    ({"resolution": (100000, 100000)}, "resolution"),
    ({"resolution": "64by48"}, "resolution"),
    ({"depth": "no"}, "depth must be True or False"),
    ({"control_hz": 1e-6}, "control_hz"),
    ({"reward_mode": "shaped"}, "reward_mode"),
    ({"cameras": "agentview"}, "lists of names"),
])
def test_the_environment_refuses_bad_options(kwargs: dict, says: str):
    with pytest.raises(ValueError, match=says):
        gym.make("workbench/TakeSpoon-v0", **kwargs)


def test_an_unknown_option_is_refused():
    with pytest.raises(TypeError, match="colour"):
        gym.make("workbench/TakeSpoon-v0", colour="red")
    env = gym.make("workbench/TakeSpoon-v0", resolution=RES)
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(seed=0, options={"light": 0.5})
    env.close()


def test_a_resolution_given_as_text_is_parsed_not_indexed():
    env = gym.make("workbench/TakeSpoon-v0", resolution="64x48")
    assert env.reset(seed=0)[0]["pixels"]["agentview"].shape == (48, 64, 3)
    assert gym.make("workbench/TakeSpoon-v0").unwrapped.resolution == (160, 120)      # one default, rollout's too
    env.close()


@pytest.mark.parametrize("action, says", [
    (np.zeros(7), r"shape \(6,\), got \(7,\)"),
    (np.zeros((3, 2)), r"shape \(6,\), got \(3, 2\)"),
    (None, "got None"),
    ([0, 0, np.nan, 0, 0, 0], "non-finite value at index 2"),
    ("six", "six numbers"),
])
def test_a_bad_action_is_refused_and_a_finite_one_clipped(action, says: str):
    env = gym.make("workbench/TakeSpoon-v0", resolution=RES)
    env.reset(seed=1)
    with pytest.raises(ValueError, match=says):
        env.step(action)
    obs, *_ = env.step(np.full(6, 5.0))                   # clipped to the Box, as Gymnasium allows
    assert np.isfinite(obs["agent_pos"]).all()
    with pytest.warns(UserWarning, match="render_mode"):
        env.unwrapped.render()
    env.close()


@pytest.mark.parametrize("args", [
    ["--policy", "nope"],
    ["--policy", "msrnet"],
    ["--policy", "replay"],
    ["--policy", "no_such_module:make"],
    ["--cameras", "nosuchcam"],
    ["--resolution", "64by48"],
    ["--env", "workbench/Nope-v0"],
])
def test_bad_rollout_input_is_one_line(tmp_path: Path, args, capsys):
    one_line_in_process(capsys, "rollout", *args, "--episodes", "1", "--out", str(tmp_path / "o"))


def test_a_checkpoint_of_the_wrong_kind_is_one_line(tmp_path: Path, capsys):
    bad = tmp_path / "bad.pt"
    bad.write_text("not a checkpoint")
    one_line_in_process(capsys, "rollout", "--policy", "msrnet", "--checkpoint", str(bad), "--out", str(tmp_path / "o"))


def test_table_textures_leave_no_folder_behind_an_environment_never_closed(tmp_path: Path):
    """Each world writes its generated table patterns to a temporary folder: removed at close, or at exit."""
    import os
    import subprocess
    import sys

    code = ("import gymnasium as gym, workbench.envs, glob, os\n"
            "envs = [gym.make('workbench/TakeSpoon-v0', resolution=(32, 32), perturb=['table']) for _ in range(4)]\n"
            "[e.reset(seed=s) for s, e in enumerate(envs)]\n"
            "print(len(glob.glob(os.path.join(os.environ['TMPDIR'], 'workbench-textures-*'))))\n")
    env = os.environ | {"TMPDIR": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert int(out.stdout) >= 1                                  # they were made ...
    assert not list(tmp_path.glob("workbench-textures-*"))       # ... and are gone after the process ends
