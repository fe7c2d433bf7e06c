"""A goal policy's model from its checkpoint: rebuilt from the config the checkpoint holds, by the classes its
PolicySpec names (config_ref, model_ref), and refused, in one line, when it was made for another arm or task set,
its weights are not finite, or its config was edited so that the model cannot take (or was not trained at) its
input."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from torch import nn

from workbench.device import fast_layout
from workbench.errors import WorkbenchError, first_line
from workbench.policies.checks import check_arm_and_tasks, check_finite_weights, check_input_size
from workbench.policies.registry import POLICIES
from workbench.registry import resolve


def load(ck: dict, path: Path) -> nn.Module:
    """The goal model of checkpoint `ck` (read from `path`), by its policy's classes."""
    spec = POLICIES.owner(ck["config"].get("model", {}))
    if spec.config_ref is None or spec.model_ref is None:
        raise WorkbenchError(f"{path}: policy {spec.name!r} names no config and model classes to rebuild it")
    return load_goal_model(ck, path, resolve(spec.config_ref), resolve(spec.model_ref))


def load_goal_model(ck: dict, path: Path, config_cls: Any, model_cls: Any) -> nn.Module:
    check_input_size(ck, path)
    mcfg = config_cls.from_dict(ck["config"]["model"])
    check_arm_and_tasks(mcfg, path)
    check_finite_weights(ck["model"], path)
    try:
        model = model_cls(mcfg)
    except (TypeError, ValueError) as exc:
        raise WorkbenchError(f"{path}: its config does not build a model ({first_line(exc)}); edited?") from None
    try:
        model.load_state_dict(ck["model"], strict=True)
    except RuntimeError:
        raise WorkbenchError(f"{path}: its weights do not fit its own config") from None
    model = fast_layout(model).eval()
    dry_run(model, path)
    return model


def dry_run(model: nn.Module, path: Path) -> None:
    """One blank input through the model: a config whose input the network cannot take fails here, in one line,
    not in the middle of the evaluation."""
    cfg: Any = model.cfg
    w, h = cfg.input_size
    shape = (1, cfg.in_channels, h, w) if cfg.views == 1 else (1, cfg.views, cfg.in_channels, h, w)
    try:
        with torch.no_grad():
            model(torch.zeros(shape))
    except RuntimeError:
        what = getattr(cfg, "backbone", None) or type(model).__name__
        raise WorkbenchError(f"{path}: its {what} cannot take its config input_size {w}x{h} (edited?)") from None
