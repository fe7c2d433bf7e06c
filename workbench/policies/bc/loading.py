"""A behaviour-cloning policy's network from its checkpoint, checked as every policy's is (policies/checks.py)."""
from __future__ import annotations

from pathlib import Path
from typing import cast

from workbench.device import fast_layout
from workbench.errors import WorkbenchError
from workbench.policies.bc.config import BCConfig
from workbench.policies.bc.model import BCNet
from workbench.policies.checks import check_arm_and_tasks, check_finite_weights, check_input_size


def load(ck: dict, path: Path) -> BCNet:
    """A BC policy rebuilt from its checkpoint, refusing another arm's or task set's, or one whose weights are not
    finite or do not fit its config."""
    check_input_size(ck, path)
    cfg = BCConfig.from_dict(ck["config"].get("model", {}))
    check_arm_and_tasks(cfg, path)
    check_finite_weights(ck["model"], path)
    try:
        model = BCNet(cfg)
        model.load_state_dict(ck["model"], strict=True)
    except (TypeError, ValueError, RuntimeError, WorkbenchError) as exc:
        raise WorkbenchError(f"{path}: its weights do not fit its own config ({str(exc).splitlines()[0][:120]})") from None
    return cast(BCNet, fast_layout(model)).eval()
