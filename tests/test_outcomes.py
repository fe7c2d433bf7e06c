"""Each task's physical outcome: the experts do their tasks (the water lands in the cup, the spoon comes up, the
coffee is stirred), and outcomes that did not happen are not success: a pour over the table, a spoon left lying,
a stir beside the cup. Collected demos carry their outcome, and `info` counts them."""
from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import run_cli

from workbench.arm import PlanarIK, load_arm
from workbench.expert import perform, run_expert
from workbench.scenes.catalogue import load_catalogue
from workbench.tasks import TASKS
from workbench.tasks.outcome import Outcome, tilt_deg
from workbench.tasks.take_spoon import OPEN
from workbench.world import World

CAT = load_catalogue()
IK = PlanarIK(load_arm())
SEEDS = range(6)


@pytest.fixture(scope="module")
def world():
    w = World(CAT, (64, 48))
    yield w
    w.close()


def scene(task: str, seed: int):
    spec = TASKS[task].sample(seed, "complex" if seed % 2 else "simple", CAT, IK)
    return spec, TASKS[task].plan(spec, CAT, IK)


def whole(world: World, spec, goal: np.ndarray) -> Outcome:
    """The task performed from home onto `goal` and on to its end, as closed-loop scoring does."""
    plan = TASKS[spec.task].approach(goal, IK, spec, CAT, whole=True)
    outcome = perform(world, spec, np.asarray(spec.home), plan)[1]
    assert outcome is not None
    return outcome


@pytest.mark.parametrize("task", TASKS)
def test_the_expert_does_its_task(world, task):
    for seed in SEEDS:
        spec, plan = scene(task, seed)
        world.build(spec)
        ep = run_expert(world, spec, plan, record_hz=10, render=False)
        assert ep.kept and ep.outcome is not None and ep.outcome.success, (seed, ep.outcome)
        f = ep.outcome.figures
        if task == "pour":
            assert f["poured"] >= CAT.outcomes.pour_share and f["particles"] >= 8
            assert abs(f["poured"] + f["spilt"] + f["held"] - 1) < 1e-6
        elif task == "take_spoon":
            assert f["lift"] >= CAT.outcomes.lift and f["held_s"] >= CAT.outcomes.hold_s
        elif task == "stir":
            assert f["inside"] >= CAT.outcomes.stir_share and f["cup_shift"] < CAT.outcomes.max_shift
        elif task == "add_sugar":
            assert f["released"] == 1.0 and 0 < f["height_in_cup"] < 0.03      # down at the cup's bottom
        elif task == "stow_spoon":
            assert f["released"] == 1.0 and 0 < f["tip_height_in_cup"] < 0.03
        elif task == "place_cup":
            assert f["off_centre"] < 0.01 and f["cup_tilt_deg"] < 2 and abs(f["above_saucer"]) < 0.003


def test_the_labels_done_in_closed_loop_succeed(world):
    """A label driven the closed-loop way (approach, then the task's finish) does the task, as the expert does."""
    for task in TASKS:
        spec, plan = scene(task, 2)
        assert whole(world, spec, plan.goal_joints).success, task


def test_a_pour_over_the_table_is_not_success(world):
    spec, plan = scene("pour", 0)
    goal = plan.goal_joints.copy()
    goal[0] += 0.6                                  # the pan swung away: the cup is tilted over the table
    out = whole(world, spec, goal)
    assert out.success is False and out.figures["poured"] < 0.2 and out.figures["spilt"] > 0.5


def test_a_spoon_left_on_the_table_is_not_success(world):
    spec, plan = scene("take_spoon", 1)
    goal = plan.goal_joints.copy()
    goal[5] = OPEN                                  # the jaws never close: the arm rises without the spoon
    out = whole(world, spec, goal)
    assert out.success is False and out.figures["held_s"] == 0.0 and out.figures["lift"] == 0.0


def test_a_stir_beside_the_cup_is_not_success(world):
    spec, plan = scene("stir", 0)
    goal = plan.goal_joints.copy()
    goal[0] += 0.5                                  # the spoon goes down beside the cup
    out = whole(world, spec, goal)
    assert out.success is False and out.figures["inside"] < 0.5


@pytest.mark.parametrize("task,joint,by", [("add_sugar", 0, 0.45), ("stow_spoon", 0, 0.45), ("place_cup", 0, 0.35)])
def test_a_thing_set_down_in_the_wrong_place_is_not_success(world, task, joint, by):
    """The cube dropped beside the cup, the spoon let go of beside it, the cup set down off the saucer."""
    spec, plan = scene(task, 0)
    goal = plan.goal_joints.copy()
    goal[joint] += by
    out = whole(world, spec, goal)
    assert out.success is False and out.figures["released"] == 1.0, out


@pytest.mark.parametrize("task", ["add_sugar", "stow_spoon", "place_cup"])
def test_a_gripper_that_never_opens_keeps_what_it_holds(world, task):
    """The release rule holds for a predicted goal as in the environment: no opening, no release, no success."""
    spec, plan = scene(task, 1)
    goal = plan.goal_joints.copy()
    goal[5] = 0.0                                   # the label's gripper is open; this one stays shut
    out = whole(world, spec, goal)
    assert out.success is False and out.figures["released"] == 0.0 and world.held_body is not None


def test_a_pour_without_water_is_not_judged():
    cat = replace(CAT, particles=replace(CAT.particles, mode="none"))
    w = World(cat, (64, 48))
    try:
        spec, plan = scene("pour", 0)
        w.build(spec)
        ep = run_expert(w, spec, plan, record_hz=10, render=False)
        assert ep.kept and ep.outcome == Outcome(None, {}) and not w.particles
    finally:
        w.close()


def test_outcome_records_round_trip():
    o = Outcome(True, {"poured": 0.97, "spilt": 0.03})
    assert Outcome.from_meta(json.loads(json.dumps(o.meta()))) == o


def test_collected_demos_carry_their_outcome_and_info_counts_them(tmp_path: Path):
    out = tmp_path / "o.hdf5"
    run_cli("collect", "--simple", "2", "--complex", "0", "--seed", "31", "--workers", "1", "--out", str(out),
            "--resolution", "64x48", "--quiet", check=True)
    with h5py.File(out, "r") as f:
        metas = [json.loads(f["data"][d].attrs["ep_meta"]) for d in f["data"]]
    assert all(m["outcome"]["success"] is True for m in metas)
    assert {m["task"] for m in metas if "poured" in m["outcome"]} == {"pour"}
    info = run_cli("info", str(out), "--json", check=True)
    got = json.loads(info.stdout)["expert_outcomes"]
    assert got["pour/simple"] == {"success": 2, "judged": 2, "demos": 2}
    text = run_cli("info", str(out), check=True).stdout
    assert "expert physical success: pour/simple 2/2 (100.0%)" in text
    dry = tmp_path / "dry.hdf5"
    run_cli("collect", "--simple", "1", "--complex", "0", "--tasks", "pour", "--water", "none", "--workers", "1",
            "--out", str(dry), "--resolution", "64x48", "--quiet", check=True)
    assert "not recorded" in run_cli("info", str(dry), check=True).stdout


def test_the_proxy_report_counts_agreement_and_finds_the_radius_physics_agrees_with():
    from workbench.analysis.eval.proxy import agreement, proxy_report

    a = agreement([True, True, True, False], [True, False, True, False])
    assert (a["both"], a["criterion_only"], a["physics_only"], a["neither"]) == (2, 1, 0, 1)
    assert a["agreement"] == 0.75 and abs(a["kappa"] - 0.5) < 1e-9
    target, rim = [0.2, 0.0, 0.08], 0.08
    dists = [0.005, 0.01, 0.02, 0.027, 0.035, 0.04, 0.06, 0.08]         # physics pours in within 3 cm, say
    samples = [{"task": "pour", "target_xyz": target, "height_ref": rim, "pred_tcp_xyz": [0.2 + d, 0.0, 0.15],
                "closed_loop": {"outcome": {"success": d < 0.03}}} for d in dists]
    rep = proxy_report({"dataset": "x", "samples": samples})["per_task"]["pour"]
    assert rep["best"]["kappa"] == 1.0 and rep["best_radius_cm"] == 2.75      # the smallest radius that agrees
    paper = rep["paper"]["4.5"]
    assert (paper["both"], paper["criterion_only"], paper["neither"]) == (4, 2, 2) and abs(paper["kappa"] - 0.5) < 1e-9
    below = [s | {"pred_tcp_xyz": [0.2, 0.0, 0.05]} for s in samples]     # under the rim: the criterion says no
    assert proxy_report({"dataset": "x", "samples": below})["per_task"]["pour"]["paper"]["4.5"]["both"] == 0


def test_rigid_body_water_judges_the_pours_as_multibody_water_did(world, monkeypatch):
    """The particles as plain rigid bodies (water.MAXIMAL_COORDINATES, the cheaper contacts) leave the expert's
    outcomes as the one-link multibodies gave them: every success flag the same, each share poured within 0.05."""
    from workbench import water

    shares = {}
    for maximal in (False, True):
        monkeypatch.setattr(water, "MAXIMAL_COORDINATES", maximal)
        for seed in SEEDS[:4]:
            spec, plan = scene("pour", seed)
            world.build(spec)
            ep = run_expert(world, spec, plan, record_hz=10, render=False)
            assert ep.outcome is not None
            shares[maximal, seed] = (ep.outcome.success, ep.outcome.figures["poured"])
    for seed in SEEDS[:4]:
        (ok_before, before), (ok_after, after) = shares[False, seed], shares[True, seed]
        assert ok_before == ok_after and abs(before - after) <= 0.05, (seed, shares[False, seed], shares[True, seed])


def test_a_judges_cached_frame_and_tilt_read_what_the_full_reads_do(world):
    """The stir judge reads the cup's and spoon's frames at every other physics step through LinkFrame (the
    inertial offset read once) and tilt_deg without the rotation matrix: the numbers must be the full reads' own,
    bit for bit, on bodies that move and tip."""
    import math

    from workbench.bullet import LinkFrame, link_frame, p

    spec, _ = scene("stir", 1)
    world.build(spec)
    bc, seen = world.bc, 0
    for body in world.bodies:
        frame = LinkFrame(bc, body)
        for k in range(3):
            orn = bc.getQuaternionFromEuler((0.3 * k, -0.2 * k, 0.1))
            bc.resetBasePositionAndOrientation(body, (0.1 * k, 0.2, 0.05 + 0.01 * k), orn)
            bc.stepSimulation()
            assert frame() == link_frame(bc, body)
            _, q = frame()
            z = np.array(p.getMatrixFromQuaternion(q)).reshape(3, 3)[:, 2]
            assert tilt_deg(q) == math.degrees(math.acos(float(np.clip(z[2], -1.0, 1.0))))
            seen += 1
    assert seen >= 6 and tilt_deg(bc.getQuaternionFromEuler((0.5, 0, 0))) == pytest.approx(math.degrees(0.5))
