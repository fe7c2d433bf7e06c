"""Training profiles: the paper's setting, a reduced one for a 2-core CPU, and a seconds-long smoke test.

A profile scales the input size, the schedule and the channel width, never the architecture's
structure or its parameter names.
"""
from __future__ import annotations

from dataclasses import dataclass

from workbench.errors import WorkbenchError


@dataclass(frozen=True)
class Profile:
    name: str
    input_size: tuple[int, int]      # W, H
    width: float
    epochs: int
    lr: float
    momentum: float = 0.9
    weight_decay: float = 1e-4
    batch_size: int = 10             # the paper's
    cache_images: bool = False       # keep decoded, resized first frames in memory after first use


PROFILES = {
    "paper": Profile("paper", (640, 480), 1.0, epochs=40, lr=0.01),
    "cpu": Profile("cpu", (160, 120), 0.25, epochs=20, lr=0.02, cache_images=True),
    "smoke": Profile("smoke", (96, 80), 0.125, epochs=2, lr=0.02, cache_images=True),
}


def get_profile(name: str) -> Profile:
    if name not in PROFILES:
        raise WorkbenchError(f"unknown profile {name!r} (choose from {', '.join(PROFILES)})")
    return PROFILES[name]
