"""Loading a policy's model from a checkpoint, the one way: the checkpoint names its policy (config["model"]
["policy"]; MSRnet's, which predate the key, name none), whose spec rebuilds and checks the model."""
from __future__ import annotations

from pathlib import Path
from typing import Any

from workbench.errors import WorkbenchError
from workbench.policies.registry import POLICIES, PolicySpec


def policy_of(ck: dict) -> PolicySpec:
    return POLICIES.owner(ck["config"].get("model", {}))


def load_policy_model(ck: dict, path: Path, goal: bool | None = None, policy: str | None = None) -> Any:
    """The model of checkpoint `ck`; `goal=True` refuses a policy that predicts no goal (what `evaluate` scores),
    `policy` one of another policy (what `rollout --policy NAME` was told)."""
    spec = policy_of(ck)
    variant = ck["config"].get("model", {}).get("variant")
    if goal and not spec.goal:
        raise WorkbenchError(f"{path}: a {spec.title} ({variant}) predicts no goal to score; roll it out: "
                             f"workbench rollout --policy {spec.name} --checkpoint {path}")
    if policy is not None and spec.name != policy:
        raise WorkbenchError(f"{path}: a {spec.title} checkpoint ({variant}), not a {POLICIES.get(policy).title}; roll it out with "
                             f"--policy {spec.name}")
    return spec.load(ck, path)
