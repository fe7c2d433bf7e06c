"""A recorded demo's actions as a policy, open loop: `rollout --policy replay --dataset FILE` plays each demo's scene
and sends its actions."""
from __future__ import annotations

from typing import Any

import numpy as np

from workbench.errors import WorkbenchError
from workbench.policies.base import ScriptedPolicy
from workbench.policies.registry import PolicySpec


class ReplayPolicy(ScriptedPolicy):
    """A recorded demo's actions (frame 0, the home pose, is the state the episode starts in), open loop."""

    def __init__(self, actions: np.ndarray) -> None:
        super().__init__()
        self.recorded = np.asarray(actions, dtype=np.float32)

    def reset(self) -> None:
        self.follow(self.recorded[1:] if len(self.recorded) > 1 else self.recorded)

    def act(self, obs: dict[str, Any]) -> np.ndarray:
        return self.next_action()


def make(env, actions: np.ndarray | None = None, **_: Any) -> ReplayPolicy:
    if actions is None:
        raise WorkbenchError("--policy replay needs --dataset")
    return ReplayPolicy(actions)


POLICY = PolicySpec(name="replay", title="replay", about="a dataset's recorded actions, open loop",
                    make_ref="workbench.policies.replay:make", needs="dataset")
