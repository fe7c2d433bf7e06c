"""The workbench's three new tasks (add_sugar, stow_spoon, place_cup): reaching any goal the expert's way, the
environment's release rule for any policy, and scenes that differ from their look-alike paper task."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import workbench.envs  # noqa: F401  (registers the environments)
from workbench.arm import PlanarIK, load_arm
from workbench.scenes.catalogue import load_catalogue
from workbench.tasks import TASKS
from workbench.tasks.release import OPEN, RELEASE_ABOVE

NEW = ("add_sugar", "stow_spoon", "place_cup")
LOOKS_LIKE = {"add_sugar": "stir", "stow_spoon": "stir", "place_cup": "pour"}
CAT = load_catalogue()
IK = PlanarIK(load_arm())


@pytest.mark.parametrize("task", NEW)
def test_an_approach_ends_exactly_at_the_goal_joints(task):
    arm = IK.arm
    rng = np.random.default_rng(5)
    spec = TASKS[task].sample(3, "simple", CAT, IK)
    label = TASKS[task].plan(spec, CAT, IK).goal_joints
    assert label[5] == OPEN                                   # the label: the pose it is let go in, open
    assert TASKS[task].approach(label, IK, spec, CAT).segments[0].name == "approach"   # from above, no detour
    for q in [label, *rng.uniform(arm.lower - 0.5, arm.upper + 0.5, size=(100, 6))]:
        plan = TASKS[task].approach(q, IK, spec, CAT, whole=True)
        assert np.array_equal(plan.goal_joints, arm.clamp(q))
        assert all(arm.within_limits(k) for s in plan.segments for k in s.keyframes)
        assert any(s.release for s in plan.segments)
        carried = [s.keyframes[-1][5] for s in plan.segments[:next(i for i, s in enumerate(plan.segments) if s.goal)]]
        assert all(g < RELEASE_ABOVE for g in carried)        # held shut all the way to the goal


@pytest.mark.parametrize("task", NEW)
def test_the_scene_differs_from_its_look_alike_by_one_thing(task):
    """What the camera sees: the same kind of held object or the same cup, one thing changed (the point of the
    pairing: the reasoning branch has to see it)."""
    a, b = (TASKS[t].sample(11, "simple", CAT, IK) for t in (task, LOOKS_LIKE[task]))
    assert a.held is not None and b.held is not None
    if task == "add_sugar":
        assert (a.held.kind, b.held.kind) == ("sugar", "spoon") and a.objects[0].content == b.objects[0].content == "coffee"
    elif task == "stow_spoon":
        assert a.held.kind == b.held.kind == "spoon" and (a.objects[0].content, b.objects[0].content) == (None, "coffee")
    else:
        assert a.held.kind == b.held.kind == "cup" and (a.objects[0].kind, b.objects[0].kind) == ("saucer", "cup")


def test_the_environment_lets_go_when_any_policy_opens():
    env = gym.make("workbench/AddSugar-v0", resolution=(64, 48))
    try:
        obs, info = env.reset(seed=4)
        world = env.unwrapped.world
        hold = env.unwrapped.arm.normalize(obs["agent_pos"]).astype(np.float32)
        obs, *_ = env.step(hold)
        assert world.held_body is not None                    # shut: still held
        opened = env.unwrapped.arm.normalize(np.r_[obs["agent_pos"][:5], OPEN]).astype(np.float32)
        env.step(opened)
        assert world.held_body is None
        for _ in range(20):                                   # dropped at home, far from the cup: not success
            _, _, terminated, _, info = env.step(opened)
            if terminated:
                break
        assert terminated and info["is_success"] is False and info["outcome"]["released"] == 1.0
    finally:
        env.close()
