"""Policies, one folder (or module) each, found by name (registry.py): the expert and replay, MSRnet and its
baselines (a goal policy: policies/goal), behaviour cloning (bc), and any installed package's (entry points
`workbench.policies`). `train --variant`, `evaluate` and `rollout --policy` read their choices from `POLICIES`."""
from __future__ import annotations

from pathlib import Path
from typing import Any

from workbench.errors import WorkbenchError
from workbench.policies.registry import POLICIES, PolicySpec, register_policy


def make_policy(name: str, env, checkpoint: Path | None = None, actions: Any = None, device: str = "cpu",
                precision: str | None = None) -> Any:
    """Rollout's policy `name` (a registered one, else a user's module:factory) for environment `env`."""
    if name not in POLICIES:
        from workbench.policies.user import user_policy

        return user_policy(name, env)
    spec = POLICIES.get(name)
    if spec.needs == "checkpoint" and checkpoint is None:
        raise WorkbenchError(f"--policy {name} needs --checkpoint")
    return spec.make(env, checkpoint=checkpoint, actions=actions, device=device, precision=precision, policy=name)


__all__ = ["POLICIES", "PolicySpec", "make_policy", "register_policy"]
