"""The environments' rewards, in ManiSkill's three modes: `sparse` (1 on the step the task is judged done),
`dense` (a staged reward a learner can follow) and `normalized_dense` (dense / its maximum, in [0, 1]).

The dense reward is built from each task's own stages, as ManiSkill's tasks build theirs (reach, grasp, the task's
own progress, success). Its potential is
- reach: (1 - d / d0)^2, clipped to [0, 1], d the TCP's distance to the task's target (the paper's label: the rim
  centre, or the spoon's grasp point) and d0 that distance at reset, so that holding still earns nothing;
- grasp: 1 while the gripper holds the task's object, for a task whose first stage is to take it (not the pour,
  which starts holding its cup);
- progress: the judge's own figure in [0, 1] (the share poured, the spoon's lift and hold, the time inside the cup,
  the object placed where the task wants it: tasks/outcome.py `Judge.progress`), weighted twice;
- success: the whole maximum (4) once the task is judged done.
A step's dense reward is the rise of the episode's best potential so far, so the return is the furthest the episode
got (0 to 4, normalized_dense 0 to 1) whatever its length: an episode that ends at success early is never worth less
than one that lingers near the target until the time limit, and no step's reward is negative.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

REWARD_MODES = ("sparse", "dense", "normalized_dense")
STAGES = ("start", "reached", "grasped", "progressing", "done")   # info["stage"]: the furthest stage reached so far
REACH_WITHIN = 0.045             # a TCP this close to its target has "reached" (the paper's Pre-rate criterion, m)
WEIGHTS = {"reach": 1.0, "grasp": 1.0, "progress": 2.0}
MAX_DENSE = sum(WEIGHTS.values())


@dataclass
class DenseState:
    """What the dense reward keeps about one episode: the distance at reset, the furthest stage and the best
    potential reached."""
    d0: float
    stage: int = 0
    best: float = 0.0


def tcp_distance(env) -> float:
    pos, _ = env.world.tcp_pose()
    return float(np.linalg.norm(np.asarray(pos) - np.asarray(env.scene_spec.target_xyz)))


def start(env) -> DenseState:
    return DenseState(d0=max(tcp_distance(env), 1e-3))


def reward(env, state: DenseState, mode: str, success: bool) -> tuple[float, dict[str, float]]:
    """This step's reward in `mode` (`success`: judged done and a success), and the dense terms behind it (for
    info["reward_terms"]); the stage and the best potential reached are kept in `state` in every mode."""
    terms = dense_terms(env, state)
    stage = 4 if success else 3 if terms["progress"] > 0 else 2 if terms["grasp"] > 0 else 1 if terms["reached"] else 0
    state.stage = max(state.stage, stage)
    terms.pop("reached")
    potential = MAX_DENSE if success else sum(WEIGHTS[k] * v for k, v in terms.items())
    rise = max(0.0, potential - state.best)
    state.best += rise
    if mode == "sparse":
        return float(success), terms
    return (rise / MAX_DENSE if mode == "normalized_dense" else rise), terms


def dense_terms(env, state: DenseState) -> dict[str, float]:
    from workbench.tasks import TASKS

    d = tcp_distance(env)
    task = TASKS[env.task_name]
    grasps = task.grasp_role is not None and env.scene_spec.held is None
    held = env.world.held_body is not None
    return {"reach": float(np.clip(1.0 - d / state.d0, 0.0, 1.0)) ** 2,
            "grasp": float(grasps and held),
            "progress": float(np.clip(env.judge.progress(), 0.0, 1.0)),
            "reached": float(d <= REACH_WITHIN)}
