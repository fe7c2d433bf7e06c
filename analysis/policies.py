"""Policies for `workbench rollout`: the MSRnet pipeline and a behaviour-cloning policy from their checkpoints, and a
user's own from `module:factory`.

The MSRnet policy is the paper's pipeline end to end: from the first frame it predicts the task (its reasoning
branch) and the goal joints, then drives the predicted task's approach and finish as actions, the way closed-
loop scoring does. The scripted part knows what the robot holds (the held cup's height, for the pour point),
as a robot does: the environment's scene is read for that, never for the target.
"""
from __future__ import annotations

import importlib
import inspect
from pathlib import Path
from typing import Any, cast

import numpy as np
import torch

from workbench.analysis.evaluate import (
    check_arm_and_tasks,
    check_finite_weights,
    check_input_size,
    model_from_checkpoint,
    trained_precision,
)
from workbench.arm import load_arm
from workbench.device import fast_layout, pick_device
from workbench.envs.policies import ExpertPolicy, ReplayPolicy, ScriptedPolicy
from workbench.errors import WorkbenchError
from workbench.expert import plan_actions
from workbench.models.bc import BCConfig, BCNet, is_bc_config
from workbench.tasks import TASKS
from workbench.train.checkpoint import load_checkpoint
from workbench.train.data import frames_input
from workbench.train.loss import denormalise
from workbench.train.precision import as_fp32, autocast, resolve_precision

BUILT_IN = ("expert", "replay", "msrnet", "bc")
ENSEMBLE_M = 0.01          # ACT's temporal-ensembling rate: weights exp(-m i), the oldest prediction first


class MSRnetPolicy(ScriptedPolicy):
    """Predict (task, goal joints) from the first observation, then play the predicted task's whole plan."""

    def __init__(self, env, checkpoint: Path, device: str = "cpu", precision: str | None = None):
        super().__init__()
        self.env = env.unwrapped
        ck = load_checkpoint(checkpoint)
        self.model = model_from_checkpoint(ck, checkpoint)
        self.dev = pick_device(device)
        self.precision = resolve_precision(precision or trained_precision(ck), self.dev)
        self.model.to(self.dev)
        cfg = self.model.cfg
        missing = [c for c in cfg.cameras if c not in self.env.cameras]
        if missing or (cfg.depth and not self.env.depth):
            raise WorkbenchError(f"{checkpoint}: the model needs camera(s) {', '.join(cfg.cameras)}"
                                 f"{' with depth' if cfg.depth else ''}; the environment gives "
                                 f"{', '.join(self.env.cameras)}{' with depth' if self.env.depth else ''}")
        self.pred_task: str | None = None
        self.goal: np.ndarray | None = None

    def reset(self) -> None:
        self.pred_task, self.goal = None, None
        self.follow(np.zeros((0, 6), dtype=np.float32))

    @torch.no_grad()
    def predict(self, obs: dict[str, Any]) -> tuple[str, np.ndarray]:
        """(the task the model infers, or the scene's for a model with no reasoning branch; goal joints, radians)."""
        cfg = self.model.cfg
        rgb = [obs["pixels"][c] for c in cfg.cameras]
        depth = [obs["depth"][c] for c in cfg.cameras] if cfg.depth else None
        w, h = cfg.input_size
        x = frames_input(rgb, depth, (int(w), int(h))).unsqueeze(0).to(self.dev)
        with autocast(self.precision, self.dev):
            out = as_fp32(self.model(x))
        q = denormalise(out["joints"].double().cpu()).numpy()[0]
        if out["task_logits"] is not None:
            task = cfg.tasks[int(out["task_logits"].argmax(dim=1)[0])]
        else:
            task = cfg.own_task or self.env.task_name         # told the task, as the paper's other models are
        return task, q

    def act(self, obs: dict[str, Any]) -> np.ndarray:
        if self.goal is None:
            e = self.env
            self.pred_task, self.goal = self.predict(obs)
            plan = TASKS[self.pred_task].approach(self.goal, e.ik, e.scene_spec, e.cat, whole=True)
            self.follow(plan_actions(np.asarray(e.scene_spec.home, dtype=float), plan, e.control_hz, e.arm))
        return self.next_action()


def bc_from_checkpoint(ck: dict, path: Path) -> BCNet:
    """A BC policy rebuilt from its checkpoint, refusing an MSRnet one, another arm's or task set's, or one whose
    weights are not finite or do not fit its config."""
    cfg_d = ck["config"].get("model", {})
    if not is_bc_config(cfg_d):
        raise WorkbenchError(f"{path}: an MSRnet checkpoint ({cfg_d.get('variant')}), not a BC policy; roll it out with "
                             "--policy msrnet")
    check_input_size(ck, path)
    cfg = BCConfig.from_dict(cfg_d)
    check_arm_and_tasks(cfg, path)
    check_finite_weights(ck["model"], path)
    try:
        model = BCNet(cfg)
        model.load_state_dict(ck["model"], strict=True)
    except (TypeError, ValueError, RuntimeError, WorkbenchError) as exc:
        raise WorkbenchError(f"{path}: its weights do not fit its own config ({str(exc).splitlines()[0][:120]})") from None
    return cast(BCNet, fast_layout(model)).eval()


class BCPolicy:
    """A behaviour-cloning checkpoint in closed loop: every step the frame and the joint angles give a chunk of the
    next K actions, and the action sent is ACT's temporal ensemble of every chunk that covers this step. `bc-told`
    is told the episode's task (read from the environment, as Fig. 1's one-hot vector); `bc` is not."""

    def __init__(self, env, checkpoint: Path, device: str = "cpu", precision: str | None = None,
                 ensemble: float = ENSEMBLE_M):
        self.env = env.unwrapped
        ck = load_checkpoint(checkpoint)
        self.model = bc_from_checkpoint(ck, checkpoint)
        self.dev = pick_device(device)
        self.precision = resolve_precision(precision or trained_precision(ck), self.dev)
        self.model.to(self.dev)
        self.arm = load_arm()
        self.m = float(ensemble)
        self.pred_task: str | None = None
        self.t = 0
        self.chunks: list[tuple[int, np.ndarray]] = []

    def reset(self) -> None:
        self.t, self.chunks = 0, []

    @torch.no_grad()
    def chunk(self, obs: dict[str, Any]) -> np.ndarray:
        """(K, 6) normalised joint targets for the steps t+1 .. t+K."""
        cfg = self.model.cfg
        w, h = cfg.input_size
        x = frames_input([obs["pixels"][cfg.cameras[0]]], None, (int(w), int(h))).unsqueeze(0).to(self.dev)
        pos = torch.from_numpy(self.arm.normalize(np.asarray(obs["agent_pos"], dtype=np.float64))
                               .astype(np.float32))[None].to(self.dev)
        task = None
        if cfg.told:
            task = torch.tensor([list(cfg.tasks).index(self.env.task_name)], device=self.dev)
        with autocast(self.precision, self.dev):
            out = self.model(x, pos, task)
        return out.float().cpu().numpy()[0]

    def act(self, obs: dict[str, Any]) -> np.ndarray:
        k = self.model.cfg.chunk
        self.chunks = [(s, c) for s, c in self.chunks if self.t - s < k] + [(self.t, self.chunk(obs))]
        action = temporal_ensemble(self.chunks, self.t, self.m)
        self.t += 1
        return action


def temporal_ensemble(chunks: list[tuple[int, np.ndarray]], t: int, m: float = ENSEMBLE_M) -> np.ndarray:
    """ACT's action at step t from the chunks predicted at steps s <= t (each (K, 6), oldest first) that reach t:
    the mean of their predictions for t weighted exp(-m i), i = 0 for the oldest; clipped to the action space."""
    preds = np.stack([c[t - s] for s, c in chunks if 0 <= t - s < len(c)])
    w = np.exp(-m * np.arange(len(preds)))
    return np.clip((w[:, None] * preds).sum(axis=0) / w.sum(), -1.0, 1.0).astype(np.float32)


def user_policy(spec: str, env) -> Any:
    """`module:factory` -> the factory's policy (called with the environment if it takes an argument)."""
    module, _, name = spec.partition(":")
    if not module or not name:
        raise WorkbenchError(f"--policy {spec!r}: one of {', '.join(BUILT_IN)}, or module:factory")
    try:
        factory = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as exc:
        raise WorkbenchError(f"--policy {spec}: cannot load it ({type(exc).__name__}: {exc})") from None
    try:
        takes_env = bool(inspect.signature(factory).parameters)
    except (TypeError, ValueError):
        takes_env = False
    policy = factory(env) if takes_env else factory()
    if not (callable(getattr(policy, "reset", None)) and callable(getattr(policy, "act", None))):
        raise WorkbenchError(f"--policy {spec}: the factory's object needs reset() and act(obs) methods")
    return policy


def make_policy(name: str, env, checkpoint: Path | None = None, actions: np.ndarray | None = None,
                device: str = "cpu", precision: str | None = None) -> Any:
    if name == "expert":
        return ExpertPolicy(env)
    if name == "replay":
        assert actions is not None
        return ReplayPolicy(actions)
    if name == "msrnet":
        if checkpoint is None:
            raise WorkbenchError("--policy msrnet needs --checkpoint")
        return MSRnetPolicy(env, checkpoint, device, precision)
    if name == "bc":
        if checkpoint is None:
            raise WorkbenchError("--policy bc needs --checkpoint")
        return BCPolicy(env, checkpoint, device, precision)
    return user_policy(name, env)
