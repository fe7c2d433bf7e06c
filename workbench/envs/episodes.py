"""The episodes of a rollout and where they run: in this process, a local process pool or Ray tasks.

An episode is an `EpisodeSpec`, fixed by its index before anything runs (the seed SEED + i, or the i-th demo of a
dataset), so its result does not depend on the worker that plays it nor on how many there are. A `Runner` holds one
environment and one policy and plays episodes on it; each worker process keeps one (made on its first episode).
A policy's faults (it raises, returns no action, the wrong shape, a non-finite value, or takes longer than the step
timeout) end the run as a `PolicyFault` naming the episode and the step: the episodes finished before it are kept.
"""
from __future__ import annotations

import multiprocessing as mp
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from itertools import islice
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np

from workbench.errors import WorkbenchError, first_line


class PolicyFault(WorkbenchError):
    """A user's policy misbehaved: the run stops, what was finished stays."""


@dataclass(frozen=True)
class EpisodeSpec:
    """What episode `index` is: reset with `seed` in `scene` (and `task`, None: the environment draws it); a demo's
    scene when the rollout plays a dataset's (its name, target and, for a replay, its actions)."""
    index: int
    seed: int
    scene: str
    task: str | None = None
    demo: str | None = None
    target_xyz: tuple[float, ...] | None = None
    actions: np.ndarray | None = field(default=None, compare=False)
    seen: bool | None = None


@dataclass(frozen=True)
class RolloutSetup:
    """Everything a worker needs to make its environment and its policy: plain values, so that it pickles."""
    env_id: str
    env_kwargs: dict[str, Any]
    policy: str
    checkpoint: str | None
    device: str
    replay: bool
    step_timeout: float
    videos: int                  # the first K episodes are filmed
    video_format: str
    cwd: str                     # a `module:factory` policy is looked up from the folder rollout was started in


class StepTimeout(Exception):
    pass


class Runner:
    """One environment and one policy; plays episodes on them."""

    def __init__(self, setup: RolloutSetup):
        import gymnasium as gym

        import workbench.envs  # noqa: F401  (registers the environments)

        if setup.cwd not in sys.path:
            sys.path.insert(0, setup.cwd)
        self.setup = setup
        try:
            self.env = gym.make(setup.env_id, **setup.env_kwargs)
        except ValueError as exc:                        # the environment's own checks of its options
            raise WorkbenchError(f"--env {setup.env_id}: {exc}") from None
        self.policy: Any = None if setup.replay else self._make(None)

    def _make(self, actions: np.ndarray | None) -> Any:
        from workbench.policies import make_policy

        try:
            if actions is not None:
                return make_policy(self.setup.policy, self.env, actions=actions)
            return make_policy(self.setup.policy, self.env,
                               Path(self.setup.checkpoint) if self.setup.checkpoint else None, device=self.setup.device)
        except WorkbenchError:
            raise
        except Exception as exc:                               # a user's factory: its fault, in one line
            raise PolicyFault(f"--policy {self.setup.policy}: making the policy raised "
                              f"{type(exc).__name__}: {first_line(exc)}") from None

    def close(self) -> None:
        self.env.close()

    def play(self, spec: EpisodeSpec) -> tuple[dict[str, Any], bytes | None]:
        """One episode: its record (as episodes.jsonl stores it) and, for a filmed one, its video's bytes."""
        from workbench.envs.video import encode

        env, s = self.env, self.setup
        if s.replay:
            self.policy = self._make(spec.actions)
        options: dict[str, Any] = {"scene": spec.scene}
        if spec.task is not None and getattr(env.unwrapped, "task", None) is None:
            options["task"] = spec.task
        obs, info = env.reset(seed=spec.seed, options=options)
        self._call(spec, 0, "reset", self.policy.reset)
        frames = [env.render()] if spec.index < s.videos else None
        rewards: list[float] = []
        act_s, terminated = 0.0, False
        while True:
            a0 = time.perf_counter()
            action = self._call(spec, len(rewards), "act", self.policy.act, obs)
            act_s += time.perf_counter() - a0
            obs, reward, terminated, truncated, info = env.step(self._checked(spec, len(rewards), action))
            rewards.append(float(reward))
            if frames is not None:
                frames.append(env.render())
            if terminated or truncated:
                break
        ep: dict[str, Any] = {"episode_ix": spec.index, "seed": info["seed"], "task": info["task"],
                              "scene": info["scene"], "success": bool(info["is_success"]),
                              "judged": bool(info["judged"]), "stage": info["stage"],
                              "sum_reward": float(sum(rewards)), "max_reward": float(max(rewards)),
                              "steps": len(rewards), "terminated": bool(terminated), "act_s": act_s,
                              "outcome": info["outcome"]}
        if getattr(self.policy, "pred_task", None) is not None:
            ep["pred_task"] = self.policy.pred_task
        if spec.demo is not None:
            ep["demo"], ep["target_xyz"] = spec.demo, list(spec.target_xyz or ())
        if spec.seen is not None:
            ep["seen"] = spec.seen
        video = None
        if frames is not None:
            verdict = "not judged" if not ep["judged"] else "done" if ep["success"] else "not done"
            hz = float(getattr(env.unwrapped, "control_hz"))
            video = encode([f for f in frames if isinstance(f, np.ndarray)], hz, s.video_format,
                           f"{ep['task']}: {verdict}")
        return ep, video

    def _call(self, spec: EpisodeSpec, step: int, what: str, fn: Callable, *args) -> Any:
        """A policy's method under the step timeout; its exception, or the timeout, as a PolicyFault."""
        try:
            with step_timeout(self.setup.step_timeout):
                return fn(*args)
        except StepTimeout:
            raise PolicyFault(f"episode {spec.index}, step {step}: the policy's {what}() took longer than "
                              f"--step-timeout {self.setup.step_timeout:g} s") from None
        except WorkbenchError:
            raise
        except Exception as exc:
            raise PolicyFault(f"episode {spec.index}, step {step}: the policy's {what}() raised "
                              f"{type(exc).__name__}: {first_line(exc)}") from None

    def _checked(self, spec: EpisodeSpec, step: int, action: Any) -> np.ndarray:
        from workbench.envs.coffee import check_action

        try:
            return check_action(action)
        except ValueError as exc:
            raise PolicyFault(f"episode {spec.index}, step {step}: the policy's act() gave a bad action: {exc}") from None


class step_timeout:
    """Raise StepTimeout in the block after `seconds` (SIGALRM: the main thread of a process; elsewhere, as in a
    thread of Ray's, no limit is set)."""

    def __init__(self, seconds: float):
        self.seconds = seconds
        self.armed = seconds > 0 and threading.current_thread() is threading.main_thread() and hasattr(signal, "SIGALRM")

    def __enter__(self):
        if self.armed:
            self.old = signal.signal(signal.SIGALRM, self._fire)
            signal.setitimer(signal.ITIMER_REAL, self.seconds)
        return self

    @staticmethod
    def _fire(signum, frame):
        raise StepTimeout()

    def __exit__(self, *exc) -> None:
        if self.armed:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, self.old)


# --- where episodes run -------------------------------------------------------------------------------------
_RUNNER: dict[str, Any] = {}


def _runner(setup: RolloutSetup) -> Runner:
    """This process's runner for `setup`, made on its first episode."""
    if _RUNNER.get("setup") != setup:
        if "runner" in _RUNNER:
            _RUNNER["runner"].close()
        _RUNNER.update(setup=setup, runner=Runner(setup))
    return _RUNNER["runner"]


def _play(job: tuple[RolloutSetup, EpisodeSpec]) -> tuple[dict, bytes | None]:
    return _runner(job[0]).play(job[1])


def play_all(setup: RolloutSetup, specs: list[EpisodeSpec], workers: int, backend: str = "local",
             address: str | None = None, here: Runner | None = None) -> Iterator[tuple[dict, bytes | None]]:
    """Each episode's (record, video) as it finishes, in any order; a fault in one stops the run. `here`: this
    process's runner, which plays them when there is one worker."""
    if not specs:
        return
    workers = max(1, min(workers, len(specs)))
    if backend == "ray":
        yield from _ray(setup, specs, workers, address)
    elif workers == 1:
        runner = here or Runner(setup)
        for s in specs:
            yield runner.play(s)
    else:
        from workbench.collect.backends import quiet_resource_tracker

        quiet_resource_tracker()
        with mp.get_context("spawn").Pool(workers) as pool:
            yield from pool.imap_unordered(_play, [(setup, s) for s in specs])


def _ray(setup: RolloutSetup, specs: list[EpisodeSpec], cpus: int, address: str | None):
    from workbench.collect.backends import IN_FLIGHT_PER_CPU, RayCluster, task_error

    with RayCluster(address, cpus) as ray:
        task = ray.remote(num_cpus=1, max_retries=0)(_play)
        window = max(2, IN_FLIGHT_PER_CPU * int(ray.cluster_resources().get("CPU", 1)))
        todo = iter(specs)
        pending = [task.remote((setup, s)) for s in islice(todo, window)]
        try:
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                try:
                    result = ray.get(ready[0])
                except ray.exceptions.RayError as exc:
                    cause = getattr(exc, "cause", None)
                    raise (cause if isinstance(cause, PolicyFault) else task_error(ray, exc)) from None
                yield result
                pending += [task.remote((setup, s)) for s in islice(todo, 1)]
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)
