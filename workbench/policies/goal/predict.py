"""Batched prediction over a loader: validation and evaluation share it."""
from __future__ import annotations

from typing import Any

import torch
from torch import nn
from torch.utils.data import DataLoader

from workbench.train.precision import as_fp32, autocast


@torch.no_grad()
def predict(model: nn.Module, loader: DataLoader, device: torch.device, precision: str = "fp32") -> dict[str, Any]:
    """joints, logits, true_joints, true_task: fp32 arrays (whatever `precision` the forward ran at), but `logits`
    None for a model with no reasoning branch."""
    model.eval()
    joints, logits, true_j, true_t = [], [], [], []
    for x, j, t in loader:
        with autocast(precision, device):
            out = as_fp32(model(x.to(device)))
        joints.append(out["joints"].cpu())
        if out["task_logits"] is not None:
            logits.append(out["task_logits"].cpu())
        true_j.append(j)
        true_t.append(t)
    return {"joints": torch.cat(joints).numpy(), "logits": torch.cat(logits).numpy() if logits else None,
            "true_joints": torch.cat(true_j).numpy(), "true_task": torch.cat(true_t).numpy()}
