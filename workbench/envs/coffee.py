"""The coffee-maker scenes as one Gymnasium environment: a policy's joint targets in, camera frames out, the
episode judged by the task's physical outcome.

Following LeRobot's gym environments: observations `{"pixels": {camera: uint8 HxWx3}, "agent_pos": float32 (6,)}`
(joint angles, radians, as the dataset's `obs/joint_pos`; with depth, `"depth": {camera: float32 HxWx1}`), actions
`Box(-1, 1, (6,))`, the normalised joint targets the dataset's `actions` hold. An action is reached linearly over
its control period, so a demo's recorded actions replayed at its record rate retrace its commands.
`reset(seed=s)` builds the scene `collect` builds for seed s (a demo's `seed` attribute); `options` may name the
`scene` and, for CoffeeMaker-v0, the `task`, to replay a recorded demo. `info["is_success"]` is the outcome;
`terminated` once the task's judge has decided, `truncated` at `max_episode_steps` (gymnasium's TimeLimit).
`perturb` / `randomise` (["light=0.5", "camera", ...], as `collect` takes them) draw perturbation factors per episode
from its seed, as collection does: episode s under `perturb` looks as the perturbed demo of seed s (perturb.py).
"""
from __future__ import annotations

from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from workbench.arm import PlanarIK, load_arm
from workbench.cameras import depth_key, image_key
from workbench.constants import PHYSICS_HZ
from workbench.errors import WorkbenchError
from workbench.perturb import draw, looks, parse_factors
from workbench.scenes.catalogue import PAPER_CAMERA, WATER_MODES, load_catalogue
from workbench.tasks import PAPER_TASKS, SCENE_TYPES, TASKS, env_name
from workbench.tasks.base import SceneSpec
from workbench.tasks.outcome import Judge, Outcome
from workbench.world import World

COFFEE_MAKER = "workbench/CoffeeMaker-v0"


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
                 resolution: tuple[int, int] | list[int] = (640, 480), depth: bool = False, control_hz: float = RECORD_HZ,
                 render_mode: str | None = None, water: str = "particles", perturb: tuple[str, ...] | list[str] = (),
                 randomise: tuple[str, ...] | list[str] = (), tasks: tuple[str, ...] | list[str] = PAPER_TASKS):
        cat = load_catalogue()
        self.looks = looks(parse_factors(perturb, "perturb"), parse_factors(randomise, "randomise"))
        for t in ([task] if task is not None else []) + list(tasks):
            if t not in TASKS:
                raise WorkbenchError(f"unknown task {t!r}: one of {', '.join(TASKS)}")
        if not tasks:
            raise WorkbenchError("tasks: give at least one task to draw from")
        self.tasks = TASKS.ordered(tasks)
        if scene not in SCENE_TYPES:
            raise WorkbenchError(f"unknown scene {scene!r}: one of {', '.join(SCENE_TYPES)}")
        unknown = [c for c in cameras if c not in cat.cameras]
        if unknown or not cameras:
            raise WorkbenchError(f"unknown camera {unknown[0] if unknown else '(none)'!r}: one of {', '.join(cat.cameras)}")
        if not 0 < control_hz <= PHYSICS_HZ:
            raise WorkbenchError(f"control_hz must be in (0, {PHYSICS_HZ}], got {control_hz}")
        if water not in WATER_MODES:
            raise WorkbenchError(f"unknown water {water!r}: one of {', '.join(WATER_MODES)}")
        if render_mode not in (None, "rgb_array"):
            raise WorkbenchError(f"render_mode must be rgb_array or None, got {render_mode!r}")
        self.task, self.scene, self.cameras, self.depth = task, scene, tuple(cameras), depth
        self.resolution = (int(resolution[0]), int(resolution[1]))
        self.control_hz, self.render_mode = float(control_hz), render_mode
        self.period = max(1, round(PHYSICS_HZ / self.control_hz))           # physics steps an action
        self.metadata = {**self.metadata, "render_fps": self.control_hz}
        self.cat = replace(cat, particles=replace(cat.particles, mode=water))
        self.world = World(self.cat, self.resolution, depth, self.cameras)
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

    # --- the Gymnasium API ----------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        s = int(seed) if seed is not None else int(self.np_random.integers(2**31))
        task = options.pop("task", None) or self.task or draw_task(s, self.tasks)
        scene = options.pop("scene", None) or self.scene
        if options:
            raise WorkbenchError(f"unknown reset option(s): {', '.join(sorted(options))} (scene, task)")
        if task not in TASKS or scene not in SCENE_TYPES:
            raise WorkbenchError(f"reset: unknown task {task!r} or scene {scene!r}")
        if self.task is not None and task != self.task:
            raise WorkbenchError(f"this environment is {self.task}'s; reset asked for {task}")
        spec = TASKS[task].sample(s, scene, self.cat, self.ik)
        self.world.build(spec, draw(s, self.looks, self.cat, spec))
        self.scene_spec, self.task_name, self.seed_used = spec, task, s
        self.judge = TASKS[task].judge(self.world, spec)
        self.cmd = np.array(spec.home, dtype=float)
        return self._observe(), self._info()

    def step(self, action):
        assert self.judge is not None and self.task_name is not None, "call reset() first"
        target = self.arm.denormalize(np.clip(np.asarray(action, dtype=float).reshape(6), -1.0, 1.0))
        start = self.cmd
        for i in range(1, self.period + 1):
            self.world.command(start + (target - start) * (i / self.period))
            self.world.step()
            self.judge.step()
        self.cmd = target
        self._grasp(target)
        terminated = self.judge.decided()
        info = self._info()
        reward = float(terminated and bool(info["is_success"]))
        return self._observe(), reward, terminated, False, info

    def render(self) -> np.ndarray | None:
        """The first camera's latest frame (rgb_array)."""
        if self.render_mode != "rgb_array":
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

    def _info(self) -> dict[str, Any]:
        out = self.outcome()
        return {"task": self.task_name, "scene": self.scene_spec.scene if self.scene_spec else None,
                "seed": self.seed_used, "is_success": bool(out.success), "outcome": out.meta()}
