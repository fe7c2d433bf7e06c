"""`workbench rollout`: any policy scored in the Gymnasium environments by the tasks' physical outcomes.

Episode i is reset with seed SEED + i; with --dataset (a replay always) episode i is instead the dataset's i-th demo
of --scene, reset with its seed, task and scene: a held-out set's scenes, the same for every policy, so two rollouts
pair demo for demo. Episodes run in --workers processes (or as Ray tasks), each finished one appended to
episodes.jsonl; eval_info.json, in lerobot-eval's shape, is written from them at the end (envs/eval_info.py). A run
killed half way is finished by the same command with --resume.
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path
from typing import Any

from workbench.envs.episodes import EpisodeSpec, PolicyFault, RolloutSetup, Runner, play_all
from workbench.envs.eval_info import (
    EVAL_INFO,
    SETTINGS,
    VIDEOS,
    EpisodeLog,
    clear,
    compare_settings,
    format_summary,
    read_episodes,
    state,
    summarise,
    write_eval_info,
)
from workbench.errors import WorkbenchError
from workbench.jsonio import write_json
from workbench.paths import require_folder

STEP_TIMEOUT_S = 60.0            # a policy step slower than this ends the run (a hung policy, not a slow one)
MAX_EPISODES = 100_000


def add_rollout_args(r: argparse.ArgumentParser) -> None:
    from workbench import cli_args
    from workbench.collect.backends import BACKENDS
    from workbench.envs.coffee import DEFAULT_RESOLUTION, MAX_EPISODE_STEPS, env_ids
    from workbench.envs.rewards import REWARD_MODES
    from workbench.envs.video import VIDEO_FORMATS
    from workbench.policies import POLICIES
    from workbench.render import MISMATCH_HELP, RENDERERS
    from workbench.scenes.catalogue import WATER_MODES
    from workbench.tasks import SCENE_TYPES

    w, h = DEFAULT_RESOLUTION
    r.add_argument("--env", default="workbench/CoffeeMaker-v0", choices=list(env_ids()), help="the environment")
    r.add_argument("--policy", default="expert",
                   help=f"{' | '.join(POLICIES)} | module:factory | path/to/file.py:factory (a factory returning an "
                        "object with reset() and act(obs) -> action; called with the environment if it takes an "
                        "argument; a module is found from the current folder too)")
    r.add_argument("--checkpoint", type=Path, help="msrnet, bc: the workbench checkpoint (best.pt; default: none)")
    r.add_argument("--dataset", type=Path, help="replay: the collection whose demos are replayed (at its record rate); "
                                                "any other policy: play the scenes of its demos (a held-out set), not "
                                                "seeds SEED + i (default: none)")
    r.add_argument("--allow-seen", action="store_true",
                   help="with --checkpoint and --dataset: play demos the model was trained on too (refused by "
                        "default), each marked seen in eval_info.json")
    r.add_argument("--episodes", type=cli_args.bounded(int, 1, MAX_EPISODES), default=10,
                   help="episodes to play (with --dataset: at most its demos of --scene)")
    r.add_argument("--seed", type=cli_args.seed, default=0, help="episode i is reset with seed SEED + i")
    r.add_argument("--scene", choices=SCENE_TYPES, default="simple",
                   help="of every episode (a replay: of its demos)")
    r.add_argument("--resolution", type=cli_args.resolution,
                   help=f"WxH (default: the checkpoint's data resolution, the dataset's, or {w}x{h})")
    r.add_argument("--renderer", choices=RENDERERS,
                   help="what draws the frames: tiny, egl or auto (default: what drew the checkpoint's training data, "
                        "or the replayed dataset, else tiny)")
    r.add_argument("--allow-renderer-mismatch", action="store_true", help=MISMATCH_HELP)
    r.add_argument("--cameras", help="comma-separated (default: the model's, else agentview)")
    r.add_argument("--depth", action="store_true")
    r.add_argument("--water", choices=WATER_MODES, default="particles",
                   help="the pour's water; with none a pour is not judged and is left out of the rates (n_not_judged)")
    r.add_argument("--perturb", nargs="+", default=[], metavar="FACTOR[=LEVEL]",
                   help="draw these perturbation factors per episode from its seed, as `collect --perturb` does")
    r.add_argument("--reward-mode", choices=REWARD_MODES, default="sparse",
                   help="the environment's reward (ManiSkill's modes: docs/outcomes.md)")
    r.add_argument("--max-episode-steps", type=cli_args.bounded(int, 1, 10_000), default=MAX_EPISODE_STEPS,
                   help="steps before an episode is cut off (truncated)")
    r.add_argument("--videos", type=cli_args.bounded(int, 0, MAX_EPISODES), default=2, metavar="K",
                   help="videos of the first K episodes (0: none)")
    r.add_argument("--video-format", choices=VIDEO_FORMATS, default="mp4", help="mp4 (H.264) or gif")
    r.add_argument("--workers", type=cli_args.bounded(int, 1, 256), default=1,
                   help="processes that play episodes, or CPUs of a local Ray; results do not depend on it")
    r.add_argument("--backend", choices=BACKENDS, default="local",
                   help="local: a process pool; ray: each episode a Ray task (pip install 'msrnet-workbench[ray]')")
    r.add_argument("--address", metavar="ADDR", help="the Ray cluster (host:port, or auto; default: a local Ray)")
    r.add_argument("--step-timeout", type=cli_args.positive(float), default=STEP_TIMEOUT_S, metavar="S",
                   help="a policy's step taking longer than S seconds ends the run in one line")
    r.add_argument("--device", default="cpu", help="where a model policy runs: cpu, cuda, cuda:N or auto")
    r.add_argument("--out", type=Path, required=True, help="the run's folder: episodes.jsonl, eval_info.json, videos")
    r.add_argument("--resume", action="store_true", help="finish the interrupted run in --out (the same command)")
    r.add_argument("--overwrite", action="store_true", help="replace the run in --out")
    r.add_argument("--quiet", action="store_true")


def _checkpoint_views(ck: dict) -> tuple[tuple[str, ...], bool, tuple[int, int] | None]:
    model, train = ck["config"].get("model", {}), ck["config"].get("train", {})
    res = train.get("data_resolution")
    return tuple(model.get("cameras") or ("agentview",)), bool(model.get("depth")), tuple(res) if res else None


def dataset_demos(path: Path, episodes: int, env_task: str | None, scene: str,
                  seen: bool) -> list[tuple[EpisodeSpec, tuple[str, str] | None]]:
    """The first `episodes` demos of `scene` (and of the env's task, if it has one), as episodes; `seen`: with each
    demo's (digest, key) identity, which a checkpoint's record of its training demos is checked against."""
    from workbench.recorders.labels import label_problem
    from workbench.recorders.meta import demo_order
    from workbench.recorders.reading import open_dataset

    out: list[tuple[EpisodeSpec, tuple[str, str] | None]] = []
    with open_dataset(path) as f:
        for name in sorted(f["data"], key=demo_order):
            g = f["data"][name]
            if (problem := label_problem(g.attrs)) is not None:
                raise WorkbenchError(f"{path}: {name} {problem}; run `workbench verify {path}`")
            meta = json.loads(g.attrs["ep_meta"])
            if (env_task is not None and meta["task"] != env_task) or meta["scene"] != scene:
                continue
            ident = None
            if seen:
                from workbench.train.data import seen_identity

                ident = seen_identity(g)
            out.append((EpisodeSpec(len(out), int(g.attrs["seed"]), meta["scene"], meta["task"], name,
                                    tuple(float(v) for v in meta["target_xyz"]), g["actions"][()]), ident))
            if len(out) == episodes:
                break
    if not out:
        raise WorkbenchError(f"{path}: no {scene} demos to play" + (f" of {env_task}" if env_task else ""))
    return out


def _mark_seen(demos: list, ck: dict, checkpoint: Path, dataset: Path, allow: bool) -> list[EpisodeSpec]:
    """A checkpoint's policy given its own training scenes would report a rate it has not earned: refused, as
    `evaluate` refuses them, unless --allow-seen (then each is marked)."""
    from dataclasses import replace

    from workbench.train.checkpoint import SEEN, seen_flags_of

    record = ck.get(SEEN)
    if record is None:
        return [d for d, _ in demos]
    flags = seen_flags_of(record, [i or ("", "") for _, i in demos])
    if any(flags) and not allow:
        raise WorkbenchError(f"{dataset}: {sum(flags)} of {len(flags)} demos to play were seen in training by "
                             f"{checkpoint}; play a held-out file collected with another --seed (--allow-seen plays "
                             "them anyway, marked seen)")
    return [replace(d, seen=f) for (d, _), f in zip(demos, flags)]


def plan(args) -> tuple[RolloutSetup, list[EpisodeSpec], dict[str, Any]]:
    """What the run is: the workers' setup, every episode, and the settings a resume must match. Every check that
    needs no episode is made here, before any runs."""
    import workbench.envs  # noqa: F401  (registers the environments)
    from workbench.envs.coffee import DEFAULT_RESOLUTION, RECORD_HZ, env_ids
    from workbench.policies import POLICIES
    from workbench.policies.user import load_factory
    from workbench.render import DEFAULT_RENDERER, mismatch, resolve

    needs = POLICIES.get(args.policy).needs if args.policy in POLICIES else None
    if args.policy not in POLICIES:
        load_factory(args.policy)                  # a user's policy that does not load: one line, before any episode
    if needs == "dataset" and args.dataset is None:
        raise WorkbenchError(f"--policy {args.policy} needs --dataset")
    cameras: tuple[str, ...] = ("agentview",)
    depth, res, hz = args.depth, DEFAULT_RESOLUTION, RECORD_HZ
    drew = None                                    # the renderer of the model's training data, or of a replay's file
    ck: dict = {}
    if needs == "checkpoint":
        from workbench.train.checkpoint import load_checkpoint, trained_renderer

        if args.checkpoint is None:
            raise WorkbenchError(f"--policy {args.policy} needs --checkpoint")
        ck = load_checkpoint(args.checkpoint)          # read once: its views here, its seen record below
        cameras, ck_depth, ck_res = _checkpoint_views(ck)
        depth, res = depth or ck_depth, ck_res or res
        drew = trained_renderer(ck)
    if args.dataset is not None:
        from workbench.recorders.meta import DatasetMeta

        demos = dataset_demos(args.dataset, args.episodes, env_ids()[args.env], args.scene, seen=needs == "checkpoint")
        specs = _mark_seen(demos, ck, args.checkpoint, args.dataset, args.allow_seen) if needs == "checkpoint" \
            else [d for d, _ in demos]
        if needs == "dataset":                     # a replay: the demos' own frame size and record rate
            meta = DatasetMeta.read(args.dataset)
            res = tuple(meta.resolution or res)  # type: ignore[assignment]
            hz = float(meta.env_kwargs.get("record_hz", RECORD_HZ))
            drew = meta.renderer
    else:
        specs = [EpisodeSpec(i, args.seed + i, args.scene) for i in range(args.episodes)]
    if args.cameras:
        cameras = tuple(c.strip() for c in args.cameras.split(",") if c.strip())
    env_kwargs = {"max_episode_steps": args.max_episode_steps, "render_mode": "rgb_array", "cameras": list(cameras),
                  "resolution": list(args.resolution or res), "depth": bool(depth), "scene": args.scene,
                  "water": args.water, "perturb": list(args.perturb), "control_hz": hz,
                  "reward_mode": args.reward_mode}
    renderer = resolve(args.renderer or drew or DEFAULT_RENDERER, tuple(env_kwargs["resolution"]))
    other = mismatch(drew, renderer, args.allow_renderer_mismatch) if needs == "checkpoint" else None
    if renderer != "tiny":                         # (a TinyRenderer run's settings are those from before the choice)
        env_kwargs["renderer"] = renderer
    setup = RolloutSetup(args.env, env_kwargs, args.policy, str(args.checkpoint) if args.checkpoint else None,
                         args.device, needs == "dataset", float(args.step_timeout), int(args.videos),
                         args.video_format, os.getcwd())
    settings = {"env": args.env, "env_kwargs": env_kwargs, "policy": args.policy,
                "checkpoint": setup.checkpoint, "dataset": str(args.dataset) if args.dataset else None,
                "seed": args.seed, "episodes": len(specs), "scene": args.scene, "allow_seen": bool(args.allow_seen),
                "videos": args.videos, "video_format": args.video_format} | (
                    {"renderer_mismatch": other} if other else {})
    return setup, specs, settings


def rollout(args) -> dict[str, Any]:
    """Play every episode not yet in --out's episodes.jsonl, then write eval_info.json from them."""
    from tqdm import tqdm

    from workbench import __version__
    from workbench.collect.backends import check_backend
    from workbench.envs.coffee import env_ids
    from workbench.lock import hold_folder
    from workbench.tasks import TASKS

    out = Path(args.out)
    require_folder(out, "--out")
    if args.resume and args.overwrite:
        raise WorkbenchError("--resume and --overwrite: give one (finish the run in --out, or replace it)")
    check_backend(args.backend, args.address)
    setup, specs, settings = plan(args)
    with hold_folder(out, f"--out {out}"):
        now = state(out)
        if now != "empty" and not (args.resume or args.overwrite):
            raise WorkbenchError(f"--out {out}: holds a {now} rollout; --resume finishes it, --overwrite replaces it")
        if args.overwrite:
            clear(out)
        elif now != "empty":
            compare_settings(out, settings)
        (out / EVAL_INFO).unlink(missing_ok=True)             # only a finished run has one
        write_json(out / SETTINGS, settings)
        done = {e["episode_ix"]: e for e in read_episodes(out)}
        todo = [sp for sp in specs if sp.index not in done]
        runner = Runner(setup)          # the environment's options and the policy checked before any episode
        log = EpisodeLog(out)
        t0 = time.perf_counter()
        bar = tqdm(total=len(specs), initial=len(done), desc=f"rollout {args.policy}", unit="ep", disable=args.quiet)
        try:
            for ep, video in play_all(setup, todo, args.workers, args.backend, args.address, runner):
                if video is not None:
                    _write_video(out, ep["episode_ix"], video, args.video_format)
                done[ep["episode_ix"]] = log.append(ep)
                bar.update(1)
                judged = [e for e in done.values() if e.get("judged", True)]
                if judged:
                    bar.set_postfix(success=f"{100 * sum(e['success'] for e in judged) / len(judged):.0f}%")
        except KeyboardInterrupt:
            raise WorkbenchError(f"interrupted: {len(done)} of {len(specs)} episodes kept in {out}; the same "
                                 "command with --resume finishes the run") from None
        except PolicyFault as exc:
            raise PolicyFault(f"{exc} ({len(done)} of {len(specs)} episodes kept in {out}: --resume goes on "
                              "once the policy is fixed)") from None
        finally:
            bar.close()
            log.close()
            runner.close()
        eval_s = time.perf_counter() - t0
        videos = {i: str(out / VIDEOS / f"eval_episode_{i}.{args.video_format}") for i in sorted(done)
                  if (out / VIDEOS / f"eval_episode_{i}.{args.video_format}").exists()}
        env_task = env_ids()[args.env]
        tasks = (env_task,) if env_task else tuple(TASKS.ordered(sorted({e["task"] for e in done.values()})))
        info = summarise(list(done.values()), eval_s, tasks, args.env, videos)
        info |= {"env": args.env, "policy": args.policy, "workbench": __version__, "settings": settings,
                 "checkpoint": settings["checkpoint"], "dataset": settings["dataset"], "scene": args.scene,
                 "seed": args.seed, "control_hz": setup.env_kwargs["control_hz"],
                 "max_episode_steps": args.max_episode_steps, "perturb": list(args.perturb),
                 "reward_mode": args.reward_mode, "workers": args.workers, "backend": args.backend}
        if any(e.get("seen") for e in done.values()):
            info["seen_in_training"] = sum(bool(e.get("seen")) for e in done.values())
        write_eval_info(out, info, args.device)
    return info


def _write_video(out: Path, index: int, data: bytes, fmt: str) -> None:
    from workbench.jsonio import write_bytes

    (out / VIDEOS).mkdir(exist_ok=True)
    write_bytes(out / VIDEOS / f"eval_episode_{index}.{fmt}", data)


def cmd_rollout(args) -> int:
    info = rollout(args)
    print(format_summary(info))
    print(f"wrote {Path(args.out) / EVAL_INFO}")
    return 0
