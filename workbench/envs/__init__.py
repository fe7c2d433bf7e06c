"""The workbench's scenes as Gymnasium environments: importing this module registers them.

`workbench/Pour-v0`, `workbench/TakeSpoon-v0`, `workbench/Stir-v0`, ... (one a registered task, a plugin's too) and
`workbench/CoffeeMaker-v0` (the task drawn from the seed at reset, from the paper's three unless `tasks=` says
otherwise, and not told to the policy: the paper's setting). Any policy that maps
`{"pixels": {camera: HxWx3}, "agent_pos": (6,)}` to six normalised joint targets can be scored in them, the
episode judged by the task's physical outcome (`info["is_success"]`).
"""
from __future__ import annotations

import gymnasium as gym

from workbench.envs.coffee import MAX_EPISODE_STEPS, CoffeeMakerEnv, env_ids

for _id, _task in env_ids().items():
    if _id not in gym.registry:
        gym.register(id=_id, entry_point="workbench.envs.coffee:CoffeeMakerEnv", kwargs={"task": _task},
                     max_episode_steps=MAX_EPISODE_STEPS)

__all__ = ["CoffeeMakerEnv", "MAX_EPISODE_STEPS", "env_ids"]
