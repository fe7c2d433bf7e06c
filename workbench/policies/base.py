"""The protocol every policy follows in the environments, and the scripted base the planned ones share.

A policy has `reset()` (a new episode has begun) and `act(obs) -> action` (six normalised joint targets). A user's
own policy is any object with the two methods, made by a factory named `module:function` (policies/user.py).
"""
from __future__ import annotations

from typing import Any, Protocol

import numpy as np


class Policy(Protocol):
    def reset(self) -> None: ...

    def act(self, obs: dict[str, Any]) -> np.ndarray: ...


class ScriptedPolicy:
    """Sends a list of actions one a step, then holds the last: what the expert and the MSRnet pipeline become
    once they have planned."""

    def __init__(self) -> None:
        self.actions = np.zeros((0, 6), dtype=np.float32)
        self.i = 0

    def follow(self, actions: np.ndarray) -> None:
        self.actions, self.i = np.asarray(actions, dtype=np.float32), 0

    def next_action(self) -> np.ndarray:
        a = self.actions[min(self.i, len(self.actions) - 1)]
        self.i += 1
        return a
