"""Each scripted expert reaches its goal (within 1 cm, and the paper's 2.25 cm criterion) over 20+ seeds."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from workbench.analysis.eval.criteria import success
from workbench.arm import PlanarIK, load_arm
from workbench.expert import run_expert
from workbench.scenes.catalogue import load_catalogue
from workbench.tasks import TASKS
from workbench.world import World

CAT = load_catalogue()
IK = PlanarIK(load_arm())
SEEDS = range(24)


@pytest.fixture(scope="module")
def world():
    """Without the pour's particles (`collect --water none`): where the arm ends is this file's question, what
    the water did is test_outcomes' (each expert's task done, water and all)."""
    w = World(replace(CAT, particles=replace(CAT.particles, mode="none")), (64, 48))
    yield w
    w.close()


@pytest.mark.parametrize("task", TASKS)
def test_expert_reaches_goal(world, task):
    errors, kept = [], 0
    for seed in SEEDS:
        spec = TASKS[task].sample(seed, "complex" if seed % 2 else "simple", CAT, IK)
        plan = TASKS[task].plan(spec, CAT, IK)
        assert plan is not None, f"seed {seed}: sampler accepted a scene the expert cannot plan"
        world.build(spec)
        ep = run_expert(world, spec, plan, record_hz=10, render=False)
        goal_fk = IK.arm.fk(plan.goal_joints)[:3, 3]
        errors.append(np.linalg.norm(ep.goal_tcp - goal_fk))
        # the label's own TCP meets the criterion at the tight radius
        assert success(task, goal_fk, np.array(spec.target_xyz), spec.height_ref, 0.0225)
        kept += ep.kept
        assert len(ep) >= 15 and np.allclose(IK.arm.denormalize(ep.actions[0]), spec.home)
    assert max(errors) < 0.01, f"{task}: worst goal error {max(errors):.4f} m"
    assert kept >= 0.9 * len(SEEDS)


def test_take_spoon_lifts_the_spoon(world):
    task = TASKS["take_spoon"]
    spec = task.sample(3, "simple", CAT, IK)
    world.build(spec)
    ep = run_expert(world, spec, task.plan(spec, CAT, IK), record_hz=10, render=False)
    assert ep.kept
    spoon_z = ep.states[-1][6 + 2]          # first object after the six joints: the spoon
    assert spoon_z > spec.objects[0].xyz[2] + 0.04


def test_held_objects_follow_the_gripper(world):
    for name in ("pour", "stir"):
        task = TASKS[name]
        spec = task.sample(5, "simple", CAT, IK)
        world.build(spec)
        ep = run_expert(world, spec, task.plan(spec, CAT, IK), record_hz=10, render=False)
        held_start, held_end = ep.states[0][-7:-4], ep.states[-1][-7:-4]
        tcp_move = np.linalg.norm(ep.tcp_pos[-1] - ep.tcp_pos[0])
        assert np.linalg.norm(held_end - held_start) > 0.5 * tcp_move > 0.02
