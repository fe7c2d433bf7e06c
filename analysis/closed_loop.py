"""Closed-loop scoring: rebuild each test scene in PyBullet and let position control reach the prediction.

FK says where the predicted joints put the TCP in an ideal arm; physics says where the arm actually
gets with its effort limits, gravity, a held cup, and contacts with the table or objects on it.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from recorders.hdf5 import open_dataset
from scenes.catalogue import load_catalogue
from workbench.tasks.base import SceneSpec
from workbench.world import PHYSICS_HZ, World

MOVE_S, SETTLE_S = 1.0, 0.5


def drive_to(dataset: Path, demos: list[str], joints: np.ndarray) -> np.ndarray:
    """(N, 3) TCP positions that physics reached driving from each demo's first state to `joints[i]`."""
    world = World(load_catalogue(), (64, 48))
    out = []
    try:
        with open_dataset(dataset) as f:
            for demo, q in zip(demos, joints):
                g = f["data"][demo]
                spec = SceneSpec.from_meta(json.loads(g.attrs["ep_meta"]))
                world.build(spec)
                world.reset_joints(np.asarray(g["states"][0][:6]))
                start = np.asarray(spec.home, dtype=float)
                q = world.arm_spec.clamp(np.asarray(q, dtype=float))
                n = round(MOVE_S * PHYSICS_HZ)
                for i in range(1, n + 1):
                    s = i / n
                    world.command(start + s * s * (3 - 2 * s) * (q - start))
                    world.step()
                world.step(round(SETTLE_S * PHYSICS_HZ))
                out.append(np.array(world.tcp_pose()[0]))
    finally:
        world.close()
    return np.array(out)
