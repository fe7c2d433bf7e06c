"""The recipe made concrete: parameter groups, the optimiser and a per-batch learning-rate schedule.

New layers (the control module and the task-sized heads) and the backbones are separate groups, so a
fine-tune or an ImageNet start can move the backbones more slowly (`backbone_lr_scale`).
"""
from __future__ import annotations

import math

import torch
from torch import nn

from workbench.train.profiles import Recipe


def parameter_groups(model: nn.Module, recipe: Recipe) -> list[dict]:
    """[new layers at lr, backbones at lr * backbone_lr_scale]; empty groups are left out."""
    new_prefixes = ("control.",)
    heads = getattr(model, "head_prefixes", lambda: ())()
    new: list[nn.Parameter] = []
    backbone: list[nn.Parameter] = []
    for name, p in model.named_parameters():
        (new if name.startswith(new_prefixes + tuple(heads)) else backbone).append(p)
    groups = [{"params": new, "lr": recipe.lr, "name": "new_layers"},
              {"params": backbone, "lr": recipe.lr * recipe.backbone_lr_scale, "name": "backbone"}]
    return [g for g in groups if g["params"]]


# torch's fused kernel (one over all 571 parameter tensors of the cpu profile's MSRnet: its AdamW step 8 ms instead of
# 24, benchmarks/train_roofline.py) is not the default: the 20-epoch MSRnet of an early quickstart, same data and seed, scored
# Pre-rate(4.5) 58.7% with it against 82.7% with torch's per-tensor default (one seed each, docs/history.md). Its
# update agrees with the default's to 1e-7 a step; a short run amplifies that, and the gain (1.05-1.16x) is not worth
# an unexplained drop. make_optimizer(fused=True) keeps it for the roofline.
FUSED = False


def make_optimizer(model: nn.Module, recipe: Recipe, fused: bool = FUSED) -> torch.optim.Optimizer:
    """The recipe's optimiser, its fused kernel or (fused=False) torch's per-tensor default."""
    groups = parameter_groups(model, recipe)
    if recipe.optimizer == "sgd":
        return torch.optim.SGD(groups, lr=recipe.lr, momentum=recipe.momentum, weight_decay=recipe.weight_decay,
                               fused=fused or None)
    return torch.optim.AdamW(groups, lr=recipe.lr, betas=(recipe.momentum, 0.999), weight_decay=recipe.weight_decay,
                             fused=fused or None)


def make_scheduler(opt: torch.optim.Optimizer, recipe: Recipe, total_steps: int):
    """Stepped once per batch. One-cycle is torch's, peaking at each group's lr; it also cycles momentum (AdamW's
    beta1) between `momentum` - 0.1 and `momentum`. A run too short for its phases (a few steps) stays constant."""
    total_steps = max(1, total_steps)
    if recipe.schedule == "onecycle" and total_steps >= 4:
        pct = max(recipe.warmup, 1.5 / total_steps)          # torch divides by (pct * steps - 1)
        return torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=[g["lr"] for g in opt.param_groups],
                                                   total_steps=total_steps, pct_start=min(pct, 0.9),
                                                   max_momentum=recipe.momentum,
                                                   base_momentum=max(0.0, recipe.momentum - 0.1))
    if recipe.schedule == "onecycle":
        return torch.optim.lr_scheduler.LambdaLR(opt, lambda step: 1.0)
    warm = int(round(recipe.warmup * total_steps))

    def factor(step: int) -> float:
        if step < warm:
            return (step + 1) / warm
        if recipe.schedule == "constant":
            return 1.0
        s = (step - warm) / max(1, total_steps - warm)
        return 0.5 * (1 + math.cos(math.pi * min(1.0, s)))

    return torch.optim.lr_scheduler.LambdaLR(opt, factor)
