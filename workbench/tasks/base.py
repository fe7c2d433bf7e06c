"""What every coffee task shares: the scene it starts from, and the plan its scripted expert follows.

Ravens-style: one task a file, each a small `Task` that places its objects (`sample`) and scripts its
expert as joint-space segments solved by closed-form IK (`plan`). The executor is generic (expert.py).
`approach` builds the same kind of plan to any goal joints (a model's prediction): closed-loop scoring
then reaches a goal the way the expert did, above it first and then straight down.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from workbench.arm import PlanarIK
from workbench.scenes.catalogue import Catalogue
from workbench.scenes.sampler import Placed, Want, place
from workbench.urdf import distractor_urdf, spoon_urdf

SCENE_TYPES = ("simple", "complex")
SCENE_CHOICES = (*SCENE_TYPES, "all")          # what --scenes accepts


@dataclass(frozen=True)
class Held:
    """An object held in the gripper from the first frame: fixed to the `tcp` link at this offset."""
    kind: str
    variant: str
    urdf: str
    offset_xyz: tuple[float, float, float]       # in the tcp frame
    offset_rpy: tuple[float, float, float]
    content: str | None = None


@dataclass(frozen=True)
class SceneSpec:
    """Everything needed to build one demo's world: the label's target included."""
    task: str
    scene: str
    seed: int
    objects: tuple[Placed, ...]
    held: Held | None
    home: tuple[float, ...]                      # the six joint angles of the first frame
    target_xyz: tuple[float, float, float]       # rim centre (pour, stir) or grasp point (take_spoon)
    height_ref: float                            # rim z (must be exceeded) or spoon top z (not exceeded)

    @classmethod
    def from_meta(cls, meta: dict) -> "SceneSpec":
        """Rebuild the spec a demo was recorded from (its `ep_meta`), to restore the scene."""
        tup: Callable[[dict], dict[str, Any]] = lambda d: {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
        held = meta.get("held")
        return cls(meta["task"], meta["scene"], int(meta["seed"]), tuple(Placed(**tup(o)) for o in meta["objects"]),
                   Held(**tup(held)) if held else None, tuple(meta["home_joints"]), tuple(meta["target_xyz"]),
                   float(meta["height_ref"]))

    def meta(self) -> dict:
        return {"task": self.task, "scene": self.scene, "seed": self.seed,
                "objects": [asdict(o) for o in self.objects],
                "held": asdict(self.held) if self.held else None,
                "home_joints": list(self.home), "target_xyz": list(self.target_xyz),
                "height_ref": self.height_ref}


@dataclass
class Segment:
    """A stretch of the expert's motion: joint keyframes passed through in `duration` seconds."""
    name: str
    keyframes: list[np.ndarray]
    duration: float
    goal: bool = False          # the goal pose is reached at the end of this segment: it is the label
    grasp: str | None = None    # at the end: attach this role's object when both jaws touch it
    release: bool = False       # at the end: let go of what the gripper holds (it has opened)


@dataclass
class Plan:
    segments: list[Segment] = field(default_factory=list)

    def add(self, seg: Segment) -> "Plan":
        self.segments.append(seg)
        return self

    @property
    def goal_joints(self) -> np.ndarray:
        return next(s.keyframes[-1] for s in self.segments if s.goal)


def line(ik: PlanarIK, start, end, pitches, roll: float, gripper: float, n: int = 6) -> list[np.ndarray] | None:
    """IK keyframes along a straight TCP line, so a descent stays a descent."""
    out = []
    for s in np.linspace(0.0, 1.0, n + 1)[1:]:
        q = ik.solve_near(np.asarray(start) + s * (np.asarray(end) - np.asarray(start)), pitches, roll, gripper)
        if q is None:
            return None
        out.append(q)
    return out


def pitch_range(first: float, last: float, step_deg: float = 2.5) -> list[float]:
    """Candidate tool pitches from the preferred one outwards to `last`."""
    n = int(abs(last - first) / math.radians(step_deg)) + 1
    return list(np.linspace(first, last, n))


def tool_pitch(q: np.ndarray) -> float:
    """The tool pitch of joint angles `q` (PlanarIK's convention: 0 forward, pi/2 down)."""
    return float(q[1] + q[2] + q[3])


@dataclass(frozen=True)
class Descent:
    """How a task's expert comes onto its goal: from `offset` above it, straight down in `steps` IK keyframes.

    `pitches` are the task's own tool pitches, tried when the goal's pitch does not fit above it; the
    durations are the expert's, so a goal is reached with the expert's timing."""
    offset: float
    pitches: list[float]
    reach_s: float           # home -> the pre-pose above the goal
    descend_s: float         # the pre-pose -> the goal's TCP
    steps: int


PRE_POSE_FRACTIONS = (1.0, 0.5, 0.25)   # of the offset: a goal near the top of the workspace gets a lower pre-pose
DETOUR_LIFT = 0.06      # a goal with no straight descent is reached from this far above the home pose
DETOUR_S = 0.6          # per stretch of the detour


PAPER_RADII_CM = (4.5, 2.25)    # Pre-rate(4.5) and Pre-rate(2.25)


def radius_key(radius_cm: float) -> str:
    """How a radius names its success in results, tables and plans: 4.5 -> "4.5", 2.0 -> "2"."""
    return f"{float(radius_cm):g}"


PAPER_RADIUS_KEYS = tuple(radius_key(r) for r in PAPER_RADII_CM)     # ("4.5", "2.25")


def distance_xy(tcp, target) -> np.ndarray:
    tcp, target = np.asarray(tcp, dtype=float), np.asarray(target, dtype=float)
    return np.linalg.norm(tcp[..., :2] - target[..., :2], axis=-1)


class Task(ABC):
    """One coffee task: its table objects, its initial held object, its expert, and its success criterion
    (ManiSkill-style: the task judges success; the expert's acceptance, validation and evaluation ask it)."""

    name: str
    index: int                  # 1..3 as in the paper
    instruction: str = ""       # what a person would ask, in words (LeRobot's task string: `export`); "" -> from the name
    tcp_above: bool             # the height rule: TCP above the reference (a rim) or not above it (the spoon)
    home_tcp: tuple[float, float, float]
    home_pitch: float
    home_gripper: float
    descent: Descent
    grasp_role: str | None = None      # what a closing gripper takes (both jaws touching), for any policy
    grasp_below: float = 0.0           # ... once the gripper command is under this (its jaws are closing)
    release_above: float | None = None  # a held object is let go once the gripper command is over this (None: never)
    free_roles: tuple[str, ...] = ()   # the table objects physics may move (the rest stand still); a held one always
    pours_water: bool = False          # its held cup holds the catalogue's water (World.build makes the particles)

    def describe(self) -> str:
        """The task's instruction, or one made from its name ("tap cup") for a task that gives none."""
        return self.instruction or self.name.replace("_", " ")

    def height_ok(self, tcp_z, height_ref) -> np.ndarray:
        return np.asarray(tcp_z) > height_ref if self.tcp_above else np.asarray(tcp_z) <= height_ref

    def success(self, tcp, target, height_ref: float, radius: float) -> bool | np.ndarray:
        """The paper's criterion (section IV): TCP xy within `radius` metres of the target, and the height rule.
        Works on batches too."""
        tcp = np.asarray(tcp, dtype=float)
        ok = (distance_xy(tcp, target) < radius) & self.height_ok(tcp[..., 2], height_ref)
        return bool(ok) if np.ndim(ok) == 0 else ok

    def score(self, tcp, target, height_ref: float, radii_cm=PAPER_RADII_CM) -> tuple[float, dict[str, bool]]:
        """One prediction against its target: xy distance (m) and success keyed by radius ("4.5", "2.25")."""
        target = np.asarray(target, dtype=float)
        return float(distance_xy(tcp, target)), {radius_key(r): bool(self.success(tcp, target, height_ref, r / 100))
                                                 for r in radii_cm}

    def home(self, ik: PlanarIK) -> np.ndarray:
        q = ik.solve_near(self.home_tcp, pitch_range(self.home_pitch, 0.0), 0.0, self.home_gripper)
        assert q is not None, f"{self.name}: home pose out of reach"
        return q

    # --- reaching any goal the expert's way ---------------------------------------------------------
    def carried(self, goal: np.ndarray) -> tuple[float, float]:
        """(wrist_roll, gripper) on the way down to `goal`: the goal's own unless the task holds the tool otherwise."""
        return float(goal[4]), float(goal[5])

    @abstractmethod
    def finish(self, goal: np.ndarray, last: np.ndarray, spec: SceneSpec, cat: Catalogue,
               ik: PlanarIK) -> list[Segment]:
        """The expert's segments from the end of its descent (`last`) to the goal joints, the goal one last."""

    def complete(self, goal: np.ndarray, spec: SceneSpec, cat: Catalogue, ik: PlanarIK) -> list[Segment]:
        """What the task does after its goal pose (lift the spoon, stir): none by default."""
        return []

    @abstractmethod
    def judge(self, world: Any, spec: SceneSpec) -> Any:
        """A fresh `outcome.Judge` of this task for one episode in `world` (built from `spec`)."""

    def approach(self, goal_q: np.ndarray, ik: PlanarIK, spec: SceneSpec, cat: Catalogue,
                 whole: bool = False) -> Plan:
        """A plan from home that ends exactly at `goal_q` (clamped to the limits), reached as the expert does;
        `whole`: then the rest of the task from there (`complete`), as the expert goes on.

        Above the goal's TCP with its pitch (or the task's), then a straight TCP line down, then `finish`;
        a goal with no such descent (a prediction can be anywhere) gets a detour instead, never an error."""
        goal = self._sane(goal_q, ik)
        down = self._descent(goal, ik)
        plan = (Plan(down + self.finish(goal, down[-1].keyframes[-1], spec, cat, ik)) if down
                else self._detour(goal, ik, spec, cat))
        if whole:
            plan.segments += self.complete(goal, spec, cat, ik)
        return plan

    def _sane(self, goal_q: np.ndarray, ik: PlanarIK) -> np.ndarray:
        """The goal within the joint limits; a non-finite angle takes the home pose's."""
        q = np.asarray(goal_q, dtype=float).reshape(-1)[:6]
        return ik.arm.clamp(np.where(np.isfinite(q), q, self.home(ik)))

    def _descent(self, goal: np.ndarray, ik: PlanarIK) -> list[Segment] | None:
        """Home -> above the goal -> straight down onto its TCP, or None when IK finds no such path."""
        tcp = ik.arm.fk(goal)[:3, 3]
        roll, gripper = self.carried(goal)
        d = self.descent
        pitches = [tool_pitch(goal), *d.pitches]
        for f in PRE_POSE_FRACTIONS:
            above = tcp + [0.0, 0.0, f * d.offset]
            pre = ik.solve_near(above, pitches, roll, gripper)
            if pre is None:
                continue
            down = line(ik, above, tcp, pitches, roll, gripper, n=d.steps)
            if down is not None:
                return [Segment("approach", [pre], d.reach_s), Segment("descend", down, d.descend_s)]
        return None

    def _detour(self, goal: np.ndarray, ik: PlanarIK, spec: SceneSpec, cat: Catalogue) -> Plan:
        """Rise from home, turn to the goal's pan up there, then go to the goal in joint space.

        Not the expert's way, but it keeps a goal IK cannot come down onto from sweeping across the table."""
        roll, gripper = self.carried(goal)
        high = ik.solve_near(np.add(self.home_tcp, [0.0, 0.0, DETOUR_LIFT]), pitch_range(self.home_pitch, 0.0),
                             0.0, self.home_gripper)
        high = self.home(ik) if high is None else high
        over = np.array([goal[0], *high[1:4], roll, gripper])
        last = np.array([*goal[:4], roll, gripper])
        return Plan([Segment("lift", [high], DETOUR_S), Segment("over", [over], DETOUR_S),
                     Segment("descend", [last], 2 * DETOUR_S), *self.finish(goal, last, spec, cat, ik)])

    @abstractmethod
    def wants(self, rng: np.random.Generator, cat: Catalogue, ik: PlanarIK, held: Held | None) -> list[Want]:
        """The task's own table objects, target first (reachability may depend on what is held)."""

    @abstractmethod
    def held(self, rng: np.random.Generator, cat: Catalogue) -> Held | None:
        """What the gripper holds in the first frame."""

    @abstractmethod
    def target(self, cat: Catalogue, target: Placed, held: Held | None = None) -> tuple[tuple[float, float, float], float]:
        """The goal point and the height reference of the success criterion (`held`: what the gripper holds)."""

    @abstractmethod
    def plan(self, spec: SceneSpec, cat: Catalogue, ik: PlanarIK) -> Plan | None:
        """The expert's segments, or None when IK finds no way (the attempt is then retried)."""

    def sample(self, seed: int, scene: str, cat: Catalogue, ik: PlanarIK) -> SceneSpec:
        """Build the scene for this seed: task objects, then 1-3 distractors in a complex scene."""
        rng = np.random.default_rng(seed)
        held = self.held(rng, cat)
        wants = self.wants(rng, cat, ik, held)
        if scene == "complex":
            lo, hi = cat.placement.distractors
            kinds = list(cat.distractors)
            count = int(rng.integers(lo, hi + 1))
            for kind in rng.choice(kinds, size=count, replace=False):
                d = cat.distractors[str(kind)]
                wants.append(Want("distractor", "distractor", str(kind), distractor_urdf(str(kind)),
                                  "distractor", d.footprint))
        objects = place(rng, cat, wants)
        target_xyz, height_ref = self.target(cat, objects[0], held)
        return SceneSpec(self.name, scene, seed, tuple(objects), held, tuple(self.home(ik)), target_xyz, height_ref)


def cup_dims(cat: Catalogue, variant: str) -> tuple[float, float]:
    """(rim radius, height) of a cup variant."""
    c = cat.cup(variant)
    return c.rim_diameter / 2, c.height


def rim_target(cat: Catalogue, target: Placed) -> tuple[tuple[float, float, float], float]:
    """A cup task's goal point and height reference: the rim's centre, and the rim's height (pour, stir, add_sugar,
    stow_spoon)."""
    _, h = cup_dims(cat, target.variant)
    return (target.xyz[0], target.xyz[1], h), h


def held_spoon(rng: np.random.Generator, cat: Catalogue) -> Held:
    """A spoon in the gripper from the first frame, its grasp point at the TCP (stir, stow_spoon)."""
    variant = choose(rng, [s.name for s in cat.spoons])
    return Held("spoon", variant, spoon_urdf(variant), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def choose(rng: np.random.Generator, names) -> str:
    names = list(names)
    return names[int(rng.integers(len(names)))]
