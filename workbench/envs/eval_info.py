"""What a rollout writes in its --out, and how a killed one is finished.

- `rollout.json`: the run's settings, first; `--resume` refuses a command that differs from them, naming what.
- `episodes.jsonl`: one finished episode a line, appended and flushed as it ends, in the order episodes finish; a
  line cut short by a kill is dropped on resume.
- `eval_info.json`: written from episodes.jsonl once every episode is in, in the shape of LeRobot's `lerobot-eval`
  (per_task as a list of {task_group, task_id, metrics}, per_group, overall with n_success and pc_success_ci95),
  our own keys beside (per_episode with seed, scene and outcome; the settings; the workbench version; the machine,
  which --resume never compares). It exists only for a finished run: a run that starts removes the one before it.
An episode that cannot be judged (a pour without water) is counted apart (`n_not_judged`) and left out of
pc_success; a non-finite figure is stored as null and the episode flagged (`non_finite`), never lost.
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

from workbench.atomic import write_text
from workbench.errors import WorkbenchError
from workbench.jsonio import write_json
from workbench.machine import machine_record
from workbench.rates import wilson

SETTINGS, EPISODES, EVAL_INFO, VIDEOS = "rollout.json", "episodes.jsonl", "eval_info.json", "videos"
OURS = (SETTINGS, EPISODES, EVAL_INFO, VIDEOS)


def finite(obj: Any, path: str = "") -> tuple[Any, list[str]]:
    """`obj` with every non-finite float as None, and where they were."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None, [path or "."]
    if isinstance(obj, dict):
        out, bad = {}, []
        for k, v in obj.items():
            out[k], b = finite(v, f"{path}.{k}" if path else str(k))
            bad += b
        return out, bad
    if isinstance(obj, (list, tuple)):
        pairs = [finite(v, f"{path}[{i}]") for i, v in enumerate(obj)]
        return [p[0] for p in pairs], [b for p in pairs for b in p[1]]
    return obj, []


# --- the folder ------------------------------------------------------------------------------------------------
def state(out: Path) -> str:
    """"empty", "partial" (settings or episodes, no eval_info) or "finished"."""
    if (out / EVAL_INFO).exists():
        return "finished"
    return "partial" if (out / SETTINGS).exists() or (out / EPISODES).exists() else "empty"


def clear(out: Path) -> None:
    """Remove a run's own files (--overwrite), nothing else of the folder."""
    import shutil

    for name in OURS:
        p = out / name
        if p.is_dir():
            shutil.rmtree(p)
        elif p.exists():
            p.unlink()


def compare_settings(out: Path, settings: dict) -> None:
    """--resume of a run made with other settings is refused, naming the first that differ."""
    try:
        before = json.loads((out / SETTINGS).read_text())
    except (OSError, json.JSONDecodeError):
        raise WorkbenchError(f"{out / SETTINGS}: missing or corrupt: this folder's run cannot be resumed "
                             "(--overwrite starts it again)") from None
    differ = [k for k in sorted(set(before) | set(settings)) if before.get(k) != settings.get(k)]
    if differ:
        k = differ[0]
        raise WorkbenchError(f"--resume: this run was made with {k}={before.get(k)!r}, this command gives "
                             f"{settings.get(k)!r}" + (f" (and {len(differ) - 1} more)" if len(differ) > 1 else "")
                             + "; run the same command, or --overwrite")


def read_episodes(out: Path) -> list[dict]:
    """The finished episodes (a last line cut short by a kill dropped, the file rewritten without it)."""
    path = out / EPISODES
    if not path.exists():
        return []
    lines = path.read_text().splitlines(keepends=True)
    eps: list[dict] = []
    for i, line in enumerate(lines):
        try:
            eps.append(json.loads(line))
        except json.JSONDecodeError:
            if i < len(lines) - 1 or line.endswith("\n"):
                raise WorkbenchError(f"{path}: line {i + 1} is corrupt (not a kill's cut line); --overwrite starts "
                                     "the run again") from None
            write_text(path, "".join(lines[:i]))
    return eps


class EpisodeLog:
    """episodes.jsonl, open for appending: each episode written whole and flushed to the disk as it ends."""

    def __init__(self, out: Path):
        self.f = open(out / EPISODES, "a")

    def append(self, ep: dict) -> dict:
        ep, bad = finite(ep)
        if bad:
            ep["non_finite"] = bad
        self.f.write(json.dumps(ep, allow_nan=False) + "\n")
        self.f.flush()
        os.fsync(self.f.fileno())
        return ep

    def close(self) -> None:
        self.f.close()


# --- the summary -------------------------------------------------------------------------------------------------
def _rate(eps: list[dict]) -> dict[str, Any]:
    judged = [e for e in eps if e.get("judged", True)]
    k, n = sum(bool(e["success"]) for e in judged), len(judged)
    lo, hi = wilson(k, n) if n else (None, None)
    return {"n_episodes": len(eps), "n_judged": n, "n_not_judged": len(eps) - n, "n_success": k,
            "pc_success": 100.0 * k / n if n else None,
            "pc_success_ci95": [100.0 * lo, 100.0 * hi] if n and lo is not None and hi is not None else None}


def _mean(values: list) -> float | None:
    vals = [v for v in values if v is not None]
    return float(sum(vals) / len(vals)) if vals else None


def summarise(episodes: list[dict], eval_s: float, env_tasks: tuple[str, ...], env_id: str,
              video_paths: dict[int, str]) -> dict[str, Any]:
    """lerobot-eval's shape: per_task (one entry a task: task_group the environment, task_id the task's place in
    it), per_group, overall; and per_episode, ours."""
    eps = sorted(episodes, key=lambda e: e["episode_ix"])
    group = env_id.split("/")[-1]
    per_task = []
    for t in [t for t in env_tasks if any(e["task"] == t for e in eps)]:
        mine = [e for e in eps if e["task"] == t]
        per_task.append({"task_group": group, "task_id": env_tasks.index(t), "task": t,
                         "metrics": {"sum_rewards": [e["sum_reward"] for e in mine],
                                     "max_rewards": [e["max_reward"] for e in mine],
                                     "successes": [e["success"] if e.get("judged", True) else None for e in mine],
                                     "video_paths": [video_paths[e["episode_ix"]] for e in mine
                                                     if e["episode_ix"] in video_paths]}} | _rate(mine))
    rewards = {"avg_sum_reward": _mean([e["sum_reward"] for e in eps]),
               "avg_max_reward": _mean([e["max_reward"] for e in eps])}
    group_rate = _rate(eps) | rewards                   # one group (the environment): the overall's counts
    overall = group_rate | {"eval_s": eval_s, "eval_ep_s": eval_s / max(1, len(eps)),
                            "video_paths": [video_paths[i] for i in sorted(video_paths)]}
    act_s, steps = sum(e.get("act_s") or 0.0 for e in eps), sum(e["steps"] for e in eps)
    overall["policy_steps_per_s"] = steps / act_s if act_s > 0 else None
    return {"per_episode": [{k: v for k, v in e.items() if k != "act_s"} for e in eps], "per_task": per_task,
            "per_group": {group: group_rate},
            "overall": overall}


def write_eval_info(out: Path, info: dict, device: str | None = None) -> Path:
    """eval_info.json, recording (in `info` too) the machine it ran on unless `info` does: workbench/machine.py, with
    `device` the policy's."""
    if "machine" not in info:
        info["machine"] = machine_record(device)
    info, bad = finite(info)
    if bad:
        info["non_finite"] = bad
    return write_json(out / EVAL_INFO, info)


def format_summary(info: dict) -> str:
    o = info["overall"]
    lines = [f"{info['policy']} in {info['env']}: {o['n_episodes']} episodes, {o['eval_ep_s']:.2f} s an episode"]
    for t in info["per_task"]:
        lines.append(_line(t["task"], t))
    lines.append(_line("overall", o))
    if o["n_not_judged"]:
        lines.append(f"  {o['n_not_judged']} episode(s) not judged (e.g. a pour without water): left out of the rates")
    return "\n".join(lines)


def _line(name: str, b: dict) -> str:
    if b["pc_success"] is None:
        return f"  {name:11s} task done     -   (none judged)  n={b['n_episodes']}"
    lo, hi = b["pc_success_ci95"]
    return f"  {name:11s} task done {b['pc_success']:5.1f}%  [{lo:.1f}, {hi:.1f}]  n={b['n_judged']}"
