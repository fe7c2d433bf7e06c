"""The policies the workbench brings to its environments, and the protocol any other one follows.

A policy has `reset()` (a new episode has begun) and `act(obs) -> action` (six normalised joint targets). The
expert is privileged: it reads the scene from the environment, as the scripted demonstrations do. A replay
sends a recorded demo's actions, open loop. A user's own policy is any object with the two methods, made by a
factory named `module:function` (`workbench rollout --policy mypkg.pol:make`).
"""
from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from workbench.expert import plan_actions
from workbench.tasks import TASKS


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


class ExpertPolicy(ScriptedPolicy):
    """The scripted expert of `collect`, planned on the scene the environment built (privileged)."""

    def __init__(self, env) -> None:
        super().__init__()
        self.env = env.unwrapped

    def reset(self) -> None:
        e = self.env
        plan = TASKS[e.task_name].plan(e.scene_spec, e.cat, e.ik)
        home = np.asarray(e.scene_spec.home, dtype=float)
        self.follow(plan_actions(home, plan, e.control_hz, e.arm) if plan is not None
                    else e.arm.normalize(home)[None].astype(np.float32))

    def act(self, obs: dict[str, Any]) -> np.ndarray:
        return self.next_action()


class ReplayPolicy(ScriptedPolicy):
    """A recorded demo's actions (frame 0, the home pose, is the state the episode starts in), open loop."""

    def __init__(self, actions: np.ndarray) -> None:
        super().__init__()
        self.recorded = np.asarray(actions, dtype=np.float32)

    def reset(self) -> None:
        self.follow(self.recorded[1:] if len(self.recorded) > 1 else self.recorded)

    def act(self, obs: dict[str, Any]) -> np.ndarray:
        return self.next_action()
