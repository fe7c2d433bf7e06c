"""The job's plan: every demo to make (a slot), each attempt's seed, and the train/valid/test masks.

A demo's content depends only on (seed, task, scene, slot): its seed is drawn from a SeedSequence keyed by those,
and a failed expert attempt moves on to the next attempt's seed. So the data are the same whatever the number of
workers, the order they finish in, or how often the run was resumed.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.collect.config import CollectConfig
from workbench.recorders.meta import demo_name, demo_order
from workbench.tasks import SCENE_TYPES, TASKS


@dataclass(frozen=True)
class Slot:
    """One demo to make: its global index names it `demo_<index>`."""
    index: int
    task: str
    scene: str
    slot: int


def plan_slots(cfg: CollectConfig) -> list[Slot]:
    """Every demo of the job, in a fixed order: task (paper order), scene, slot."""
    out, k = [], 0
    for task in cfg.tasks:
        for scene, n in cfg.counts:
            for i in range(n):
                out.append(Slot(k, task, scene, i))
                k += 1
    return out


def attempt_seed(cfg: CollectConfig, s: Slot, attempt: int) -> int:
    key = (TASKS[s.task].index, SCENE_TYPES.index(s.scene), s.slot, attempt)
    return int(np.random.SeedSequence(cfg.seed, spawn_key=key).generate_state(1, np.uint32)[0])


def split_masks(cfg: CollectConfig, slots: list[Slot]) -> dict[str, list[str]]:
    """train/valid/test 80/10/10 within every (task, scene) stratum, plus per-scene and per-task masks."""
    masks: dict[str, list[str]] = {k: [] for k in ("train", "valid", "test", *SCENE_TYPES, *cfg.tasks)}
    for task in cfg.tasks:
        for scene, n in cfg.counts:
            names = [demo_name(s.index) for s in slots if s.task == task and s.scene == scene]
            rng = np.random.default_rng(np.random.SeedSequence(cfg.seed, spawn_key=(
                TASKS[task].index, SCENE_TYPES.index(scene), 99)))
            order = [names[i] for i in rng.permutation(len(names))]
            n_valid = int(round(0.1 * n)) if n >= 10 else int(n >= 3)
            n_test = int(round(0.1 * n)) if n >= 10 else int(n >= 2)
            n_train = n - n_valid - n_test
            masks["train"] += order[:n_train]
            masks["valid"] += order[n_train:n_train + n_valid]
            masks["test"] += order[n_train + n_valid:]
            masks[scene] += names
            masks[task] += names
    return {k: sorted(v, key=demo_order) for k, v in masks.items()}
