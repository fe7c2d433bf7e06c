"""What every policy's config shares: the fields that rebuild a network for this arm, these tasks and these views,
and their round trip through a checkpoint's plain dict (lists for tuples, unknown keys of a later version left out).
A policy's own config (msrnet/config.py, bc/config.py) adds its fields to these."""
from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, TypeVar

from workbench.cameras import DEFAULT_CAMERAS
from workbench.constants import PAPER_TASKS

C = TypeVar("C", bound="PolicyConfig")


@dataclass
class PolicyConfig:
    variant: str = ""
    width: float = 1.0                           # channel width of the network (a profile's)
    input_size: tuple[int, int] = (640, 480)     # W, H
    tasks: tuple[str, ...] = PAPER_TASKS
    joints: tuple[str, ...] = ()
    joint_low: tuple[float, ...] = ()
    joint_high: tuple[float, ...] = ()
    cameras: tuple[str, ...] = DEFAULT_CAMERAS

    @property
    def views(self) -> int:
        return len(self.cameras)

    def to_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls: type[C], d: dict) -> C:
        known: dict[str, Any] = {k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items() if k in cls.__dataclass_fields__}
        return cls(**known)
