"""Closed-loop scoring reaches a goal the way the expert did: the labels meet every criterion (the ceiling),
and any other prediction is scored where physics put the TCP."""
from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest

from workbench.analysis.eval.closed_loop import drive_to, label_ceiling
from workbench.analysis.eval.criteria import score
from workbench.analysis.eval.results import load_results, summary_table, write_results
from workbench.arm import PlanarIK, load_arm
from workbench.scenes.catalogue import load_catalogue
from workbench.tasks import PAPER_TASKS, TASKS
from workbench.tasks.base import SceneSpec, tool_pitch

RADII = [4.5, 2.25]
SPLITS = ("train", "valid", "test")


@pytest.fixture(scope="module")
def cl_dataset(train_dataset) -> Path:
    """The shared 4 simple + 3 complex demos per task: every task in both scene types, in every split."""
    return train_dataset


def labels(path: Path, task: str | None = None) -> tuple[list[str], np.ndarray, list[dict]]:
    """Every demo's name, goal joints and ep_meta (one task's only, if given)."""
    with h5py.File(path, "r") as f:
        names = sorted((d for d in f["data"] if task in (None, f["data"][d].attrs["task_name"])),
                       key=lambda d: int(d[5:]))
        goals = np.array([f["data"][d]["goal_joints"][()] for d in names], dtype=float)
        metas = [json.loads(f["data"][d].attrs["ep_meta"]) for d in names]
    return names, goals, metas


def shifted(task: str, q: np.ndarray, deltas, ik: PlanarIK) -> np.ndarray:
    """`q` with its TCP moved by the first of `deltas` that IK reaches, at q's pitch (else the task's), roll, gripper."""
    tcp = ik.arm.fk(q)[:3, 3]
    pitches = [tool_pitch(q), *TASKS[task].descent.pitches]
    for delta in deltas:
        out = ik.solve_near(tcp + np.asarray(delta), pitches, q[4], q[5])
        if out is not None:
            return out
    raise AssertionError("no shifted goal in reach")


@pytest.fixture(scope="module")
def ceilings(cl_dataset) -> dict[str, dict]:
    return {split: label_ceiling(cl_dataset, split, "all", RADII) for split in SPLITS}


def test_labels_in_closed_loop_meet_every_criterion(ceilings):
    rows = [r for res in ceilings.values() for r in res["samples"]]
    assert {(r["task"], r["scene"]) for r in rows} == {(t, s) for t in PAPER_TASKS for s in ("simple", "complex")}
    assert len(rows) == 21
    for res in ceilings.values():
        for agg in [res["overall"], *res["per_task"].values()]:
            for r in ("4.5", "2.25"):
                assert agg["pre_rate"][r]["rate"] == 1.0 and agg["closed_loop"][r]["rate"] == 1.0
                assert agg["fk"][r]["rate"] == 1.0
    assert all(all(r["success"].values()) and all(r["fk"]["success"].values()) for r in rows)
    reached = np.array([r["closed_loop"]["tcp_xyz"] for r in rows])
    fk = np.array([r["fk"]["tcp_xyz"] for r in rows])
    assert np.linalg.norm(reached - fk, axis=1).max() < 0.003


def test_ceiling_is_a_results_file(ceilings, tmp_path):
    res = ceilings["test"]
    assert res["model"]["variant"] == "labels (closed loop)" and res["overall"]["rea_rate"] is None
    assert res["overall"]["n"] == sum(a["n"] for a in res["per_task"].values()) == len(res["samples"])
    path, csv_path = write_results(res, tmp_path)
    assert load_results(path)["samples"] == json.loads(json.dumps(res["samples"]))
    assert "physics" in summary_table(res) and csv_path.read_text().count("\n") == len(res["samples"]) + 1


def test_an_off_prediction_is_scored_where_physics_put_it(cl_dataset):
    arm = load_arm()
    ik = PlanarIK(arm)
    beside = [[0.03, 0, 0], [-0.03, 0, 0], [0, 0.03, 0], [0, -0.03, 0]]
    cases = [("pour", beside, {"4.5": True, "2.25": False}),                       # 3 cm beside the rim centre
             ("take_spoon", [[0, 0, 0.04]], {"4.5": False, "2.25": False})]      # 4 cm above the spoon's top
    for task, deltas, expected in cases:
        names, goals, metas = labels(cl_dataset, task)
        off = np.array([shifted(task, q, deltas, ik) for q in goals])
        reached, _ = drive_to(cl_dataset, names, off)
        want = np.array([arm.fk(q)[:3, 3] for q in off])
        label_fk = np.array([arm.fk(q)[:3, 3] for q in goals])
        assert np.linalg.norm(reached - want, axis=1).max() < 0.003, task
        assert np.linalg.norm(reached - label_fk, axis=1).min() > 0.025, task
        for tcp, m in zip(reached, metas):
            assert score(task, tcp, m["target_xyz"], m["height_ref"], RADII)[1] == expected, task


def test_a_wild_prediction_does_not_raise(cl_dataset):
    arm = load_arm()
    names, goals, _ = labels(cl_dataset)
    names, goals = names[::3], goals[::3]                     # every third demo: each task in both scene types
    rng = np.random.default_rng(3)
    wild = rng.uniform(arm.lower, arm.upper, size=goals.shape)
    wild[:3] = [arm.lower, arm.upper, arm.upper + 1.0]                 # the limits' corners, and beyond them
    wild[3, 1] = np.nan
    reached, outcomes = drive_to(cl_dataset, names, wild)
    assert reached.shape == (len(names), 3) and np.isfinite(reached).all()
    assert len(outcomes) == len(names) and all(isinstance(o["success"], bool) for o in outcomes)


@pytest.mark.parametrize("task", PAPER_TASKS)
def test_an_approach_ends_exactly_at_the_goal_joints(task, cl_dataset):
    arm = load_arm()
    ik = PlanarIK(arm)
    _, goals, metas = labels(cl_dataset, task)
    spec, cat = SceneSpec.from_meta(metas[0]), load_catalogue()
    rng = np.random.default_rng(5)
    for q in [*goals, *rng.uniform(arm.lower - 0.5, arm.upper + 0.5, size=(300, 6))]:
        plan = TASKS[task].approach(q, ik, spec, cat)
        assert plan.segments[-1].goal and np.array_equal(plan.goal_joints, arm.clamp(q))
        assert all(arm.within_limits(k) for s in plan.segments for k in s.keyframes)
        whole = TASKS[task].approach(q, ik, spec, cat, whole=True)      # then the rest of the task, limits kept
        assert np.array_equal(whole.goal_joints, arm.clamp(q))
        assert all(arm.within_limits(k) for s in whole.segments for k in s.keyframes)
    for q in goals:   # a label is reached from above: no detour
        assert TASKS[task].approach(q, ik, spec, cat).segments[0].name == "approach"


def test_the_closed_loop_performs_the_predicted_task_and_judges_the_scenes(cl_dataset):
    """A wrong task inferred is executed (the model's plan), and judged by the scene's task: here a take_spoon plan
    in pour scenes, whose pour judge still reports the water; no grasp is attempted at a spoon that is not there."""
    names, goals, _ = labels(cl_dataset, "pour")
    _, outcomes = drive_to(cl_dataset, names[:2], goals[:2], ["take_spoon", None])
    assert [o["executed"] for o in outcomes] == ["take_spoon", "pour"]
    assert all("poured" in o for o in outcomes) and outcomes[1]["success"] is True
