"""MSRnet's part of a training run: its config from the run's options and profile, and its model, from scratch,
from ImageNet weights (--pretrained) or from the model it fine-tunes (--init-from); the rest is the goal policies'
session and algorithm (policies/goal/training.py)."""
from __future__ import annotations

from pathlib import Path
from typing import cast

import torch

from workbench.arm import load_arm
from workbench.device import fast_layout
from workbench.errors import WorkbenchError
from workbench.models.backbones import load_imagenet, transfer
from workbench.policies.goal.training import goal_session
from workbench.policies.msrnet.config import ModelConfig, one_task
from workbench.policies.msrnet.model import MSRnet
from workbench.tasks import TASKS
from workbench.train.checkpoint import SEEN, load_checkpoint
from workbench.train.config import TrainConfig
from workbench.train.profiles import Recipe, get_profile
from workbench.train.trainer import Session, claim_out


def refuse_task_option(cfg: TrainConfig) -> None:
    """--task picks a task-specific model's task; a multi-task model ignoring it would train on every task."""
    if cfg.task is not None and not one_task(cfg.variant):
        raise WorkbenchError(f"--task {cfg.task} is for --variant task-specific; {cfg.variant} learns every task "
                             f"(pass --variant task-specific --task {cfg.task} for a model of that task alone)")


def model_config(cfg: TrainConfig, recipe: Recipe | None = None, tasks: tuple[str, ...] | None = None) -> ModelConfig:
    """The model of a run; `tasks` its classes (run_tasks: the dataset's), every registered task until they are read."""
    prof = get_profile(cfg.profile)
    recipe = recipe or cfg.recipe()
    arm = load_arm()
    return ModelConfig(variant=cfg.variant, backbone=cfg.backbone, width=prof.width, input_size=prof.input_size,
                       tasks=tasks or TASKS.ordered(cfg.tasks or TASKS), joints=arm.names, joint_low=tuple(arm.lower.tolist()),
                       joint_high=tuple(arm.upper.tolist()), task=cfg.task if one_task(cfg.variant) else None,
                       init_std=recipe.init_std, cameras=tuple(cfg.cameras), depth=bool(cfg.depth),
                       fusion=cfg.fusion)


def load_pretrained(model: MSRnet, path: Path) -> int:
    """ImageNet weights (a torchvision file, checked strictly) into every branch of the model."""
    state = load_imagenet(model.cfg.backbone, path)
    if model.cfg.width != 1.0:
        raise WorkbenchError(f"--pretrained needs width 1 (the paper profile); this profile has width {model.cfg.width}")
    n = transfer(model.feature_branch, state)
    if model.reasoning:
        n += transfer(model.reasoning_branch, state)
    return n


def make_model(cfg: TrainConfig, mcfg: ModelConfig, device: torch.device) -> tuple[MSRnet, dict | None]:
    """The model on `device` at the run's seed, from ImageNet weights (--pretrained) or the model it fine-tunes
    (--init-from); with that model's record of the demos it saw, which this run inherits."""
    torch.manual_seed(cfg.seed)
    model = cast(MSRnet, fast_layout(MSRnet(mcfg).to(device)))
    if cfg.pretrained:
        load_pretrained(model, Path(cfg.pretrained))
    if not cfg.init_from:
        return model, None
    src = load_checkpoint(Path(cfg.init_from))
    if ModelConfig.from_dict(src["config"]["model"]) != mcfg:
        raise WorkbenchError(f"{cfg.init_from}: its model ({src['config']['model'].get('variant')}, "
                             f"{src['config']['model'].get('backbone')}) differs from this run's")
    model.load_state_dict(src["model"])
    return model, src.get(SEEN)


def session(cfg: TrainConfig) -> Session:
    """An MSRnet run (or one of the paper's baselines): every option checked before anything is read."""
    claim_out(Path(cfg.out), cfg.resume, cfg.overwrite)
    if cfg.options:
        raise WorkbenchError(f"--{next(iter(cfg.options)).replace('_', '-')} is not for --variant {cfg.variant}")
    recipe = cfg.recipe()
    cfg.loss.validate()
    mcfg = model_config(cfg, recipe)
    mcfg.validate()
    refuse_task_option(cfg)
    cfg.resolved_precision()
    return goal_session(cfg, mcfg, make_model)
