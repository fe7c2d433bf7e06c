"""Where an environment step's time goes, against its bound: physics, rendering, observation building and the rest.

An environment step is `period` physics steps (one control period), the judge watching each, and one observation
(a frame per camera). Its bound is the same `stepSimulation` calls plus one bare `getCameraImage` per recorded
camera at the same size: what no wrapper can beat. Both are measured in one process on the same episodes (the
expert, seeds 100..), by timing the simulator's own calls inside each step, so the ratio step/bound is free of
the machine's noise between runs.

    python benchmarks/env_step.py [--envs Pour-v0,TakeSpoon-v0,Stir-v0] [--resolutions 160x120,640x480]
                                  [--episodes 4] [--renderers tiny,egl] [--json FILE]
"""
from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict
from pathlib import Path

from workbench.machine import machine_line


class Clock:
    """Seconds spent inside named calls while `on` (inside `env.step`, not `reset`), summed (a call inside another
    is counted in both: see `split`)."""

    def __init__(self) -> None:
        self.spent: dict[str, float] = defaultdict(float)
        self.on = False

    def wrap(self, owner, name: str, key: str) -> None:
        fn = getattr(owner, name)

        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                if self.on:
                    self.spent[key] += time.perf_counter() - t0
        setattr(owner, name, timed)


def profile(env_id: str, resolution: tuple[int, int], episodes: int, water: str, renderer: str) -> dict:
    """One environment's step split (seconds a step) and its steps/s against the bound's. `water` "multibody" is
    the particles as they were before they were rigid bodies (water.MAXIMAL_COORDINATES off), for the ratio."""
    import gymnasium as gym

    import workbench.envs  # noqa: F401
    from workbench import water as water_model
    from workbench.policies.expert import ExpertPolicy

    water_model.MAXIMAL_COORDINATES = water != "multibody"
    label, water = water, ("particles" if water == "multibody" else water)

    kwargs = {"resolution": resolution, "water": water, **({"renderer": renderer} if renderer != "tiny" else {})}
    env = gym.make(env_id, **kwargs)
    core = env.unwrapped
    clock = Clock()
    clock.wrap(core.world.bc, "stepSimulation", "physics")
    clock.wrap(core.world.bc, "getCameraImage", "render_bare")
    clock.wrap(core.world, "render", "render")              # getCameraImage plus the frame's copy and any sensor
    clock.wrap(core, "_observe", "observe")                  # render plus the observation dict and joint read
    policy = ExpertPolicy(env)
    steps, total = 0, 0.0
    for ep in range(episodes):
        obs, _ = env.reset(seed=100 + ep)
        policy.reset()
        done = False
        while not done:
            action = policy.act(obs)
            clock.on, t0 = True, time.perf_counter()
            obs, _, term, trunc, _ = env.step(action)
            total += time.perf_counter() - t0
            clock.on = False
            steps += 1
            done = term or trunc
    env.close()
    s = {k: v / steps for k, v in clock.spent.items()}
    step = total / steps
    split = {"physics": s["physics"], "render": s["render_bare"],
             "observe": s["observe"] - s["render_bare"],          # frame copies, dict, joint read
             "rest": step - s["physics"] - s["observe"]}           # commands, the judge, grasp rule, reward, info
    bound = s["physics"] + s["render_bare"]
    water_model.MAXIMAL_COORDINATES = True
    return {"env": env_id, "resolution": f"{resolution[0]}x{resolution[1]}", "water": label, "renderer": renderer,
            "steps": steps, "steps_per_s": 1.0 / step, "bound_steps_per_s": 1.0 / bound, "of_bound": bound / step,
            "split_s": split}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--envs", default="Pour-v0,TakeSpoon-v0,Stir-v0")
    ap.add_argument("--resolutions", default="160x120,640x480")
    ap.add_argument("--episodes", type=int, default=4, help="expert episodes per environment and resolution")
    ap.add_argument("--renderers", default="tiny", help="comma-separated: tiny, egl (each row once a renderer)")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    rows = []
    for res in a.resolutions.split(","):
        w, h = (int(v) for v in res.split("x"))
        for renderer in a.renderers.split(","):
            for name in a.envs.split(","):
                waters = ("particles", "multibody", "none") if name == "Pour-v0" and renderer == "tiny" else ("particles",)
                for water in waters:
                    rows.append(profile(f"workbench/{name}", (w, h), a.episodes, water, renderer))
    print(machine_line())
    print(f"{'environment':22s} {'size':8s} {'renderer':8s} {'water':9s} {'steps/s':>8s} {'bound':>7s} {'of bound':>8s}   "
          "ms a step: physics render observe rest")
    for r in rows:
        sp = r["split_s"]
        print(f"{r['env'].split('/')[1]:22s} {r['resolution']:8s} {r['renderer']:8s} {r['water']:9s} {r['steps_per_s']:8.1f} "
              f"{r['bound_steps_per_s']:7.1f} {r['of_bound']:8.2f}   "
              + " ".join(f"{1000 * sp[k]:7.2f}" for k in ("physics", "render", "observe", "rest")))
    for res in a.resolutions.split(","):
        pour = {r["water"]: r["steps_per_s"] for r in rows
                if r["env"].endswith("Pour-v0") and r["resolution"] == res and r["renderer"] == "tiny"}
        if {"particles", "multibody", "none"} <= set(pour):
            print(f"Pour-v0 at {res}: water costs {pour['particles'] / pour['none']:.2f}x the steps/s of no water "
                  f"(as multibody particles: {pour['multibody'] / pour['none']:.2f}x)")
    if a.json:
        a.json.write_text(json.dumps({"machine": machine_line(), "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
