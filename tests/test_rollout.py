"""`workbench rollout` as an evaluator to trust: the same per_episode for 1 worker, 2 and Ray; a killed run finished
by --resume as if never stopped; what it cannot judge left out of the rate; a user's broken policy stopped in one
line with the episodes before it kept; every bad flag refused before an episode runs."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import av
import pytest
from conftest import run_cli
from helpers import ROOT, one_line_error, one_line_here

from workbench.lock import hold_folder

FAST = ["--resolution", "64x48", "--quiet"]


def per_episode(out: Path) -> list[dict]:
    return json.loads((out / "eval_info.json").read_text())["per_episode"]


def policy_file(folder: Path, body: str, name: str = "pol.py") -> Path:
    """A user's policy module: `make(env)` returns an object whose act() runs `body` (obs, self.t, self.ep known)."""
    path = folder / name
    path.write_text(textwrap.dedent('''
        import os, signal, time
        import numpy as np

        class P:
            def __init__(self, env):
                self.env, self.ep = env, -1
            def reset(self):
                self.ep, self.t = self.ep + 1, 0
            def act(self, obs):
                self.t += 1
        ''') + textwrap.indent(textwrap.dedent(body), " " * 8) + "\n\ndef make(env):\n    return P(env)\n")
    return path


@pytest.fixture(scope="module")
def serial(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("rollout") / "serial"
    run_cli("rollout", "--episodes", "6", "--seed", "3", "--videos", "1", "--out", str(out), *FAST, check=True)
    return out


def test_the_same_episodes_whatever_the_workers(serial: Path, tmp_path: Path):
    two = tmp_path / "two"
    run_cli("rollout", "--episodes", "6", "--seed", "3", "--videos", "1", "--workers", "2", "--out", str(two), *FAST,
            check=True)
    assert per_episode(two) == per_episode(serial)
    assert [e["seed"] for e in per_episode(serial)] == list(range(3, 9))
    info = json.loads((two / "eval_info.json").read_text())
    assert info["workers"] == 2 and info["overall"]["n_episodes"] == 6


@pytest.mark.slow
def test_ray_plays_the_same_episodes(serial: Path, tmp_path: Path):
    out = tmp_path / "ray"
    run_cli("rollout", "--episodes", "6", "--seed", "3", "--videos", "1", "--backend", "ray", "--workers", "2",
            "--out", str(out), *FAST, check=True, timeout=900)
    assert per_episode(out) == per_episode(serial)


def test_eval_info_has_lerobot_evals_shape_and_an_mp4(serial: Path):
    info = json.loads((serial / "eval_info.json").read_text())
    o = info["overall"]
    for key in ("avg_sum_reward", "avg_max_reward", "pc_success", "n_success", "n_episodes", "pc_success_ci95",
                "eval_s", "eval_ep_s", "video_paths"):
        assert key in o, key
    assert o["n_episodes"] == 6 and o["n_success"] == 6 and o["pc_success_ci95"][1] == 100.0 > o["pc_success_ci95"][0]
    tasks = info["per_task"]
    assert isinstance(tasks, list) and sum(t["n_episodes"] for t in tasks) == 6
    assert {t["task_group"] for t in tasks} == {"CoffeeMaker-v0"} and set(info["per_group"]) == {"CoffeeMaker-v0"}
    for t in tasks:
        assert set(t["metrics"]) == {"sum_rewards", "max_rewards", "successes", "video_paths"}
        assert len(t["metrics"]["successes"]) == t["n_episodes"]
    assert o["video_paths"] == [str(serial / "videos" / "eval_episode_0.mp4")]
    with av.open(o["video_paths"][0]) as box:
        stream = box.streams.video[0]
        assert stream.codec_context.name == "h264" and stream.codec_context.format.name == "yuv420p"
        frames = [f.to_ndarray(format="rgb24") for f in box.decode(stream)]
    steps = per_episode(serial)[0]["steps"]
    assert len(frames) > steps                                   # every step, then the captioned last frame
    assert frames[-1][:4].mean() < frames[0][:4].mean()          # the caption's dark band


def test_a_killed_run_is_finished_by_resume_as_if_never_stopped(serial: Path, tmp_path: Path):
    """The policy kills its own process (kill -9) at episode 3: the episodes before it are kept, nothing looks
    finished, and --resume plays the rest."""
    pol = policy_file(tmp_path, '''
        if self.ep == 3 and os.path.exists(os.environ["KILL_MARK"]):
            os.kill(os.getpid(), signal.SIGKILL)
        return self.inner.act(obs)
        ''')
    text = pol.read_text().replace("self.env, self.ep = env, -1",
                                   "self.env, self.ep = env, -1\n        from workbench.policies.expert import ExpertPolicy\n"
                                   "        self.inner = ExpertPolicy(env)")
    text = text.replace("self.ep, self.t = self.ep + 1, 0", "self.ep, self.t = self.ep + 1, 0\n        self.inner.reset()")
    pol.write_text(text)
    mark = tmp_path / "kill"
    mark.touch()
    out = tmp_path / "killed"
    args = ["rollout", "--policy", f"{pol}:make", "--episodes", "6", "--seed", "3", "--videos", "1", "--out", str(out),
            *FAST]
    env = os.environ | {"KILL_MARK": str(mark)}
    first = run_cli(*args, env=env)
    assert first.returncode == -9 and not (out / "eval_info.json").exists()
    assert len((out / "episodes.jsonl").read_text().splitlines()) == 3
    refused = one_line_error(run_cli(*args, env=env))
    assert "--resume" in refused
    mark.unlink()
    run_cli(*args, "--resume", env=env, check=True)
    strip = lambda eps: [{k: v for k, v in e.items()} for e in eps]
    assert strip(per_episode(out)) == strip(per_episode(serial))


def test_resume_refuses_another_command_and_a_second_run_waits(serial: Path, tmp_path: Path, capsys):
    line = one_line_here("rollout", "--episodes", "6", "--seed", "4", "--videos", "1", "--out", str(serial), *FAST,
                         "--resume")
    assert "seed=3" in line and "4" in line
    assert "finished" in one_line_here("rollout", "--episodes", "6", "--out", str(serial), *FAST)
    busy = tmp_path / "busy"
    with hold_folder(busy, "held"):
        assert "another run" in one_line_error(run_cli("rollout", "--episodes", "1", "--out", str(busy), *FAST))


@pytest.mark.parametrize("body, says", [
    ("raise RuntimeError('boom')", "raised RuntimeError: boom"),
    ("return np.zeros(7)", "shape (6,), got (7,)"),
    ("return None", "got None"),
    ("return np.array([0, 0, np.nan, 0, 0, 0]) if self.t > 1 else np.zeros(6)", "non-finite value at index 2"),
    ("time.sleep(30)", "longer than --step-timeout 0.5 s"),
])
def test_a_broken_policy_stops_in_one_line_naming_episode_and_step(tmp_path: Path, body: str, says: str):
    pol = policy_file(tmp_path, f"if self.ep < 1:\n    return np.zeros(6)\n{body}\n")
    out = tmp_path / "o"
    line = one_line_here("rollout", "--policy", f"{pol}:make", "--episodes", "3", "--max-episode-steps", "3",
                         "--videos", "0", "--step-timeout", "0.5", "--out", str(out), *FAST)
    assert says in line and "episode 1, step" in line, line
    assert len((out / "episodes.jsonl").read_text().splitlines()) == 1 and not (out / "eval_info.json").exists()


@pytest.mark.parametrize("source, says", [
    ("def make(env):\n    raise ValueError('no weights')\n", "the factory raised ValueError: no weights"),
    ("def make(env) -> :\n    pass\n", "syntax error"),
    ("import no_such_thing_here\n", "No module named"),
    ("x = 1\n", "has no attribute 'make'"),
])
def test_a_policy_that_does_not_load_is_one_line(tmp_path: Path, source: str, says: str):
    (tmp_path / "bad.py").write_text(source)
    line = one_line_here("rollout", "--policy", f"{tmp_path / 'bad.py'}:make", "--episodes", "1",
                         "--out", str(tmp_path / "o"), *FAST)
    assert says in line, line


def test_the_readmes_policy_runs_from_its_folder_as_written(tmp_path: Path):
    readme = (ROOT / "README.md").read_text()
    start = readme.index("# my_policy.py")
    (tmp_path / "my_policy.py").write_text(readme[start:readme.index("```", start)])
    script = Path(sys.executable).parent / "workbench"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run([str(script), "rollout", "--policy", "my_policy:make", "--episodes", "1",
                           "--max-episode-steps", "3", "--videos", "0", "--out", "o", *FAST],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "o" / "eval_info.json").read_text())["per_episode"][0]["steps"] == 3


def test_a_pour_without_water_is_not_judged_not_failed(tmp_path: Path):
    out = tmp_path / "dry"
    proc = run_cli("rollout", "--env", "workbench/Pour-v0", "--water", "none", "--episodes", "2", "--videos", "0",
                   "--max-episode-steps", "30", "--out", str(out), *FAST, check=True)
    o = json.loads((out / "eval_info.json").read_text())["overall"]
    assert (o["n_episodes"], o["n_judged"], o["n_not_judged"], o["pc_success"]) == (2, 0, 2, None)
    assert "not judged" in proc.stdout


def test_a_replay_runs_at_its_datasets_record_rate(tmp_path: Path):
    data = tmp_path / "slow.hdf5"
    run_cli("collect", "--simple", "1", "--complex", "0", "--tasks", "take_spoon", "--record-hz", "4", "--seed", "5",
            "--workers", "1", "--out", str(data), *FAST, check=True)
    out = tmp_path / "replay"
    run_cli("rollout", "--policy", "replay", "--dataset", str(data), "--env", "workbench/TakeSpoon-v0", "--videos", "0",
            "--out", str(out), *FAST, check=True)
    info = json.loads((out / "eval_info.json").read_text())
    assert info["control_hz"] == 4.0 and info["overall"]["pc_success"] == 100.0


def test_a_checkpoint_is_not_scored_on_its_training_scenes(smoke_run: Path, train_dataset: Path, tmp_path: Path):
    args = ["rollout", "--policy", "msrnet", "--checkpoint", str(smoke_run / "best.pt"), "--dataset", str(train_dataset),
            "--episodes", "1", "--max-episode-steps", "2", "--videos", "0", *FAST]
    assert "seen in training" in one_line_here(*args, "--out", str(tmp_path / "a"))
    run_cli(*args, "--allow-seen", "--out", str(tmp_path / "b"), check=True)
    info = json.loads((tmp_path / "b" / "eval_info.json").read_text())
    assert info["per_episode"][0]["seen"] is True and info["seen_in_training"] == 1


@pytest.mark.parametrize("args, says", [
    (["--seed", "-1"], "--seed"),
    (["--episodes", "0"], "--episodes"),
    (["--resolution", "64by48"], "--resolution"),
    (["--resolution", "100000x100000"], "--resolution"),
    (["--step-timeout", "0"], "--step-timeout"),
    (["--reward-mode", "shaped"], "--reward-mode"),
    (["--resume", "--overwrite"], "give one"),
    (["--address", "localhost:1"], "--backend ray"),
])
def test_bad_flags_are_one_line_before_any_episode(tmp_path: Path, args: list[str], says: str):
    out = tmp_path / "o"
    assert says in one_line_here("rollout", *args, "--out", str(out), "--quiet")
    assert not (out / "episodes.jsonl").exists()


def test_an_out_that_is_a_file_or_under_one_is_one_line(tmp_path: Path):
    f = tmp_path / "file.txt"
    f.write_text("keep me")
    assert "is a file" in one_line_here("rollout", "--out", str(f), "--episodes", "1", *FAST)
    assert "is a file" in one_line_here("rollout", "--out", str(f / "sub"), "--episodes", "1", *FAST)
    assert f.read_text() == "keep me"


def test_non_finite_figures_are_kept_as_null_with_a_flag(tmp_path: Path):
    from workbench.envs.eval_info import EPISODES, EpisodeLog, read_episodes

    log = EpisodeLog(tmp_path)
    log.append({"episode_ix": 0, "sum_reward": float("nan"), "outcome": {"lift": float("inf")}})
    log.close()
    (ep,) = read_episodes(tmp_path)
    assert ep["sum_reward"] is None and ep["outcome"]["lift"] is None
    assert ep["non_finite"] == ["sum_reward", "outcome.lift"]
    with open(tmp_path / EPISODES, "a") as f:
        f.write('{"episode_ix": 1, "sum')                      # a kill's cut line: dropped, the file mended
    assert len(read_episodes(tmp_path)) == 1 and (tmp_path / EPISODES).read_text().endswith("\n")
