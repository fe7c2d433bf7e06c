"""The arm, read once from its URDF: joint names and limits, FK, and the scripted experts' IK.

Every part of the workbench (simulator, experts, FK loss, analysis) takes the arm from here, so the
kinematic chain lives in one place: `urdf/so101_arm.urdf`.
"""
from __future__ import annotations

import hashlib
import math
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from workbench.urdf import ARM, urdf_path

JOINT_NAMES = ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll", "gripper")
TCP_LINK = "tcp"
BASE_LINK = "base"


@dataclass(frozen=True)
class Joint:
    name: str
    parent: str
    child: str
    kind: str
    xyz: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower: float
    upper: float
    effort: float
    velocity: float


@dataclass(frozen=True)
class Arm:
    """The arm's kinematics as its URDF gives them; `joints` are the six actuated joints in order."""
    urdf: Path
    joints: tuple[Joint, ...]
    tcp_chain: tuple[Joint, ...]   # base -> tcp, fixed joints included
    digest: str

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def lower(self) -> np.ndarray:
        return np.array([j.lower for j in self.joints])

    @property
    def upper(self) -> np.ndarray:
        return np.array([j.upper for j in self.joints])

    def within_limits(self, q: np.ndarray, tol: float = 1e-9) -> bool:
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))

    def _limits_like(self, x):
        """The limits as arrays of x's kind: numpy, or a torch tensor of x's dtype and device."""
        torch = sys.modules.get("torch")
        if torch is not None and isinstance(x, torch.Tensor):
            return (torch.as_tensor(self.lower, dtype=x.dtype, device=x.device),
                    torch.as_tensor(self.upper, dtype=x.dtype, device=x.device))
        return self.lower, self.upper

    def normalize(self, q):
        """Joint angles to [-1, 1] by the URDF limits: robomimic's action range, and the model's target.

        Works on numpy arrays and (differentiably) on torch tensors."""
        lo, hi = self._limits_like(q)
        return 2.0 * (q - lo) / (hi - lo) - 1.0

    def denormalize(self, a):
        lo, hi = self._limits_like(a)
        return lo + (a + 1.0) * 0.5 * (hi - lo)

    def clamp(self, q: np.ndarray) -> np.ndarray:
        return np.clip(q, self.lower, self.upper)

    def fk(self, q: np.ndarray) -> np.ndarray:
        """4x4 pose of the `tcp` link in the base frame for the six joint angles `q`."""
        values = dict(zip(self.names, np.asarray(q, dtype=float)))
        t = np.eye(4)
        for j in self.tcp_chain:
            step = np.eye(4)
            step[:3, 3] = j.xyz
            if j.kind != "fixed":
                step[:3, :3] = _axis_rotation(np.array(j.axis), values[j.name])
            t = t @ step
        return t


def _axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' rotation about a unit axis."""
    x, y, z = axis / np.linalg.norm(axis)
    c, s = math.cos(angle), math.sin(angle)
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return np.eye(3) + s * k + (1 - c) * (k @ k)


def _attr(el: ET.Element | None, key: str) -> str:
    """An attribute the arm's URDF always carries (urdf/build.py writes each joint's name, type, links and xyz)."""
    assert el is not None, f"arm URDF: no element for {key!r}"
    value = el.get(key)
    assert value is not None, f"arm URDF: <{el.tag}> lacks {key!r}"
    return value


def _vec3(text: str) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in text.split())
    return x, y, z


def _parse_joint(el: ET.Element) -> Joint:
    origin = el.find("origin")
    if origin is not None and origin.get("rpy", "0 0 0").split() != ["0", "0", "0"]:
        raise ValueError(f"joint {el.get('name')}: the arm's joint origins carry no rotation")
    xyz = _vec3(_attr(origin, "xyz") if origin is not None else "0 0 0")
    axis_el = el.find("axis")
    axis = _vec3(_attr(axis_el, "xyz")) if axis_el is not None else (1.0, 0.0, 0.0)
    lim = el.find("limit")

    def get(k: str, d: float) -> float:
        return float(lim.get(k, d)) if lim is not None else d

    return Joint(_attr(el, "name"), _attr(el.find("parent"), "link"), _attr(el.find("child"), "link"), _attr(el, "type"),
                 xyz, axis, get("lower", 0.0), get("upper", 0.0), get("effort", 0.0), get("velocity", 0.0))


@lru_cache(maxsize=4)
def load_arm(path: str | None = None) -> Arm:
    """Read the arm from its URDF (cached: the file is the single source of truth)."""
    p = Path(path) if path else urdf_path(ARM)
    root = ET.fromstring(p.read_text())
    joints = {j.name: j for j in (_parse_joint(e) for e in root.findall("joint"))}
    missing = [n for n in JOINT_NAMES if n not in joints]
    if missing:
        raise ValueError(f"{p}: arm URDF lacks joints {missing}")
    by_child = {j.child: j for j in joints.values()}
    chain, link = [], TCP_LINK
    while link != BASE_LINK:
        j = by_child[link]
        chain.append(j)
        link = j.parent
    return Arm(p, tuple(joints[n] for n in JOINT_NAMES), tuple(reversed(chain)),
               hashlib.sha256(p.read_bytes()).hexdigest())


class PlanarIK:
    """Closed-form IK for this arm: pan, then a planar 3-link problem at a chosen tool pitch.

    All joint origins after the pan lie in its x-z plane and the TCP sits on the wrist_roll axis, so
    for a TCP position and a tool pitch the solution is exact (two elbow branches), which makes the
    scripted experts deterministic and their labels exact. Pitch 0 points the tool forward, pi/2 down.
    """

    def __init__(self, arm: Arm):
        self.arm = arm
        byname = {j.name: j for j in arm.tcp_chain}
        lift, elbow, wrist, roll = (byname[n] for n in ("shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll"))
        tcp = next(j for j in arm.tcp_chain if j.child == TCP_LINK)
        self.shoulder = np.array([lift.xyz[0], byname["shoulder_pan"].xyz[2] + lift.xyz[2]])
        self.a = np.array([elbow.xyz[0], elbow.xyz[2]])       # upper arm, in the lift frame
        self.b = np.array([wrist.xyz[0], wrist.xyz[2]])       # forearm, in the elbow frame
        self.tool = roll.xyz[0] + tcp.xyz[0]                  # wrist_flex axis to TCP

    def solve(self, xyz, pitch: float, roll: float = 0.0, gripper: float = 0.0) -> np.ndarray | None:
        """Joint angles putting the TCP at `xyz` with the tool at `pitch`, or None if out of reach/limits."""
        x, y, z = (float(v) for v in xyz)
        pan = math.atan2(y, x)
        r = math.hypot(x, y)
        w = np.array([r - self.tool * math.cos(pitch), z + self.tool * math.sin(pitch)]) - self.shoulder
        la, lb = np.linalg.norm(self.a), np.linalg.norm(self.b)
        d = float(np.linalg.norm(w))
        cos_g = (d * d - la * la - lb * lb) / (2 * la * lb)
        if abs(cos_g) > 1.0:
            return None
        arg_a, arg_b = math.atan2(self.a[1], self.a[0]), math.atan2(self.b[1], self.b[0])
        best = None
        for g in (math.acos(cos_g), -math.acos(cos_g)):
            # absolute link angles t1 (upper arm) and t1 - g (forearm): w = e^{i t1} (la + lb e^{-i g})
            t1 = math.atan2(w[1], w[0]) - math.atan2(-lb * math.sin(g), la + lb * math.cos(g))
            q2 = _wrap(arg_a - t1)
            q3 = _wrap(arg_b - (t1 - g) - q2)
            q4 = _wrap(pitch - q2 - q3)
            q = np.array([pan, q2, q3, q4, roll, gripper])
            if self.arm.within_limits(q) and (best is None or abs(q3) + abs(q4) < abs(best[2]) + abs(best[3])):
                best = q
        if best is None:
            return None
        if np.linalg.norm(self.arm.fk(best)[:3, 3] - np.array([x, y, z])) > 1e-6:
            raise AssertionError("IK solution failed its FK check")
        return best

    def solve_near(self, xyz, pitches, roll: float = 0.0, gripper: float = 0.0) -> np.ndarray | None:
        """The first pitch in `pitches` (most preferred first) at which `xyz` is reachable."""
        for pitch in pitches:
            q = self.solve(xyz, pitch, roll, gripper)
            if q is not None:
                return q
        return None


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


@lru_cache(maxsize=2)
def pk_chain(path: str | None = None):
    """The arm's differentiable pytorch-kinematics serial chain from base to `tcp` (float64)."""
    import pytorch_kinematics as pk
    import torch

    arm = load_arm(path)
    chain = pk.build_serial_chain_from_urdf(arm.urdf.read_bytes(), TCP_LINK, BASE_LINK)
    return chain.to(dtype=torch.float64)


def tcp_positions(joints, path: str | None = None):
    """Batched TCP xyz (N, 3) from joint angles (N, 6) through the pytorch-kinematics chain.

    Differentiable: used by the FK loss and by evaluation. The gripper angle does not move the TCP.
    """
    import torch

    chain = pk_chain(path)
    q = torch.as_tensor(joints)
    names = chain.get_joint_parameter_names()
    arm = load_arm(path)
    idx = [arm.names.index(n) for n in names]
    m = chain.forward_kinematics(q[..., idx].to(torch.float64)).get_matrix()
    return m[..., :3, 3].to(q.dtype if q.is_floating_point() else torch.float64)
