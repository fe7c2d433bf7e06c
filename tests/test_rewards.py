"""The environments' reward modes: along the expert's episodes the dense return beats holding still and random
actions on every task, on the same scenes; normalized_dense stays in [0, 1]; info says the stage reached."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import workbench.envs  # noqa: F401
from workbench.envs.coffee import env_ids
from workbench.envs.rewards import MAX_DENSE, STAGES
from workbench.policies.expert import ExpertPolicy

RES = (64, 48)
TASK_ENVS = [e for e, t in env_ids().items() if t is not None]


def returns(env, seed: int, how: str) -> tuple[float, list[float], str]:
    obs, info = env.reset(seed=seed)
    expert = ExpertPolicy(env)
    expert.reset()
    rng = np.random.default_rng(seed)
    home = env.unwrapped.arm.normalize(np.asarray(env.unwrapped.scene_spec.home))
    rewards = []
    while True:
        a = expert.act(obs) if how == "expert" else home if how == "still" else rng.uniform(-1, 1, 6)
        obs, r, terminated, truncated, info = env.step(a)
        rewards.append(float(r))
        if terminated or truncated:
            return sum(rewards), rewards, info["stage"]


@pytest.mark.slow
@pytest.mark.parametrize("env_id", TASK_ENVS)
def test_the_experts_dense_return_beats_holding_still_and_random_actions(env_id: str):
    env = gym.make(env_id, resolution=RES, reward_mode="dense")
    expert, _, stage = returns(env, 0, "expert")              # the same scene (seed 0) for all three
    still, _, _ = returns(env, 0, "still")
    rand, _, _ = returns(env, 0, "random")
    assert expert > max(still, rand), (expert, still, rand)
    assert expert == pytest.approx(MAX_DENSE) and stage == "done" and still == pytest.approx(0.0, abs=1e-6)
    env.close()


def test_normalized_dense_is_in_0_1_and_sparse_pays_on_success():
    env = gym.make("workbench/TakeSpoon-v0", resolution=RES, reward_mode="normalized_dense")
    total, rewards, stage = returns(env, 2, "expert")
    assert all(0.0 <= r <= 1.0 for r in rewards) and total == pytest.approx(1.0) and stage == STAGES[-1]
    _, rewards, stage = returns(env, 2, "random")
    assert all(0.0 <= r <= 1.0 for r in rewards) and sum(rewards) < 1.0 and stage in STAGES
    sparse = gym.make("workbench/TakeSpoon-v0", resolution=RES)
    total, rewards, _ = returns(sparse, 2, "expert")
    assert total == 1.0 and rewards[-1] == 1.0
    env.close()
    sparse.close()
