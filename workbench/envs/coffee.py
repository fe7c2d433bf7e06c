"""The coffee-maker scenes as one Gymnasium environment: a policy's joint targets in, camera frames out, the
episode judged by the task's physical outcome.

Following LeRobot's gym environments: observations `{"pixels": {camera: uint8 HxWx3}, "agent_pos": float32 (6,)}`
(joint angles, radians, as the dataset's `obs/joint_pos`; with depth, `"depth": {camera: float32 HxWx1}`), actions
`Box(-1, 1, (6,))`, the normalised joint targets the dataset's `actions` hold. An action is reached linearly over
its control period, so a demo's recorded actions replayed at its record rate retrace its commands.
`reset(seed=s)` builds the scene `collect` builds for seed s (a demo's `seed` attribute); `options` may name the
`scene` and, for CoffeeMaker-v0, the `task`, to replay a recorded demo. `info["is_success"]` is the outcome;
`terminated` once the task's judge has decided, `truncated` at `max_episode_steps` (gymnasium's TimeLimit).
Success is judged at the end (ManiSkill's `success_once` is not kept): `info["is_success"]` (LeRobot's key) and
`info["success"]` (ManiSkill's) say whether the task is done, `info["judged"]` whether it can be judged at all (a pour
without water cannot). `reward_mode` is sparse, dense or normalized_dense (envs/rewards.py); `info["stage"]` is
the furthest of the task's stages reached. Inputs are checked: an action of the wrong shape or with a non-finite
value is a ValueError, a finite one is clipped to the Box; options outside their ranges are refused.
`perturb` / `randomise` (["light=0.5", "camera", ...], as `collect` takes them) draw perturbation factors per episode
from its seed, as collection does: episode s under `perturb` looks as the perturbed demo of seed s (perturb.py).
`renderer` is tiny, egl or auto, as `collect --renderer` (render.py); it changes the frames, never the physics.
"""
from __future__ import annotations

from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

import workbench.envs.rewards as rewards
from workbench.arm import PlanarIK, load_arm
from workbench.cameras import depth_key, image_key
from workbench.cli_args import parse_resolution
from workbench.constants import CONTROL_HZ, PHYSICS_HZ
from workbench.errors import WorkbenchError
from workbench.perturb import draw, looks, parse_factors
from workbench.render import DEFAULT_RENDERER, RENDERERS
from workbench.scenes.catalogue import PAPER_CAMERA, WATER_MODES, load_catalogue
from workbench.tasks import PAPER_TASKS, SCENE_TYPES, TASKS, env_name
from workbench.tasks.base import SceneSpec
from workbench.tasks.outcome import Judge, Outcome
from workbench.world import World

COFFEE_MAKER = "workbench/CoffeeMaker-v0"
DEFAULT_RESOLUTION = (160, 120)  # gym.make's and rollout's: the cpu profile's input, about 35 steps/s with rendering


class EnvInputError(WorkbenchError, ValueError):
    """A bad option or action given to an environment: a ValueError for Gymnasium's users, one line for the CLI's."""


def env_ids() -> dict[str, str | None]:
    """Gymnasium id -> task: one environment a registered task (workbench/TakeSpoon-v0), and CoffeeMaker-v0, whose
    task is drawn at reset (None)."""
    return {**{f"workbench/{env_name(t)}-v0": t for t in TASKS}, COFFEE_MAKER: None}

MAX_EPISODE_STEPS = 100          # 10 s at 10 Hz: the longest expert (a pour, settled) needs under half
RECORD_HZ = 10.0                 # collection's default record rate: the default control rate


def draw_task(seed: int, tasks: tuple[str, ...] = PAPER_TASKS) -> str:
    """CoffeeMaker-v0's task for a seed, one of `tasks` (the paper's three unless it is given others): drawn apart
    from the scene's own draws, and not told to the policy."""
    return tasks[int(np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(7,))).integers(len(tasks)))]


class CoffeeMakerEnv(gym.Env):
    """One scene of one task per episode (`task` None: drawn from the seed)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": RECORD_HZ}

    def __init__(self, task: str | None = None, scene: str = "simple", cameras: tuple[str, ...] | list[str] = (PAPER_CAMERA,),
                 resolution: tuple[int, int] | list[int] | str = DEFAULT_RESOLUTION, depth: bool = False,
                 control_hz: float = RECORD_HZ, render_mode: str | None = None, water: str = "particles",
                 perturb: tuple[str, ...] | list[str] = (), randomise: tuple[str, ...] | list[str] = (),
                 tasks: tuple[str, ...] | list[str] = PAPER_TASKS, reward_mode: str = "sparse",
                 renderer: str = DEFAULT_RENDERER):
        cat = load_catalogue()
        try:
            resolution = parse_resolution(resolution)
        except ValueError as exc:
            raise EnvInputError(str(exc)) from None
        if not isinstance(depth, (bool, np.bool_)):
            raise EnvInputError(f"depth must be True or False, got {depth!r}")
        if isinstance(control_hz, bool) or not isinstance(control_hz, (int, float, np.number)) \
                or not CONTROL_HZ[0] <= float(control_hz) <= CONTROL_HZ[1]:
            raise EnvInputError(f"control_hz must be a number in [{CONTROL_HZ[0]}, {CONTROL_HZ[1]:g}], got {control_hz!r}")
        if reward_mode not in rewards.REWARD_MODES:
            raise EnvInputError(f"reward_mode must be one of {', '.join(rewards.REWARD_MODES)}, got {reward_mode!r}")
        if isinstance(cameras, str) or isinstance(tasks, str) or isinstance(perturb, str) or isinstance(randomise, str):
            raise EnvInputError("cameras, tasks, perturb and randomise are lists of names, not one string")
        self.looks = looks(parse_factors(perturb, "perturb"), parse_factors(randomise, "randomise"))
        for t in ([task] if task is not None else []) + list(tasks):
            if t not in TASKS:
                raise EnvInputError(f"unknown task {t!r}: one of {', '.join(TASKS)}")
        if not tasks:
            raise EnvInputError("tasks: give at least one task to draw from")
        self.tasks = TASKS.ordered(tasks)
        if scene not in SCENE_TYPES:
            raise EnvInputError(f"unknown scene {scene!r}: one of {', '.join(SCENE_TYPES)}")
        unknown = [c for c in cameras if c not in cat.cameras]
        if unknown or not cameras:
            raise EnvInputError(f"unknown camera {unknown[0] if unknown else '(none)'!r}: one of {', '.join(cat.cameras)}")
        if water not in WATER_MODES:
            raise EnvInputError(f"unknown water {water!r}: one of {', '.join(WATER_MODES)}")
        if renderer not in RENDERERS:
            raise EnvInputError(f"renderer must be one of {', '.join(RENDERERS)}, got {renderer!r}")
        if render_mode not in (None, "rgb_array"):
            raise EnvInputError(f"render_mode must be rgb_array or None, got {render_mode!r}")
        self.task, self.scene, self.cameras, self.depth = task, scene, tuple(cameras), bool(depth)
        self.reward_mode = reward_mode
        self.resolution = (int(resolution[0]), int(resolution[1]))
        self.control_hz, self.render_mode = float(control_hz), render_mode
        self.period = max(1, round(PHYSICS_HZ / self.control_hz))           # physics steps an action
        self.metadata = {**self.metadata, "render_fps": self.control_hz}
        self.cat = replace(cat, particles=replace(cat.particles, mode=water))
        self.world = World(self.cat, self.resolution, depth, self.cameras, renderer)
        self.renderer = self.world.renderer                                 # tiny or egl, as resolved
        self.ik = PlanarIK(load_arm())
        self.arm = self.world.arm_spec
        w, h = self.resolution
        obs: dict[str, spaces.Space] = {
            "pixels": spaces.Dict({c: spaces.Box(0, 255, (h, w, 3), np.uint8) for c in self.cameras}),
            # joint angles stay within their limits; a margin of half a turn keeps physics' overshoot inside
            "agent_pos": spaces.Box((self.arm.lower - np.pi).astype(np.float32),
                                    (self.arm.upper + np.pi).astype(np.float32), (6,), np.float32)}
        if depth:
            obs["depth"] = spaces.Dict({c: spaces.Box(0.0, float(cat.cameras[c].far), (h, w, 1), np.float32)
                                        for c in self.cameras})
        self.observation_space = spaces.Dict(obs)
        self.action_space = spaces.Box(-1.0, 1.0, (6,), np.float32)
        self.scene_spec: SceneSpec | None = None
        self.task_name: str | None = None
        self.judge: Judge | None = None
        self.cmd = np.zeros(6)
        self._frame: np.ndarray | None = None
        self._dense: rewards.DenseState | None = None
        self._warned_render = False

    # --- the Gymnasium API ----------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        s = int(seed) if seed is not None else int(self.np_random.integers(2**31))
        task = options.pop("task", None) or self.task or draw_task(s, self.tasks)
        scene = options.pop("scene", None) or self.scene
        if options:
            raise EnvInputError(f"unknown reset option(s): {', '.join(sorted(options))} (scene, task)")
        if task not in TASKS or scene not in SCENE_TYPES:
            raise EnvInputError(f"reset: unknown task {task!r} or scene {scene!r}")
        if self.task is not None and task != self.task:
            raise EnvInputError(f"this environment is {self.task}'s; reset asked for {task}")
        spec = TASKS[task].sample(s, scene, self.cat, self.ik)
        self.world.build(spec, draw(s, self.looks, self.cat, spec))
        self.scene_spec, self.task_name, self.seed_used = spec, task, s
        self.judge = TASKS[task].judge(self.world, spec)
        self.cmd = np.array(spec.home, dtype=float)
        self._dense = rewards.start(self)
        return self._observe(), self._info()

    def step(self, action):
        if self.judge is None or self.task_name is None:
            raise EnvInputError("step() before reset(): call reset() first")
        target = self.arm.denormalize(np.clip(check_action(action), -1.0, 1.0))
        start = self.cmd
        for i in range(1, self.period + 1):
            self.world.command(start + (target - start) * (i / self.period))
            self.world.step()
            self.judge.step()
        self.cmd = target
        self._grasp(target)
        terminated = self.judge.decided()
        out = self.outcome()
        assert self._dense is not None
        reward, terms = rewards.reward(self, self._dense, self.reward_mode, bool(terminated and out.success))
        info = self._info(out) | {"reward_terms": terms}
        return self._observe(), reward, terminated, False, info

    def render(self) -> np.ndarray | None:
        """The first camera's latest frame (rgb_array); None, with one warning, without a render mode."""
        if self.render_mode != "rgb_array":
            if not self._warned_render:
                gym.logger.warn("render() without render_mode='rgb_array' returns None: pass it to gym.make")
                self._warned_render = True
            return None
        return self._frame

    def close(self) -> None:
        self.world.close()

    # --- what an episode sees and is told ------------------------------------------------------------
    def _grasp(self, target: np.ndarray) -> None:
        """The expert's grasp rule for any policy: a closing gripper takes the object both jaws touch; and its
        release rule: an opening gripper lets go of what it holds (a task that sets a thing down)."""
        task = TASKS[self.task_name or ""]
        if task.release_above is not None and self.world.held_body is not None and target[5] > task.release_above:
            self.world.release()
            return
        role = task.grasp_role
        if role is None or self.world.held_body is not None or target[5] >= task.grasp_below:
            return
        assert self.scene_spec is not None
        self.world.try_grasp(self.world.bodies[[o.role for o in self.scene_spec.objects].index(role)])

    def _observe(self) -> dict[str, Any]:
        frames = self.world.render()
        obs: dict[str, Any] = {"pixels": {c: np.ascontiguousarray(frames[image_key(c)]) for c in self.cameras},
                               "agent_pos": self.world.joint_positions().astype(np.float32)}
        if self.depth:
            obs["depth"] = {c: frames[depth_key(c)].astype(np.float32) for c in self.cameras}
        self._frame = obs["pixels"][self.cameras[0]]
        return obs

    def outcome(self) -> Outcome:
        assert self.judge is not None
        return self.judge.outcome()

    def _info(self, out: Outcome | None = None) -> dict[str, Any]:
        out = out or self.outcome()
        stage = rewards.STAGES[self._dense.stage if self._dense else 0]
        return {"task": self.task_name, "scene": self.scene_spec.scene if self.scene_spec else None,
                "seed": self.seed_used, "is_success": bool(out.success), "success": bool(out.success),
                "judged": out.success is not None, "stage": stage, "outcome": out.meta()}


def check_action(action: Any) -> np.ndarray:
    """Six finite numbers, as a float array: anything else (None, a (7,) or (3, 2) array, a NaN) is refused, never
    reshaped or carried into the joints."""
    try:
        a = np.asarray(action, dtype=float)
    except (TypeError, ValueError):
        raise EnvInputError(f"action must be six numbers, got {type(action).__name__}") from None
    if action is None or a.shape != (6,):
        raise EnvInputError(f"action must have shape (6,), got {'None' if action is None else a.shape}")
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        raise EnvInputError(f"action has a non-finite value at index {int(bad[0])} ({a[bad[0]]})")
    return a
