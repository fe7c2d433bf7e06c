"""A behaviour-cloning checkpoint in closed loop: ACT's temporal ensemble of the action chunks that cover each step."""
from __future__ import annotations

from pathlib import Path
from typing import Any, cast

import numpy as np
import torch

from workbench.arm import load_arm
from workbench.device import pick_device
from workbench.errors import WorkbenchError
from workbench.policies.bc.model import BCNet
from workbench.policies.checks import trained_precision
from workbench.policies.loading import load_policy_model
from workbench.train.checkpoint import load_checkpoint
from workbench.train.data import frames_input
from workbench.train.precision import autocast, resolve_precision

ENSEMBLE_M = 0.01          # ACT's temporal-ensembling rate: weights exp(-m i), the oldest prediction first


class BCPolicy:
    """A behaviour-cloning checkpoint in closed loop: every step the frame and the joint angles give a chunk of the
    next K actions, and the action sent is ACT's temporal ensemble of every chunk that covers this step. `bc-told`
    is told the episode's task (read from the environment, as Fig. 1's one-hot vector); `bc` is not."""

    def __init__(self, env, checkpoint: Path | None = None, device: str = "cpu", precision: str | None = None,
                 ensemble: float = ENSEMBLE_M, **_: Any):
        if checkpoint is None:
            raise WorkbenchError("--policy bc needs --checkpoint")
        self.env = env.unwrapped
        ck = load_checkpoint(checkpoint)
        self.model = cast(BCNet, load_policy_model(ck, checkpoint, policy="bc"))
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
