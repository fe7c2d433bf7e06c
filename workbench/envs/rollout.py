"""`workbench rollout`: any policy scored in the Gymnasium environments by the tasks' physical outcomes.

Writes `eval_info.json` in the shape LeRobot's evaluation writes (per episode; per task: successes, pc_success,
n_episodes; overall, with eval_s and eval_ep_s), with Wilson 95% intervals added, the policy's own steps per second
(the time inside `act`, apart from physics and rendering), and a GIF of the first episodes. Episode i is reset with
seed SEED + i; with --dataset (a replay always) episode i is instead the dataset's i-th demo of --scene, reset with
its seed, task and scene: a held-out set's scenes, the same for every policy, so two rollouts pair demo for demo.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from workbench.errors import WorkbenchError
from workbench.jsonio import write_json
from workbench.rates import wilson

VIDEO_FPS_CAP = 20


def add_rollout_args(r: argparse.ArgumentParser) -> None:
    from workbench.cli_args import positive
    from workbench.envs.coffee import MAX_EPISODE_STEPS, env_ids
    from workbench.policies import POLICIES
    from workbench.scenes.catalogue import WATER_MODES
    from workbench.tasks import SCENE_TYPES

    r.add_argument("--env", default="workbench/CoffeeMaker-v0", choices=list(env_ids()))
    r.add_argument("--policy", default="expert",
                   help=f"{' | '.join(POLICIES)} | module:factory (a factory returning an object with reset() and "
                        "act(obs) -> action; called with the environment if it takes an argument)")
    r.add_argument("--checkpoint", type=Path, help="msrnet, bc: the workbench checkpoint (best.pt)")
    r.add_argument("--dataset", type=Path, help="replay: the collection whose demos are replayed; any other policy: "
                                                "play the scenes of its demos (a held-out set), not seeds SEED + i")
    r.add_argument("--episodes", type=positive(int), default=10)
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--scene", choices=SCENE_TYPES, default="simple", help="of every episode (a replay: of its demos)")
    r.add_argument("--resolution", help="WxH (default: the checkpoint's data resolution, the dataset's, or 160x120)")
    r.add_argument("--cameras", help="comma-separated (default: the model's, else agentview)")
    r.add_argument("--depth", action="store_true")
    r.add_argument("--water", choices=WATER_MODES, default="particles")
    r.add_argument("--perturb", nargs="+", default=[], metavar="FACTOR[=LEVEL]",
                   help="draw these perturbation factors per episode from its seed, as `collect --perturb` does")
    r.add_argument("--max-episode-steps", type=positive(int), default=MAX_EPISODE_STEPS)
    r.add_argument("--videos", type=int, default=2, metavar="K", help="GIFs of the first K episodes (0: none)")
    r.add_argument("--device", default="cpu")
    r.add_argument("--out", type=Path, required=True)
    r.add_argument("--quiet", action="store_true")


def _resolution(text: str | None, default: tuple[int, int]) -> tuple[int, int]:
    if text is None:
        return default
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise WorkbenchError(f"--resolution {text!r}: give WxH, e.g. 160x120") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise WorkbenchError(f"--resolution {text}: each side must be 16..4096 pixels")
    return w, h


def _checkpoint_views(path: Path) -> tuple[tuple[str, ...], bool, tuple[int, int] | None]:
    from workbench.train.checkpoint import load_checkpoint

    ck = load_checkpoint(path)
    model, train = ck["config"].get("model", {}), ck["config"].get("train", {})
    res = train.get("data_resolution")
    return tuple(model.get("cameras") or ("agentview",)), bool(model.get("depth")), tuple(res) if res else None


def dataset_demos(path: Path, episodes: int, env_task: str | None, scene: str) -> list[dict]:
    """The first `episodes` demos of `scene` (and of the env's task, if it has one): seed, task, scene, target,
    actions."""
    from workbench.recorders.meta import demo_order
    from workbench.recorders.reading import open_dataset

    out = []
    with open_dataset(path) as f:
        for name in sorted(f["data"], key=demo_order):
            g = f["data"][name]
            meta = json.loads(g.attrs["ep_meta"])
            if (env_task is not None and meta["task"] != env_task) or meta["scene"] != scene:
                continue
            out.append({"demo": name, "seed": int(g.attrs["seed"]), "task": meta["task"], "scene": meta["scene"],
                        "target_xyz": [float(v) for v in meta["target_xyz"]], "actions": g["actions"][()],
                        "outcome": meta.get("outcome")})
            if len(out) == episodes:
                break
    if not out:
        raise WorkbenchError(f"{path}: no {scene} demos to replay" + (f" of {env_task}" if env_task else ""))
    return out


def rollout(args) -> dict[str, Any]:
    import gymnasium as gym

    import workbench.envs  # noqa: F401  (registers the environments)
    from workbench.envs.coffee import env_ids
    from workbench.policies import POLICIES, make_policy

    needs = POLICIES.get(args.policy).needs if args.policy in POLICIES else None
    if needs == "dataset" and args.dataset is None:
        raise WorkbenchError(f"--policy {args.policy} needs --dataset")
    cameras: tuple[str, ...] = ("agentview",)
    depth, res = args.depth, (160, 120)
    if needs == "checkpoint":
        if args.checkpoint is None:
            raise WorkbenchError(f"--policy {args.policy} needs --checkpoint")
        cameras, ck_depth, ck_res = _checkpoint_views(args.checkpoint)
        depth, res = depth or ck_depth, ck_res or res
    demos = dataset_demos(args.dataset, args.episodes, env_ids()[args.env], args.scene) if args.dataset else None
    if needs == "dataset":
        from workbench.recorders.meta import data_resolution

        res = tuple(data_resolution(args.dataset) or res)  # type: ignore[assignment]
    if args.cameras:
        cameras = tuple(c.strip() for c in args.cameras.split(",") if c.strip())
    env = gym.make(args.env, max_episode_steps=args.max_episode_steps, render_mode="rgb_array", cameras=cameras,
                   resolution=_resolution(args.resolution, res), depth=depth, scene=args.scene, water=args.water,
                   perturb=args.perturb)
    try:
        return _run(env, args, demos, make_policy, replay=needs == "dataset")
    finally:
        env.close()


def _run(env, args, demos: list[dict] | None, make_policy, replay: bool) -> dict[str, Any]:
    """`replay`: the policy is made anew from each demo's actions (a policy whose spec needs a dataset)."""
    from tqdm import tqdm

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    n = len(demos) if demos is not None else args.episodes
    policy: Any = None if replay else make_policy(args.policy, env, args.checkpoint, device=args.device)
    episodes, videos = [], []
    t0, act_s = time.perf_counter(), 0.0
    bar = tqdm(range(n), desc=f"rollout {args.policy}", unit="ep", disable=args.quiet)
    for i in bar:
        if demos is not None:
            d = demos[i]
            if replay:
                policy = make_policy(args.policy, env, actions=d["actions"])
            obs, info = env.reset(seed=d["seed"], options={"scene": d["scene"]} | (
                {"task": d["task"]} if env.unwrapped.task is None else {}))
        else:
            obs, info = env.reset(seed=args.seed + i)
        policy.reset()
        frames = [env.render()] if i < args.videos else None
        rewards, steps = [], 0
        while True:
            a0 = time.perf_counter()
            action = policy.act(obs)
            act_s += time.perf_counter() - a0
            obs, reward, terminated, truncated, info = env.step(action)
            rewards.append(float(reward))
            steps += 1
            if frames is not None:
                frames.append(env.render())
            if terminated or truncated:
                break
        ep = {"episode_ix": i, "seed": info["seed"], "task": info["task"], "scene": info["scene"],
              "success": bool(info["is_success"]), "sum_reward": float(sum(rewards)),
              "max_reward": float(max(rewards)), "steps": steps, "terminated": bool(terminated),
              "outcome": info["outcome"]}
        if getattr(policy, "pred_task", None) is not None:
            ep["pred_task"] = policy.pred_task
        if demos is not None:
            ep["demo"], ep["target_xyz"] = demos[i]["demo"], demos[i]["target_xyz"]
        episodes.append(ep)
        if frames is not None:
            videos.append(_write_gif(out / "videos" / f"eval_episode_{i}.gif", frames, env.unwrapped.control_hz))
        bar.set_postfix(success=f"{100 * np.mean([e['success'] for e in episodes]):.0f}%")
    eval_s = time.perf_counter() - t0
    info = summarise(episodes, eval_s)
    steps_all = sum(e["steps"] for e in episodes)
    info["overall"]["policy_steps_per_s"] = steps_all / act_s if act_s > 0 else None
    info = info | {"env": args.env, "policy": args.policy,
                                          "checkpoint": str(args.checkpoint) if args.checkpoint else None,
                                          "dataset": str(args.dataset) if args.dataset else None,
                                          "scene": args.scene, "seed": args.seed,
                                          "control_hz": env.unwrapped.control_hz,
                                          "max_episode_steps": args.max_episode_steps,
                                          "perturb": list(args.perturb)}
    info["overall"]["video_paths"] = [str(v) for v in videos]
    write_json(out / "eval_info.json", info)
    return info


def summarise(episodes: list[dict], eval_s: float) -> dict[str, Any]:
    """LeRobot's eval_info shape (per_episode, per_task, overall) with Wilson intervals."""
    def block(eps: list[dict]) -> dict[str, Any]:
        k, n = sum(e["success"] for e in eps), len(eps)
        lo, hi = wilson(k, n)
        return {"successes": [e["success"] for e in eps], "pc_success": 100.0 * k / n if n else float("nan"),
                "n_episodes": n, "ci95": [100.0 * lo, 100.0 * hi],
                "avg_sum_reward": float(np.mean([e["sum_reward"] for e in eps])) if eps else float("nan"),
                "avg_max_reward": float(np.mean([e["max_reward"] for e in eps])) if eps else float("nan")}
    tasks = sorted({e["task"] for e in episodes})
    overall = block(episodes) | {"eval_s": eval_s, "eval_ep_s": eval_s / max(1, len(episodes))}
    return {"per_episode": episodes, "per_task": {t: block([e for e in episodes if e["task"] == t]) for t in tasks},
            "overall": overall}


def _write_gif(path: Path, frames: list, hz: float) -> Path:
    from PIL import Image

    path.parent.mkdir(parents=True, exist_ok=True)
    step = max(1, round(hz / VIDEO_FPS_CAP))
    images = [Image.fromarray(np.asarray(f)) for f in frames[::step] if f is not None]
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 * step / hz), loop=0)
    return path


def format_summary(info: dict) -> str:
    lines = [f"{info['policy']} in {info['env']}: {info['overall']['n_episodes']} episodes, "
             f"{info['overall']['eval_ep_s']:.2f} s an episode"]
    for t, b in info["per_task"].items():
        lines.append(f"  {t:11s} task done {b['pc_success']:5.1f}%  [{b['ci95'][0]:.1f}, {b['ci95'][1]:.1f}]  "
                     f"n={b['n_episodes']}")
    o = info["overall"]
    lines.append(f"  {'overall':11s} task done {o['pc_success']:5.1f}%  [{o['ci95'][0]:.1f}, {o['ci95'][1]:.1f}]  "
                 f"n={o['n_episodes']}")
    return "\n".join(lines)


def cmd_rollout(args) -> int:
    info = rollout(args)
    print(format_summary(info))
    print(f"wrote {Path(args.out) / 'eval_info.json'}")
    return 0
