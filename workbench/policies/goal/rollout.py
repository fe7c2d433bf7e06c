"""A goal policy in closed loop, the paper's pipeline end to end: from the first frame the model predicts the task
(its reasoning branch) and the goal joints, then the predicted task's approach and finish are sent as actions, the
way closed-loop scoring drives them. The scripted part knows what the robot holds (the held cup's height, for the
pour point), as a robot does: the environment's scene is read for that, never for the target.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from workbench.device import pick_device
from workbench.errors import WorkbenchError
from workbench.expert import plan_actions
from workbench.policies.base import ScriptedPolicy
from workbench.policies.checks import trained_precision
from workbench.policies.loading import load_policy_model
from workbench.tasks import TASKS
from workbench.train.checkpoint import load_checkpoint
from workbench.train.data import frames_input
from workbench.train.loss import denormalise
from workbench.train.precision import as_fp32, autocast, resolve_precision


class GoalPolicy(ScriptedPolicy):
    """Predict (task, goal joints) from the first observation, then play the predicted task's whole plan."""

    def __init__(self, env, checkpoint: Path | None = None, device: str = "cpu", precision: str | None = None,
                 policy: str | None = None, **_: Any):
        super().__init__()
        if checkpoint is None:
            raise WorkbenchError("this policy needs --checkpoint")
        self.env = env.unwrapped
        ck = load_checkpoint(checkpoint)
        self.model = load_policy_model(ck, checkpoint, goal=True, policy=policy)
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
