"""A user's own policy for `workbench rollout --policy module:factory`: the factory's object, with reset() and
act(obs)."""
from __future__ import annotations

import importlib
import inspect
from typing import Any

from workbench.errors import WorkbenchError
from workbench.policies.registry import POLICIES


def user_policy(spec: str, env) -> Any:
    """`module:factory` -> the factory's policy (called with the environment if it takes an argument)."""
    module, _, name = spec.partition(":")
    if not module or not name:
        raise WorkbenchError(f"--policy {spec!r}: one of {', '.join(POLICIES)}, or module:factory")
    try:
        factory = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as exc:
        raise WorkbenchError(f"--policy {spec}: cannot load it ({type(exc).__name__}: {exc})") from None
    try:
        takes_env = bool(inspect.signature(factory).parameters)
    except (TypeError, ValueError):
        takes_env = False
    policy = factory(env) if takes_env else factory()
    if not (callable(getattr(policy, "reset", None)) and callable(getattr(policy, "act", None))):
        raise WorkbenchError(f"--policy {spec}: the factory's object needs reset() and act(obs) methods")
    return policy
