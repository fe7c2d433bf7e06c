"""`workbench reproduce --study bc`: the paper's Fig. 1 contrast, measured. MSRnet (the task and the goal joints from
the first frame, then the scripted approach) against closed-loop behaviour cloning told the task (Fig. 1's one-hot)
and not told (it must see the task, as MSRnet does), each trained on the same first N demos a task of each scene
type, and every policy rolled out in the Gymnasium environment on the same held-out scenes (each episode reset as
one held-out demo: its seed, task and scene), judged by the task's physical outcome. The expert on the same scenes
is the ceiling. Differences are paired episode for episode (Newcombe's interval, exact McNemar p, compare.py).
"""
from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from workbench.analysis.report.markdown import md_table
from workbench.analysis.report.style import PALETTE, percent_bars
from workbench.analysis.stats.compare import format_p, mcnemar_exact, paired_counts, paired_difference_ci
from workbench.analysis.studies.profile_collections import Collections, StudyData
from workbench.analysis.studies.scheduler import Job, Resources
from workbench.analysis.studies.study import Plan, StudyRun, run_study, start_study
from workbench.errors import WorkbenchError
from workbench.jsonio import write_json
from workbench.rates import percent_with_interval as pct
from workbench.rates import rate
from workbench.tasks import SCENE_TYPES

POLICIES = ("msrnet", "bc", "bc-told")      # the trained policies, each a variant of `workbench train`
CEILING = "expert"                          # the scripted expert on the same scenes
LABELS = {"msrnet": "MSRnet (goal + scripted approach)", "bc": "BC, not told the task", "bc-told": "BC, told the task",
          CEILING: "expert (ceiling)"}
ROLLOUT = "rollout_heldout"                 # a run's folder of its rollout on the held-out scenes
EPISODE_STEPS = {"smoke": 12}               # the smoke profile's episodes are cut short: seconds, for tests
BC_COST = 2.0                               # a BC training's time against MSRnet's at the cpu profile (docs/bc.md)


def read_json(path: Path) -> dict:
    return json.loads(Path(path).read_text())


def bc_data(c: Collections) -> StudyData:
    if not c.bc_counts:
        raise WorkbenchError("this profile has no behaviour-cloning study")
    return StudyData(c.bc, c.bc_test, c.resolution)


def run_name(policy: str, scene: str, count: int) -> str:
    return f"{policy}-{scene}-{count}"


@dataclass(frozen=True)
class RolloutEvaluation:
    """One policy rolled out on the held-out scenes of one scene type, into folder/eval_info.json, made once."""
    folder: Path
    argv: list[str]
    announce: str = ""

    @property
    def path(self) -> Path:
        return self.folder / "eval_info.json"

    def ensure(self, log) -> Path:
        from workbench.envs.rollout import add_rollout_args, rollout

        if not self.path.exists():
            if self.announce:
                log(self.announce)
            parser = argparse.ArgumentParser()
            add_rollout_args(parser)
            rollout(parser.parse_args(self.argv))
        return self.path


@dataclass
class BCStudy:
    ctx: StudyRun
    scenes: tuple[str, ...]
    counts: tuple[int, ...]
    tag = "reproduce"

    def runs(self) -> list[tuple[str, str, int]]:
        return [(p, s, n) for s in self.scenes for n in self.counts for p in POLICIES]

    def plans(self) -> list[Plan]:
        ctx = self.ctx
        settings = {"study": "bc", **ctx.plan_settings(), "scenes": list(self.scenes), "counts": list(self.counts),
                    "episode_steps": self.steps()}
        owned = [ctx.runs / run_name(*r) for r in self.runs()] + [ctx.runs / f"{CEILING}-{s}" for s in self.scenes]
        return [Plan(ctx.runs, settings, owned)]

    def steps(self) -> int:
        from workbench.envs.coffee import MAX_EPISODE_STEPS

        return EPISODE_STEPS.get(self.ctx.profile, MAX_EPISODE_STEPS)

    def jobs(self) -> list[Job]:
        from workbench.train.config import TrainConfig

        ctx = self.ctx
        jobs = []
        for policy, scene, n in self.runs():
            msrnet = policy == "msrnet"
            cfg = TrainConfig(dataset=str(ctx.dataset), out=str(ctx.runs / run_name(policy, scene, n)), variant=policy,
                              scenes=scene, profile=ctx.profile, seed=ctx.seed, demos_per_task=n,
                              epochs=ctx.epochs if msrnet else None)
            jobs.append(Job(run_name(policy, scene, n), cfg, what=f"{LABELS[policy]}, {scene} scenes, {n} demos a task",
                            cost=(1.0 if msrnet else BC_COST) * n))
        return jobs

    def evaluations(self) -> list[RolloutEvaluation]:
        from workbench.envs.rollout import MAX_EPISODES

        ctx = self.ctx        # every held-out demo of the scene; a study killed mid-rollout goes on where it was
        common = ["--dataset", str(ctx.test_dataset), "--episodes", str(MAX_EPISODES), "--videos", "0", "--quiet",
                  "--max-episode-steps", str(self.steps()), "--resume"]
        out = [RolloutEvaluation(ctx.runs / f"{CEILING}-{s}", ["--policy", CEILING, "--scene", s, *common,
                                                                "--out", str(ctx.runs / f"{CEILING}-{s}")],
                                 f"[bc] rolling out the expert on the held-out {s} scenes") for s in self.scenes]
        for policy, scene, n in self.runs():
            run = ctx.runs / run_name(policy, scene, n)
            kind = "msrnet" if policy == "msrnet" else "bc"
            out.append(RolloutEvaluation(run / ROLLOUT, ["--policy", kind, "--checkpoint", str(run / "best.pt"),
                                                         "--scene", scene, *common, "--out", str(run / ROLLOUT)],
                                         f"[bc] rolling out {run.name} on the held-out {scene} scenes"))
        return out

    def rollouts(self) -> dict[tuple[str, str, int | None], dict]:
        ctx = self.ctx
        out: dict[tuple[str, str, int | None], dict] = {
            (CEILING, s, None): read_json(ctx.runs / f"{CEILING}-{s}" / "eval_info.json") for s in self.scenes}
        for policy, scene, n in self.runs():
            out[(policy, scene, n)] = read_json(ctx.runs / run_name(policy, scene, n) / ROLLOUT / "eval_info.json")
        return out

    def report(self, trained: dict[str, float]) -> dict:
        ctx = self.ctx
        rollouts = self.rollouts()                       # every eval_info.json, read once for the table and the figure
        index = summarise(rollouts, self.scenes, self.counts, trained, ctx.profile)
        index["wall_s_this_call"] = ctx.elapsed()
        write_json(ctx.runs / "bc.json", index)
        (ctx.runs / "bc.md").write_text(format_bc(index))
        data = f"the held-out scenes of {Path(ctx.test_dataset).name}"
        index["wrote"] = [str(plot_failures(rollouts, self.scenes, max(self.counts), ctx.runs / "bc_heatmaps.png",
                                            data=data)),
                          str(plot_bc_vs_msrnet(index, ctx.runs / "bc_vs_msrnet.png", data=data))]
        return index


def paired(ea: dict, eb: dict, la: str, lb: str) -> dict:
    """Two rollouts on the same held-out demos, paired episode for episode: A minus B, interval and McNemar p."""
    da = {e["demo"]: e for e in ea["per_episode"]}
    db = {e["demo"]: e for e in eb["per_episode"]}
    if set(da) != set(db) or any(da[d]["task"] != db[d]["task"] for d in da):
        raise WorkbenchError(f"{la} and {lb} were rolled out on different scenes; they cannot be paired")
    demos = sorted(da)
    a, b = [bool(da[d]["success"]) for d in demos], [bool(db[d]["success"]) for d in demos]
    _, only_a, only_b, _ = paired_counts(a, b)
    lo, hi = paired_difference_ci(a, b)
    return {"a": la, "b": lb, "n": len(demos), "diff": (only_a - only_b) / len(demos), "ci95": [lo, hi],
            "b_only_a": only_a, "c_only_b": only_b, "p_mcnemar": mcnemar_exact(only_a, only_b)}


def _success(info: dict) -> dict:
    return rate([e["success"] for e in info["per_episode"]])


def summarise(rollouts: dict, scenes: tuple[str, ...], counts: tuple[int, ...], trained: dict[str, float],
              profile: str) -> dict:
    """Every policy's physical success (overall and per task) on each scene type, its paired difference from
    MSRnet's, BC's from BC-told's, the training times, the policies' own steps per second, and the targets."""
    rows: list[dict] = []
    for scene in scenes:
        ceiling = rollouts[(CEILING, scene, None)]
        rows.append({"policy": CEILING, "scene": scene, "demos_per_task": None, "success": _success(ceiling),
                     "per_task": {t: rate(b["successes"]) for t, b in ceiling["per_task"].items()}})
        for n in counts:
            base = rollouts[("msrnet", scene, n)]
            for policy in POLICIES:
                info = rollouts[(policy, scene, n)]
                row = {"policy": policy, "scene": scene, "demos_per_task": n, "success": _success(info),
                       "per_task": {t: rate(b["successes"]) for t, b in info["per_task"].items()},
                       "train_s": trained.get(run_name(policy, scene, n)),
                       "policy_steps_per_s": info["overall"].get("policy_steps_per_s"),
                       "steps_per_episode": float(np.mean([e["steps"] for e in info["per_episode"]]))}
                if policy != "msrnet":
                    row["vs_msrnet"] = paired(info, base, policy, "msrnet")
                if policy == "bc":
                    row["vs_told"] = paired(info, rollouts[("bc-told", scene, n)], "bc", "bc-told")
                rows.append(row)
    targets = {}
    if "simple" in scenes:
        n = max(counts)
        versus = next(r["vs_msrnet"] for r in rows if r["policy"] == "bc" and r["scene"] == "simple"
                      and r["demos_per_task"] == n)
        bc_rate = next(r["success"]["rate"] for r in rows if r["policy"] == "bc" and r["scene"] == "simple"
                       and r["demos_per_task"] == n)
        # a tie of two policies that do nothing is no success: BC must also do some of the tasks
        targets["bc_reaches_msrnet_simple"] = {"demos_per_task": n, "diff": versus["diff"], "ci95": versus["ci95"],
                                               "p_mcnemar": versus["p_mcnemar"],
                                               "met": versus["diff"] >= 0 and bc_rate > 0}
    bc_times = {k: v for k, v in trained.items() if k.startswith("bc-") and k.endswith(f"-{max(counts)}")}
    if bc_times:
        targets["bc_trains_within_60_min"] = {"wall_s": bc_times, "met": max(bc_times.values()) <= 3600}
    return {"study": "bc", "profile": profile, "scenes": list(scenes), "counts": list(counts), "rows": rows,
            "targets": targets, "train_wall_s": trained}


def _diff(c: dict | None) -> str:
    if c is None:
        return "-"
    lo, hi = c["ci95"]
    return f"{100 * c['diff']:+.1f} [{100 * lo:+.1f}, {100 * hi:+.1f}], p {format_p(c['p_mcnemar'])}"


def format_bc(index: dict) -> str:
    tasks = sorted({t for r in index["rows"] for t in r["per_task"]})
    head = ["scenes", "demos a task", "policy", "task done (physics) %", *[f"{t} %" for t in tasks],
            "minus MSRnet, points [95% CI], McNemar", "not told minus told", "training s", "policy steps/s"]
    body = []
    for r in index["rows"]:
        sps = r.get("policy_steps_per_s")
        body.append([r["scene"], "-" if r["demos_per_task"] is None else str(r["demos_per_task"]), LABELS[r["policy"]],
                     pct(r["success"]), *[pct(r["per_task"].get(t)) for t in tasks], _diff(r.get("vs_msrnet")),
                     _diff(r.get("vs_told")), "-" if r.get("train_s") is None else f"{r['train_s']:.0f}",
                     "-" if sps is None else f"{sps:.0f}"])
    n = index["rows"][0]["success"]["n"] if index["rows"] else 0
    lines = [f"### Behaviour cloning against MSRnet ({index['profile']} profile): every policy rolled out on the same "
             f"held-out scenes (n = {n} a scene type), judged by the physical outcome", "",
             md_table(head, body, "lrl" + "r" * (len(head) - 3)), ""]
    t = index["targets"].get("bc_reaches_msrnet_simple")
    if t:
        lines.append(f"Target: BC not told the task at least MSRnet's success on simple scenes at {t['demos_per_task']} "
                     f"demos a task: {_diff(t)} ({'met' if t['met'] else 'not met'}).")
    t = index["targets"].get("bc_trains_within_60_min")
    if t:
        worst = max(t["wall_s"].values())
        lines.append(f"Target: BC trains within 60 minutes at that count: the longest took {worst / 60:.1f} min "
                     f"({'met' if t['met'] else 'not met'}).")
    return "\n".join(lines) + "\n"


def plot_failures(rollouts: dict, scenes: tuple[str, ...], count: int, out: Path, cells: int = 5,
                  data: str = "") -> Path:
    """Where each policy fails over the table: a panel per policy (columns) and scene type (rows), cells coloured by
    physical success at the held-out demos' targets, red dots the episodes not done. The panels show no camera, so
    each is zoomed to its grid (the cells fill it), with axis labels on the outer panels only."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.layout_engine import ConstrainedLayoutEngine

    from workbench.analysis.report.heatmap import draw_panel, fit_counts

    cols = [CEILING, *POLICIES]
    spaced = ConstrainedLayoutEngine(w_pad=0.08, h_pad=0.08, wspace=0.04, hspace=0.06)     # room between panels
    fig, axes = plt.subplots(len(scenes), len(cols), figsize=(4.4 * len(cols), 2.4 * len(scenes) + 0.9), squeeze=False,
                             layout=spaced)
    im = None
    for i, scene in enumerate(scenes):
        for j, policy in enumerate(cols):
            info = rollouts[(policy, scene, None if policy == CEILING else count)]
            samples = [{"target_xyz": e["target_xyz"], "success": {"done": e["success"]}} for e in info["per_episode"]]
            r = _success(info)
            title = f"{LABELS[policy]}, {scene}\ntask done {100 * r['rate']:.1f}% (n={r['n']})"
            im = draw_panel(axes[i][j], samples, "done", cells, [], title, arrows=False, zoom=True,
                            labels=(i == len(scenes) - 1, j == 0))
    if im is not None:
        fig.colorbar(im, ax=axes.ravel().tolist(), shrink=0.8, aspect=30, label="task done in the cell")
    on = f" on {data}" if data else " on the held-out scenes"
    fig.suptitle(f"Where each policy fails in closed loop, {count} demos a task{on}\n"
                 "k/n: tasks done of the cell's episodes; red dots: tasks not done", fontsize=11)
    fit_counts(fig, cells)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


POLICY_COLOURS = dict(zip(("msrnet", "bc", "bc-told"), PALETTE))


def _success_series(index: dict, policy: str, scene: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A policy's task-done % at each count of one scene type, and the 95% interval's distances below and above."""
    rows = {r["demos_per_task"]: r["success"] for r in index["rows"] if r["policy"] == policy and r["scene"] == scene}
    return percent_bars([rows.get(n) for n in index["counts"]])


def plot_bc_vs_msrnet(index: dict, out: Path, data: str = "") -> Path:
    """Each policy's physical success against the demos a task it trained on, a panel per scene type, with 95%
    Wilson intervals and the expert's ceiling: the numbers of bc.md as a figure (bc.json's `index`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenes, counts = index["scenes"], index["counts"]
    fig, axes = plt.subplots(1, len(scenes), figsize=(5.2 * len(scenes), 4.2), squeeze=False, layout="constrained",
                             sharey=True)
    x = np.arange(len(counts), dtype=float)
    for ax, scene in zip(axes[0], scenes):
        for k, policy in enumerate(POLICIES):
            y, below, above = _success_series(index, policy, scene)
            ax.errorbar(x + (k - 1) * 0.08, y, yerr=[below, above], marker="o", capsize=3, color=POLICY_COLOURS[policy],
                        label=LABELS[policy])
        ceiling = next((r["success"] for r in index["rows"] if r["policy"] == CEILING and r["scene"] == scene), None)
        if ceiling and ceiling["rate"] is not None:
            ax.axhline(100 * ceiling["rate"], color="k", ls="--", lw=1, label=LABELS[CEILING])
        n = next((r["success"]["n"] for r in index["rows"] if r["scene"] == scene), 0)
        ax.set_title(f"{scene} scenes (n = {n} episodes a policy)", fontsize=10)
        ax.set_xticks(x, [str(c) for c in counts])
        ax.set_xlim(-0.5, len(counts) - 0.5)
        ax.set_ylim(0, 108)
        ax.set_xlabel("demos a task in training")
        ax.grid(axis="y", alpha=0.3)
    axes[0][0].set_ylabel("task done (physics) %, 95% interval")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels), fontsize=8)
    fig.suptitle(f"Behaviour cloning against MSRnet ({index['profile']} profile): task done in closed loop\n"
                 f"on {data or 'the held-out scenes'}", fontsize=10)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def run_bc(runs: Path, profile: str, dataset: Path | None = None, test_dataset: Path | None = None, seed: int = 0,
           epochs: int | None = None, workers: int = 1, progress: bool = True, log=print, force: bool = False,
           resources: Resources | None = None, scenes: tuple[str, ...] = SCENE_TYPES,
           counts: tuple[int, ...] | None = None) -> dict:
    """Collect (resumably) the study's pair, train MSRnet, BC and BC-told at each count on each scene type, roll
    every one out on the held-out scenes; writes bc.json, bc.md, bc_heatmaps.png and bc_vs_msrnet.png."""
    from workbench.analysis.studies.profile_collections import COLLECT

    resources = resources or Resources()
    counts = tuple(counts or COLLECT[profile].bc_counts)
    if not counts:
        raise WorkbenchError(f"the {profile} profile has no behaviour-cloning study; give --counts")
    bad = [s for s in scenes if s not in SCENE_TYPES]
    if bad or not scenes:
        raise WorkbenchError(f"--scenes {', '.join(scenes)}: choose from {', '.join(SCENE_TYPES)}")
    ctx = start_study(runs, profile, bc_data, dataset, test_dataset, seed, epochs, workers, progress, log, force,
                      resources)
    return run_study(BCStudy(ctx, tuple(scenes), counts), resources)
