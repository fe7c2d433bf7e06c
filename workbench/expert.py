"""Runs a task's scripted expert in the world with position control and records what the camera sees.

Only recorded frames are rendered (rendering is the cost of collection); physics runs at 240 Hz.
"""
from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

from workbench.constants import PHYSICS_HZ
from workbench.tasks import get_task
from workbench.tasks.base import Plan, SceneSpec, Segment
from workbench.tasks.outcome import Judge, Outcome
from workbench.world import World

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
    outcome: Outcome | None = None            # the task's physical result (tasks/outcome.py), once run to the end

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
            before_step: Callable[[np.ndarray], None] | None = None,
            judge: Judge | None = None) -> Iterator[tuple[Segment, np.ndarray]]:
    """Drive `plan` from the command `start`, yielding (segment, last command) as each segment ends.

    The one executor of plans: the expert records and grasps around it, closed-loop scoring reads the
    TCP at its goal. `before_step` sees the command in force before every physics step; `judge` sees
    every step after it."""
    cmd = np.array(start, dtype=float)
    for seg, last, nxt in commands(start, plan):
        if before_step is not None:
            before_step(cmd)
        cmd = nxt
        world.command(cmd)
        world.step()
        if judge is not None:
            judge.step()
        if last:
            yield seg, cmd


def commands(start: np.ndarray, plan: Plan) -> Iterator[tuple[Segment, bool, np.ndarray]]:
    """The command of every physics step of `plan` from `start`: (segment, whether it is the segment's last, joints)."""
    cmd = np.array(start, dtype=float)
    for seg in plan.segments:
        path = [cmd.copy(), *seg.keyframes]
        n = max(1, round(seg.duration * PHYSICS_HZ))
        for i in range(1, n + 1):
            cmd = _along(path, smoothstep(i / n))
            yield seg, i == n, cmd


def plan_actions(start: np.ndarray, plan: Plan, hz: float, arm) -> np.ndarray:
    """`plan` as the actions a policy sends at `hz` (normalised joint targets, one a control step): the command in
    force at the end of each control period, the plan's last command at the end."""
    every = max(1, round(PHYSICS_HZ / hz))
    cmds = [c for _, _, c in commands(start, plan)]
    picked = cmds[every - 1::every]
    if not picked or not np.array_equal(picked[-1], cmds[-1]):
        picked.append(cmds[-1])
    return np.array([arm.normalize(c) for c in picked], dtype=np.float32)


def releases(spec: SceneSpec, cmd: np.ndarray) -> bool:
    """The environment's release rule, for plans too: a held object is let go once the gripper command has opened
    past the task's `release_above` (a predicted goal whose gripper stays shut keeps holding)."""
    above = get_task(spec.task).release_above
    return above is not None and float(cmd[5]) > above


def settle(world: World, judge: Judge) -> Outcome:
    """After the last motion physics runs on, unrendered, until the judge has decided (at most its `wait_s`)."""
    for i in range(round(judge.wait_s * PHYSICS_HZ)):
        if i % 12 == 0 and judge.decided():
            break
        world.step()
        judge.step()
    return judge.outcome()


def perform(world: World, spec: SceneSpec, start: np.ndarray, plan: Plan) -> tuple[np.ndarray, Outcome]:
    """Build `spec`, put the arm at `start`, run `plan`: (the TCP where physics is at the end of its goal segment,
    the task's outcome).

    A grasp is attached when both jaws touch, as the expert does, but a miss is no failure here: the
    outcome judges what came of it."""
    world.build(spec)
    world.reset_joints(start)
    judge = get_task(spec.task).judge(world, spec)
    roles = [o.role for o in spec.objects]
    tcp = None
    for seg, cmd in execute(world, np.asarray(spec.home, dtype=float), plan, judge=judge):
        if seg.grasp is not None and seg.grasp in roles:        # a task predicted wrongly may grasp at nothing
            world.try_grasp(world.bodies[roles.index(seg.grasp)])
        if seg.release and releases(spec, cmd):
            world.release()
        if seg.goal:
            tcp = np.array(world.tcp_pose()[0])
    tcp = np.array(world.tcp_pose()[0]) if tcp is None else tcp
    return tcp, settle(world, judge)


def run_expert(world: World, spec: SceneSpec, plan: Plan, record_hz: float, render: bool = True) -> Episode:
    """Execute `plan` from `spec`'s home pose to the end of its task, then judge its outcome (physics runs on,
    unrecorded, until the judge has decided); keep the episode only if the goal meets the paper's criterion."""
    ep = Episode()
    judge = get_task(spec.task).judge(world, spec)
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

    for seg, cmd in execute(world, cmd, plan, tick, judge):
        if seg.grasp is not None:
            if not world.try_grasp(world.bodies[[o.role for o in spec.objects].index(seg.grasp)]):
                ep.failure = f"jaws missed the {seg.grasp}"
                return ep
        if seg.release and releases(spec, cmd):
            world.release()
        if seg.goal:
            ep.goal_joints = seg.keyframes[-1].astype(np.float32)
            ep.goal_tcp = np.array(world.tcp_pose()[0])
            commanded = world.arm_spec.fk(seg.keyframes[-1])[:3, 3]
            ep.goal_error = float(np.linalg.norm(ep.goal_tcp - commanded))
    record(cmd)
    ep.outcome = settle(world, judge)
    if ep.goal_joints is None:
        ep.failure = "plan has no goal segment"
    elif not get_task(spec.task).success(ep.goal_tcp, np.array(spec.target_xyz), spec.height_ref, GRASP_RADIUS):
        ep.failure = f"goal missed by {ep.goal_error:.4f} m"
    else:
        ep.kept = True
    return ep
