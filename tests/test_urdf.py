"""Every URDF is valid (yourdfpy, PyBullet), matches its generator, and the arm's FK agrees three ways."""
from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest
import yourdfpy

from tests.helpers import pybullet_tcp
from workbench.arm import JOINT_NAMES, PlanarIK, load_arm, tcp_positions
from workbench.scenes.catalogue import load_catalogue
from workbench.urdf import urdf_dir, urdf_path
from workbench.urdf.build import all_urdfs

URDFS = sorted(path.name for path in urdf_dir().glob("*.urdf"))
DESIGN_LIMITS = {"shoulder_pan": 1.92, "shoulder_lift": 1.745, "elbow_flex": 1.69, "wrist_flex": 1.658,
                 "wrist_roll": 2.79}


def test_shipped_urdfs_match_the_generator():
    expected = all_urdfs(load_catalogue())
    assert sorted(expected) == URDFS
    for name, text in expected.items():
        assert (urdf_dir() / name).read_text() == text, f"{name} is stale: run python -m workbench.urdf.build"


@pytest.mark.parametrize("name", URDFS)
def test_urdf_valid_in_yourdfpy_and_pybullet(name):
    robot = yourdfpy.URDF.load(str(urdf_path(name)), load_meshes=False, build_collision_scene_graph=False)
    assert robot.validate(), f"{name}: yourdfpy validate() failed"
    for link in robot.robot.links:
        assert link.inertial is not None and link.inertial.mass > 0, f"{name}:{link.name} has no inertial"
    for joint in robot.robot.joints:
        if joint.type != "fixed":
            assert joint.axis is not None, f"{name}:{joint.name} has no explicit axis"
    cid = p.connect(p.DIRECT)
    try:
        assert p.loadURDF(str(urdf_path(name)), physicsClientId=cid) >= 0
    finally:
        p.disconnect(cid)


def test_arm_joints_as_design():
    arm = load_arm()
    assert arm.names == JOINT_NAMES
    for j in arm.joints[:5]:
        assert j.lower == -DESIGN_LIMITS[j.name] and j.upper == DESIGN_LIMITS[j.name]
    assert arm.joints[5].lower == pytest.approx(-0.175) and arm.joints[5].upper == pytest.approx(1.745)
    axes = [j.axis for j in arm.joints[:5]]
    assert axes == [(0, 0, 1), (0, 1, 0), (0, 1, 0), (0, 1, 0), (1, 0, 0)]
    tcp = next(j for j in arm.tcp_chain if j.child == "tcp")
    assert tcp.kind == "fixed" and tcp.xyz == (0.098, 0, 0)


def test_fk_agrees_pytorch_kinematics_yourdfpy_pybullet():
    arm = load_arm()
    rng = np.random.default_rng(0)
    qs = rng.uniform(arm.lower, arm.upper, size=(64, 6))
    pk_xyz = tcp_positions(qs).numpy()
    robot = yourdfpy.URDF.load(str(arm.urdf), load_meshes=False, build_collision_scene_graph=False)
    ydf = []
    for q in qs:
        robot.update_cfg(dict(zip(JOINT_NAMES, q)))
        ydf.append(robot.get_transform("tcp", "base")[:3, 3])
    ydf = np.array(ydf)
    pb = pybullet_tcp(qs)
    own = np.array([arm.fk(q)[:3, 3] for q in qs])
    assert np.abs(pk_xyz - ydf).max() < 1e-5
    assert np.abs(pk_xyz - pb).max() < 1e-5
    assert np.abs(own - pk_xyz).max() < 1e-5
    assert np.ptp(pk_xyz, axis=0).min() > 0.1      # the configurations really spread the TCP about


def test_reach_at_table_height_as_design():
    ik = PlanarIK(load_arm())
    reach = max(r for r in np.arange(0.2, 0.6, 0.005) if ik.solve_near((r, 0, 0.0), np.linspace(-1.5, 1.5, 121)) is not None)
    assert 0.38 <= reach <= 0.48


def test_ik_solutions_are_exact_and_within_limits():
    arm = load_arm()
    ik = PlanarIK(arm)
    rng = np.random.default_rng(1)
    solved = 0
    for _ in range(200):
        xyz = (rng.uniform(0.12, 0.35), rng.uniform(-0.2, 0.2), rng.uniform(0.0, 0.25))
        pitch = rng.uniform(-0.3, math.pi / 2)
        q = ik.solve(xyz, pitch, roll=rng.uniform(-2, 2))
        if q is None:
            continue
        solved += 1
        assert arm.within_limits(q)
        t = arm.fk(q)
        assert np.linalg.norm(t[:3, 3] - xyz) < 1e-9
        assert math.isclose(math.atan2(-t[2, 0], math.hypot(t[0, 0], t[1, 0])), pitch, abs_tol=1e-9)
    assert solved > 80
