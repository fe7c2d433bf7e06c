"""Runs a task's scripted expert in the world with position control and records what the camera sees.

Only recorded frames are rendered (rendering is the cost of collection); physics runs at 240 Hz.
"""
from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

from workbench.tasks import get_task
from workbench.tasks.base import Plan, SceneSpec, Segment
from workbench.world import PHYSICS_HZ, World

GRASP_RADIUS = 0.0225   # the paper's tighter radius: a demo is kept only if the expert meets it


@dataclass
class Episode:
    """One recorded demonstration, arrays in time order (frame 0 is the initial state)."""
    frames: dict[str, list[np.ndarray]] = field(default_factory=dict)   # dataset key -> rendered frames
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


def smoothstep(s: float) -> float:
    """Zero velocity at both ends of a segment: position control then neither jerks nor overshoots."""
    return s * s * (3 - 2 * s)


def _along(path: list[np.ndarray], s: float) -> np.ndarray:
    """Point at fraction `s` of a piecewise-linear joint path (equal time per piece)."""
    x = s * (len(path) - 1)
    i = min(int(x), len(path) - 2)
    return path[i] + (x - i) * (path[i + 1] - path[i])


def execute(world: World, start: np.ndarray, plan: Plan,
            before_step: Callable[[np.ndarray], None] | None = None) -> Iterator[tuple[Segment, np.ndarray]]:
    """Drive `plan` from the command `start`, yielding (segment, last command) as each segment ends.

    The one executor of plans: the expert records and grasps around it, closed-loop scoring reads the
    TCP at its goal. `before_step` sees the command in force before every physics step."""
    cmd = np.array(start, dtype=float)
    for seg in plan.segments:
        path = [cmd.copy(), *seg.keyframes]
        n = max(1, round(seg.duration * PHYSICS_HZ))
        for i in range(1, n + 1):
            if before_step is not None:
                before_step(cmd)
            cmd = _along(path, smoothstep(i / n))
            world.command(cmd)
            world.step()
        yield seg, cmd


def run_expert(world: World, spec: SceneSpec, plan: Plan, record_hz: float, render: bool = True) -> Episode:
    """Execute `plan` from `spec`'s home pose; keep the episode only if the goal meets the criterion."""
    ep = Episode()
    every = max(1, round(PHYSICS_HZ / record_hz))
    step = 0
    cmd = np.array(spec.home, dtype=float)

    def record(cmd: np.ndarray) -> None:
        if render:
            for key, frame in world.render().items():
                ep.frames.setdefault(key, []).append(frame)
        pos, quat = world.tcp_pose()
        ep.joint_pos.append(world.joint_positions())
        ep.tcp_pos.append(np.array(pos))
        ep.tcp_quat.append(np.array(quat))
        ep.actions.append(world.arm_spec.normalize(cmd))
        ep.states.append(world.state())

    def tick(cmd: np.ndarray) -> None:
        nonlocal step
        if step % every == 0:
            record(cmd)
        step += 1

    for seg, cmd in execute(world, cmd, plan, tick):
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
    record(cmd)
    if ep.goal_joints is None:
        ep.failure = "plan has no goal segment"
    elif not get_task(spec.task).success(ep.goal_tcp, np.array(spec.target_xyz), spec.height_ref, GRASP_RADIUS):
        ep.failure = f"goal missed by {ep.goal_error:.4f} m"
    else:
        ep.kept = True
    return ep
