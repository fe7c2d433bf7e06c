"""The paper's measures of a prediction (section IV): one home for the trainer's validation and `evaluate`.

Predicted joints go through FK to the TCP; the task's criterion (`Task.score`) gives its xy distance to the
target and success at each radius. Pre-rate(r) is the share of samples that succeed at r, Rea-rate the share
whose predicted task is their own; their intervals are analysis's (analysis/rates.py).
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import torch

from workbench.arm import tcp_positions
from workbench.tasks import PAPER_RADII_CM, get_task


class Target(Protocol):
    """What a prediction is scored against: a demo's label (train.data.Sample)."""

    @property
    def task(self) -> str: ...

    @property
    def target_xyz(self) -> tuple[float, float, float]: ...

    @property
    def height_ref(self) -> float: ...


@dataclass(frozen=True)
class Scored:
    """One TCP against its target."""
    tcp: np.ndarray                 # (3,) metres
    distance_xy: float              # from the target in the table's plane, metres
    success: dict[str, bool]        # per radius, keyed by tasks.radius_key ("4.5", "2.25")


def score_tcp(target: Target, tcp: np.ndarray, radii_cm: Sequence[float] = PAPER_RADII_CM) -> Scored:
    """A TCP (predicted, or reached in physics) judged by its task's criterion at each radius."""
    dist, ok = get_task(target.task).score(tcp, target.target_xyz, target.height_ref, radii_cm)
    return Scored(np.asarray(tcp), dist, ok)


def score_joints(targets: Sequence[Target], q: np.ndarray, radii_cm: Sequence[float] = PAPER_RADII_CM) -> list[Scored]:
    """Each sample's predicted joints (N, 6, radians) through FK, judged against its own target."""
    tcp = tcp_positions(torch.as_tensor(q, dtype=torch.float64)).numpy()
    return [score_tcp(t, tcp[i], radii_cm) for i, t in enumerate(targets)]


def pre_hits(successes: Iterable[Mapping[str, bool]], key: str) -> list[bool]:
    """What Pre-rate(r) counts: each sample's success at the radius of `key`."""
    return [bool(s[key]) for s in successes]


def rea_hits(predicted: Sequence | None, true: Sequence) -> list[bool] | None:
    """What Rea-rate counts: whether each sample's predicted task is its own. None when there is none to count: a
    model without the reasoning branch (no prediction, or None for a sample) or no samples."""
    if predicted is None or len(predicted) == 0 or any(p is None for p in predicted):
        return None
    return [bool(p == t) for p, t in zip(predicted, true)]


def share(hits: Sequence[bool]) -> float:
    """The rate itself, k / n (analysis/rates.py adds its interval)."""
    return sum(hits) / len(hits)
