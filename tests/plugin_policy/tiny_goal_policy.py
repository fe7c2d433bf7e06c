"""A goal policy from outside the workbench, in one module and one registration (the entry point beside it): a
three-layer convolutional network that predicts the task and the goal joints from the first frame. It trains with
`workbench train --variant tiny-goal`, is scored by `workbench evaluate` and rolls out with `workbench rollout
--policy tiny_goal`, with no change to the workbench: the goal policies' loss, validation, loading and rollout are
the workbench's (workbench/policies/goal)."""
from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from workbench.arm import load_arm
from workbench.policies.goal.config import GoalConfig
from workbench.policies.goal.training import goal_session
from workbench.policies.registry import PolicySpec
from workbench.tasks import TASKS
from workbench.train.profiles import get_profile


@dataclass
class TinyConfig(GoalConfig):
    variant: str = "tiny-goal"
    channels: int = 8
    policy: str = "tiny_goal"                 # names this policy in its checkpoints


class TinyGoalNet(nn.Module):
    def __init__(self, cfg: TinyConfig):
        super().__init__()
        self.cfg = cfg
        c = cfg.channels
        self.body = nn.Sequential(nn.Conv2d(cfg.in_channels, c, 5, stride=4), nn.BatchNorm2d(c), nn.ReLU(),
                                  nn.Conv2d(c, 2 * c, 3, stride=2), nn.BatchNorm2d(2 * c), nn.ReLU(),
                                  nn.AdaptiveAvgPool2d(1), nn.Flatten())
        self.task_head = nn.Linear(2 * c, len(cfg.tasks))
        self.joint_head = nn.Linear(2 * c + len(cfg.tasks), len(cfg.joints) or 6)

    def forward(self, x: torch.Tensor) -> dict:
        f = self.body(x)
        logits = self.task_head(f)
        joints = self.joint_head(torch.cat([f, torch.softmax(logits, dim=1)], dim=1))
        return {"joints": joints, "task_logits": logits, "aux_logits": None}


def make_model(cfg, mcfg: TinyConfig, device: torch.device):
    torch.manual_seed(cfg.seed)
    return TinyGoalNet(mcfg).to(device), None


def session(cfg):
    prof, arm = get_profile(cfg.profile), load_arm()
    mcfg = TinyConfig(width=prof.width, input_size=prof.input_size, tasks=TASKS.ordered(cfg.tasks or TASKS),
                      joints=arm.names, joint_low=tuple(arm.lower.tolist()), joint_high=tuple(arm.upper.tolist()),
                      cameras=tuple(cfg.cameras))
    return goal_session(cfg, mcfg, make_model)


POLICY = PolicySpec(
    name="tiny_goal", title="tiny goal network", about="a plug-in: three convolutions to the task and the goal",
    make_ref="workbench.policies.goal.rollout:GoalPolicy", variants=("tiny-goal",),
    session_ref="tiny_goal_policy:session", load_ref="workbench.policies.goal.loading:load",
    config_ref="tiny_goal_policy:TinyConfig", model_ref="tiny_goal_policy:TinyGoalNet",
    describe_ref="workbench.policies.goal.training:describe", goal=True, needs="checkpoint")
