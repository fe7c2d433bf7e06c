"""The scripted expert of `collect` as a policy: privileged, it plans on the scene the environment built, as the
demonstrations do."""
from __future__ import annotations

from typing import Any

import numpy as np

from workbench.expert import plan_actions
from workbench.policies.base import ScriptedPolicy
from workbench.policies.registry import PolicySpec
from workbench.tasks import TASKS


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


def make(env, **_: Any) -> ExpertPolicy:
    return ExpertPolicy(env)


POLICY = PolicySpec(name="expert", title="scripted expert",
                    about="the scripted expert of collect (privileged: it reads the scene)", make_ref="workbench.policies.expert:make")
