"""An exponential moving average of the weights (Polyak averaging), the model that validation, best.pt and
prediction use when the recipe's `ema` is on.

Why: a short run ends on the steep part of its learning curve, where the last epoch's weights, and so the epoch
that validation keeps, swing with any small numerical difference; their average over the last few epochs does
not. Every floating tensor of the state (parameters and BatchNorm's running statistics) is averaged, as timm's
ModelEmaV2 does, so the averaged model's statistics belong to its own weights; integers (BatchNorm's batch count)
are copied. The decay warms up, min(decay, (1 + t) / (10 + t)) at step t (TensorFlow's num_updates form), so the
average follows the young model instead of remembering its random start.
"""
from __future__ import annotations

import copy

import torch
from torch import nn


def ema_decay(decay: float, step: int) -> float:
    """The decay used at optimiser step `step` (1-based): the recipe's, warmed up."""
    return min(decay, (1 + step) / (10 + step))


class WeightAverage:
    """The averaged copy of a model, updated after every optimiser step; `steps` is saved with it for --resume."""

    def __init__(self, model: nn.Module, decay: float) -> None:
        self.decay = decay
        self.model = copy.deepcopy(model).eval()
        for p in self.model.parameters():
            p.requires_grad_(False)
        self.steps = 0

    @torch.no_grad()
    def update(self, model: nn.Module) -> None:
        self.steps += 1
        keep = ema_decay(self.decay, self.steps)
        mine, theirs = self.model.state_dict(), model.state_dict()
        for name, a in mine.items():
            b = theirs[name]
            if a.is_floating_point():
                a.lerp_(b.to(a.dtype), 1.0 - keep)       # a <- keep * a + (1 - keep) * b, in place
            else:
                a.copy_(b)

    def state(self) -> dict:
        return {"steps": self.steps, "decay": self.decay}

    def load(self, weights: dict[str, torch.Tensor], state: dict) -> None:
        self.model.load_state_dict(weights)
        self.steps = int(state["steps"])
