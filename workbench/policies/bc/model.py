"""Behaviour cloning (the "traditional" side of the paper's Fig. 1): a closed-loop visuomotor policy that maps the
camera frame and the joint angles to the next joint targets, step after step, until the task is done.

    frame -> encoder (ResNet-18 trunk) -> spatial softmax (keypoints) -\
    agent_pos (6, normalised) -----------------------------------------+-> MLP -> chunk of K next actions (K, 6)
    one-hot task (variant bc-told only) --------------------------------/

Action chunks as in ACT (Zhao et al. 2023): each step predicts the next K actions, and the action sent is the
temporal ensemble of every chunk that covers the step (policies.BCPolicy). Chosen over a recurrent policy
(robomimic's BC-RNN) because a chunk policy has no hidden state: every recorded frame is an independent training
sample, shuffled in batches as MSRnet's images are, which is what 2 cores can train in minutes; the chunk damps the
compounding of one-step errors that a one-step policy suffers. The demonstrations are scripted, one motion a
scene, so an L1 regression of the chunk suffices (ACT's CVAE is for the many modes of human demos). The spatial
softmax (robomimic's VisualCore) turns the map into where its features are: what reaching a cup needs.

Variants (config.BC_VARIANTS): `bc`, not told the task (it must see it, as MSRnet does), and `bc-told`, given the one-hot
task, the multi-task BC of Fig. 1.
"""
from __future__ import annotations

import torch
from torch import nn

from workbench.errors import WorkbenchError
from workbench.models import resnet  # noqa: F401  (registers the encoders)
from workbench.models.encoders import make_encoder
from workbench.policies.bc.config import BCConfig


class SpatialSoftmax(nn.Module):
    """(B, C, h, w) -> (B, 2K): the expected image coordinates (in [-1, 1]) of K learnt keypoint maps."""

    def __init__(self, channels: int, keypoints: int):
        super().__init__()
        self.proj = nn.Conv2d(channels, keypoints, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, _, h, w = x.shape
        att = torch.softmax(self.proj(x).flatten(2).float(), dim=-1)          # (B, K, h*w), in fp32
        ys, xs = torch.meshgrid(torch.linspace(-1, 1, h, device=x.device), torch.linspace(-1, 1, w, device=x.device),
                                indexing="ij")
        grid = torch.stack([xs.flatten(), ys.flatten()], dim=1)               # (h*w, 2)
        return (att @ grid).reshape(b, -1)


class BCNet(nn.Module):
    def __init__(self, cfg: BCConfig):
        super().__init__()
        cfg.validate()
        self.cfg = cfg
        self.encoder = make_encoder(cfg.encoder, cfg.width)
        self.pool = SpatialSoftmax(self.encoder.out_channels, cfg.keypoints)
        n_joints = len(cfg.joints) or 6
        cin = 2 * cfg.keypoints + n_joints + (len(cfg.tasks) if cfg.told else 0)
        layers: list[nn.Module] = []
        for h in cfg.hidden:
            layers += [nn.Linear(cin, h), nn.ReLU(inplace=True)]
            cin = h
        layers.append(nn.Linear(cin, cfg.chunk * n_joints))
        self.head = nn.Sequential(*layers)
        self.n_joints = n_joints

    def forward(self, image: torch.Tensor, agent_pos: torch.Tensor, task: torch.Tensor | None = None) -> torch.Tensor:
        """image (B, 3, H, W) normalised, agent_pos (B, 6) normalised joints, task (B,) indices (bc-told) ->
        (B, chunk, 6) normalised joint targets for the next `chunk` steps."""
        parts = [self.pool(self.encoder(image)), agent_pos.to(torch.float32)]
        if self.cfg.told:
            if task is None:
                raise WorkbenchError("a bc-told policy needs the task")
            parts.append(nn.functional.one_hot(task.long(), len(self.cfg.tasks)).to(torch.float32))
        out = self.head(torch.cat([p.to(parts[0].dtype) for p in parts], dim=1))
        return out.reshape(-1, self.cfg.chunk, self.n_joints)
