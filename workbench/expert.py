"""Runs a task's scripted expert in the world with position control and records what the camera sees.

Only recorded frames are rendered (rendering is the cost of collection); physics runs at 240 Hz.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from analysis.criteria import success
from workbench.tasks.base import Plan, SceneSpec
from workbench.world import PHYSICS_HZ, World

GRASP_RADIUS = 0.0225   # the paper's tighter radius: a demo is kept only if the expert meets it


@dataclass
class Episode:
    """One recorded demonstration, arrays in time order (frame 0 is the initial state)."""
    images: list[np.ndarray] = field(default_factory=list)
    depths: list[np.ndarray] = field(default_factory=list)
    joint_pos: list[np.ndarray] = field(default_factory=list)
    tcp_pos: list[np.ndarray] = field(default_factory=list)
    tcp_quat: list[np.ndarray] = field(default_factory=list)
    actions: list[np.ndarray] = field(default_factory=list)   # commanded joints, normalised to [-1, 1]
    states: list[np.ndarray] = field(default_factory=list)
    goal_joints: np.ndarray | None = None
    goal_tcp: np.ndarray | None = None        # where physics put the TCP at the goal
    goal_error: float = float("inf")          # |reached TCP - commanded goal TCP|, metres
    kept: bool = False
    failure: str | None = None

    def __len__(self) -> int:
        return len(self.actions)


def _smooth(s: float) -> float:
    return s * s * (3 - 2 * s)


def _along(path: list[np.ndarray], s: float) -> np.ndarray:
    """Point at fraction `s` of a piecewise-linear joint path (equal time per piece)."""
    x = s * (len(path) - 1)
    i = min(int(x), len(path) - 2)
    return path[i] + (x - i) * (path[i + 1] - path[i])


def run_expert(world: World, spec: SceneSpec, plan: Plan, record_hz: float, render: bool = True) -> Episode:
    """Execute `plan` from `spec`'s home pose; keep the episode only if the goal meets the criterion."""
    ep = Episode()
    every = max(1, round(PHYSICS_HZ / record_hz))
    step = 0
    cmd = np.array(spec.home, dtype=float)

    def record() -> None:
        if render:
            rgb, depth = world.render()
            ep.images.append(rgb)
            if depth is not None:
                ep.depths.append(depth)
        pos, quat = world.tcp_pose()
        ep.joint_pos.append(world.joint_positions())
        ep.tcp_pos.append(np.array(pos))
        ep.tcp_quat.append(np.array(quat))
        ep.actions.append(world.arm_spec.normalize(cmd))
        ep.states.append(world.state())

    for seg in plan.segments:
        path = [cmd.copy(), *seg.keyframes]
        n = max(1, round(seg.duration * PHYSICS_HZ))
        for i in range(1, n + 1):
            if step % every == 0:
                record()
            cmd = _along(path, _smooth(i / n))
            world.command(cmd)
            world.step()
            step += 1
        if seg.grasp is not None:
            body = world.bodies[[o.role for o in spec.objects].index(seg.grasp)]
            if not world.jaws_touch(body):
                ep.failure = f"jaws missed the {seg.grasp}"
                return ep
            world.attach(body)
        if seg.goal:
            ep.goal_joints = seg.keyframes[-1].astype(np.float32)
            ep.goal_tcp = np.array(world.tcp_pose()[0])
            commanded = world.arm_spec.fk(seg.keyframes[-1])[:3, 3]
            ep.goal_error = float(np.linalg.norm(ep.goal_tcp - commanded))
    record()
    if ep.goal_joints is None:
        ep.failure = "plan has no goal segment"
    elif not success(spec.task, ep.goal_tcp, np.array(spec.target_xyz), spec.height_ref, GRASP_RADIUS):
        ep.failure = f"goal missed by {ep.goal_error:.4f} m"
    else:
        ep.kept = True
    return ep
