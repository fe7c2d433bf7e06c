"""`workbench reproduce --study tasks`: the paper's future work ("multi-task learning for more diverse tasks"),
measured. MSRnet trained on the paper's three tasks and on six (the three and the workbench's add_sugar, stow_spoon
and place_cup, each of which looks like one of the three from the camera), with the same demos a task, and MSRnet
without SSP on six; every model scored on the same held-out scenes of all six tasks: Rea-rate and Pre-rates per
task with intervals, the reasoning branch's confusion matrix, physical success in closed loop, the per-task-mean
floor, and the paired differences (6 against 3 tasks on the three original tasks' demos, SSP against none at 6).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from workbench.analysis.report.markdown import md_table
from workbench.analysis.stats.compare import format_p, mcnemar_exact, paired_counts, paired_difference_ci
from workbench.analysis.studies.bc import RolloutEvaluation, read_json
from workbench.analysis.studies.profile_collections import Collections, StudyData
from workbench.analysis.studies.scheduler import Job, Resources
from workbench.analysis.studies.study import Evaluation, Plan, StudyRun, checkpoint_evaluation, run_study, start_study
from workbench.errors import WorkbenchError
from workbench.jsonio import write_json
from workbench.rates import percent_with_interval as pct
from workbench.rates import rate
from workbench.tasks import PAPER_RADIUS_KEYS, PAPER_TASKS

NEW_TASKS = ("add_sugar", "stow_spoon", "place_cup")
SIX = (*PAPER_TASKS, *NEW_TASKS)
# run -> (variant, the tasks it learns)
RUNS = {"msrnet-3": ("msrnet", PAPER_TASKS), "msrnet-6": ("msrnet", SIX), "msrnet-nossp-6": ("msrnet-nossp", SIX)}
FLOOR = "floor"
EXPERT = "expert"
LABELS = {"msrnet-3": "MSRnet, 3 tasks", "msrnet-6": "MSRnet, 6 tasks", "msrnet-nossp-6": "MSRnet without SSP, 6 tasks",
          FLOOR: "per-task mean (floor)", EXPERT: "expert"}
EVAL = "eval_heldout"
COST = {"msrnet": 1.0, "msrnet-nossp": 1.15}     # a training's time a task (analysis/grid.py's VARIANT_COST)
REA_TARGET = 0.98
PRE_MARGIN = 0.03                                # the 6-task model's Pre-rate(4.5) on the three at most this below


def tasks_data(c: Collections) -> StudyData:
    if not c.tasks.simple:
        raise WorkbenchError("this profile has no task-count study")
    return StudyData(c.tasks, c.tasks_test, c.resolution, tasks=SIX)


@dataclass
class TasksStudy:
    ctx: StudyRun
    tag = "reproduce"

    def plans(self) -> list[Plan]:
        ctx = self.ctx
        settings = {"study": "tasks", **ctx.plan_settings(), "tasks": list(SIX),
                    "runs": {k: [v, list(t)] for k, (v, t) in RUNS.items()}}
        return [Plan(ctx.runs, settings, [ctx.runs / r for r in RUNS] + [ctx.runs / FLOOR, ctx.runs / EXPERT])]

    def jobs(self) -> list[Job]:
        from workbench.train.config import TrainConfig

        ctx = self.ctx
        return [Job(name, TrainConfig(dataset=str(ctx.dataset), out=str(ctx.runs / name), variant=variant, tasks=tasks,
                                      scenes="simple", profile=ctx.profile, seed=ctx.seed, epochs=ctx.epochs),
                    what=f"{LABELS[name]} ({', '.join(tasks)})", cost=COST[variant] * len(tasks))
                for name, (variant, tasks) in RUNS.items()]

    def evaluations(self) -> list[Evaluation | RolloutEvaluation]:
        ctx = self.ctx
        out: list[Evaluation | RolloutEvaluation] = [
            checkpoint_evaluation(ctx.runs / name, ctx.test_dataset, "all", "simple", EVAL,
                                  f"[tasks] scoring {name} on the held-out scenes, in closed loop too", closed_loop=True)
            for name in RUNS]
        out.append(ctx.floor_evaluation(ctx.test_dataset, "all", "simple", ctx.runs / FLOOR, closed_loop=True))
        out.append(RolloutEvaluation(ctx.runs / EXPERT, ["--policy", "expert", "--dataset", str(ctx.test_dataset),
                                                         "--episodes", str(10**6), "--scene", "simple", "--videos", "0",
                                                         "--quiet", "--out", str(ctx.runs / EXPERT)],
                                     "[tasks] rolling out the expert on the held-out scenes"))
        return out

    def report(self, trained: dict[str, float]) -> dict:
        ctx = self.ctx
        results = {name: read_json(ctx.runs / name / EVAL / "results.json") for name in RUNS}
        results[FLOOR] = read_json(ctx.runs / FLOOR / "results.json")
        expert = read_json(ctx.runs / EXPERT / "eval_info.json")
        index = summarise(results, expert, trained, ctx.profile)
        index["wall_s_this_call"] = ctx.elapsed()
        write_json(ctx.runs / "tasks.json", index)
        (ctx.runs / "tasks.md").write_text(format_tasks(index))
        index["wrote"] = [str(plot_confusion(index, ctx.runs / "tasks_confusion.png"))]
        return index


def _flags(samples: list[dict], key) -> dict[str, bool]:
    return {s["demo"]: bool(key(s)) for s in samples}


def _pre(radius: str):
    return lambda s: s["success"][radius]


def _rea(s: dict) -> bool:
    return s.get("pred_task") == s["task"]


def _done(s: dict) -> bool:
    return bool(s.get("closed_loop", {}).get("outcome", {}).get("success"))


def paired(a: list[dict], b: list[dict], key, la: str, lb: str, tasks: tuple[str, ...]) -> dict:
    """A minus B on the demos of `tasks` that both scored (the same held-out file), paired demo for demo."""
    fa = _flags([s for s in a if s["task"] in tasks], key)
    fb = _flags([s for s in b if s["task"] in tasks], key)
    if set(fa) != set(fb):
        raise WorkbenchError(f"{la} and {lb} scored different demos of {', '.join(tasks)}; they cannot be paired")
    demos = sorted(fa)
    xa, xb = [fa[d] for d in demos], [fb[d] for d in demos]
    _, only_a, only_b, _ = paired_counts(xa, xb)
    lo, hi = paired_difference_ci(xa, xb)
    return {"a": la, "b": lb, "tasks": list(tasks), "n": len(demos), "rate_a": sum(xa) / len(demos),
            "rate_b": sum(xb) / len(demos), "diff": (only_a - only_b) / len(demos), "ci95": [lo, hi],
            "b_only_a": only_a, "c_only_b": only_b, "p_mcnemar": mcnemar_exact(only_a, only_b)}


def confusion(samples: list[dict], tasks: tuple[str, ...]) -> list[list[int]]:
    """counts[true][predicted] of the reasoning branch, rows and columns in `tasks`' order."""
    m = [[0] * len(tasks) for _ in tasks]
    for s in samples:
        if s["task"] in tasks and s.get("pred_task") in tasks:
            m[tasks.index(s["task"])][tasks.index(s["pred_task"])] += 1
    return m


def _rates(samples: list[dict], reasoning: bool) -> dict:
    out: dict[str, dict | None] = {f"pre_{k}": rate([s["success"][k] for s in samples]) for k in PAPER_RADIUS_KEYS}
    out["rea"] = rate([_rea(s) for s in samples]) if reasoning else None
    out["done"] = rate([_done(s) for s in samples])
    return out


def summarise(results: dict[str, dict], expert: dict, trained: dict[str, float], profile: str) -> dict:
    """Every model's rates over all its tasks and per task, the confusion matrices, the paired differences and the
    targets; the expert's physical success per task (its ceiling, and the new tasks' target)."""
    rows = []
    for name, res in results.items():
        samples, reasoning = res["samples"], name != FLOOR
        tasks = tuple(t for t in SIX if any(s["task"] == t for s in samples))
        rows.append({"model": name, "task": "all", **_rates(samples, reasoning), "train_s": trained.get(name)})
        if name == "msrnet-6":
            rows.append({"model": name, "task": "original three",
                         **_rates([s for s in samples if s["task"] in PAPER_TASKS], reasoning)})
        for t in tasks:
            rows.append({"model": name, "task": t, **_rates([s for s in samples if s["task"] == t], reasoning)})
    s3, s6, n6 = (results[k]["samples"] for k in ("msrnet-3", "msrnet-6", "msrnet-nossp-6"))
    comparisons = [
        paired(s6, s3, _pre("4.5"), "msrnet-6", "msrnet-3", PAPER_TASKS) | {"what": "Pre-rate(4.5)"},
        paired(s6, s3, _pre("2.25"), "msrnet-6", "msrnet-3", PAPER_TASKS) | {"what": "Pre-rate(2.25)"},
        paired(s6, s3, _rea, "msrnet-6", "msrnet-3", PAPER_TASKS) | {"what": "Rea-rate"},
        paired(s6, s3, _done, "msrnet-6", "msrnet-3", PAPER_TASKS) | {"what": "task done"},
        paired(s6, n6, _pre("4.5"), "msrnet-6", "msrnet-nossp-6", SIX) | {"what": "Pre-rate(4.5)"},
        paired(s6, n6, _rea, "msrnet-6", "msrnet-nossp-6", SIX) | {"what": "Rea-rate"},
        paired(s6, n6, _done, "msrnet-6", "msrnet-nossp-6", SIX) | {"what": "task done"},
        paired(s6, results[FLOOR]["samples"], _pre("4.5"), "msrnet-6", FLOOR, SIX) | {"what": "Pre-rate(4.5)"},
    ]
    experts = {t: rate(expert["per_task"][t]["successes"]) for t in SIX if t in expert["per_task"]}
    rea6 = rate([_rea(s) for s in s6])
    versus = comparisons[0]
    targets = {
        "expert_98_each_new_task": {"rates": {t: experts.get(t) for t in NEW_TASKS},
                                    "met": all(experts.get(t) and experts[t]["rate"] >= REA_TARGET for t in NEW_TASKS)},
        "rea_rate_98_at_6": {"rate": rea6, "met": rea6["rate"] >= REA_TARGET},
        "pre45_original_within_3_points": {"diff": versus["diff"], "ci95": versus["ci95"],
                                           "p_mcnemar": versus["p_mcnemar"], "met": float(versus["diff"]) >= -PRE_MARGIN},
    }
    return {"study": "tasks", "profile": profile, "tasks": list(SIX), "rows": rows, "comparisons": comparisons,
            "confusion": {k: {"tasks": list(SIX), "counts": confusion(results[k]["samples"], SIX)}
                          for k in ("msrnet-6", "msrnet-nossp-6")},
            "expert": {"overall": rate(expert["overall"]["successes"]), "per_task": experts},
            "targets": targets, "train_wall_s": trained}


def _diff(c: dict) -> str:
    lo, hi = c["ci95"]
    return f"{100 * c['diff']:+.1f} [{100 * lo:+.1f}, {100 * hi:+.1f}]"


def format_tasks(index: dict) -> str:
    head = ["model", "tasks scored", "n", "Rea-rate %", "Pre-rate(4.5) %", "Pre-rate(2.25) %", "task done (physics) %"]
    body = [[LABELS[r["model"]], r["task"], str(r["pre_4.5"]["n"]), pct(r["rea"]) if r["rea"] else "-",
             pct(r["pre_4.5"]), pct(r["pre_2.25"]), pct(r["done"])] for r in index["rows"]]
    ex = index["expert"]
    body.append([LABELS[EXPERT], "all", str(ex["overall"]["n"]), "-", "-", "-", pct(ex["overall"])])
    body += [[LABELS[EXPERT], t, str(r["n"]), "-", "-", "-", pct(r)] for t, r in ex["per_task"].items()]
    lines = [f"### MSRnet on 3 and on 6 tasks ({index['profile']} profile), scored on the same held-out simple scenes",
             "", md_table(head, body, "llrrrrr"), "", "Paired differences (A minus B, points [95% CI], exact McNemar):", ""]
    ph = ["A", "B", "on the demos of", "n", "measure", "A %", "B %", "A - B", "McNemar p"]
    pb = [[LABELS[c["a"]], LABELS[c["b"]], "the original three" if tuple(c["tasks"]) == PAPER_TASKS else "all six",
           str(c["n"]), c["what"], f"{100 * c['rate_a']:.1f}", f"{100 * c['rate_b']:.1f}", _diff(c),
           format_p(c["p_mcnemar"])] for c in index["comparisons"]]
    lines += [md_table(ph, pb, "lllrlrrrr"), ""]
    for name, cm in index["confusion"].items():
        tasks = cm["tasks"]
        lines += [f"Reasoning branch of {LABELS[name]}: rows the true task, columns the inferred one", "",
                  md_table(["true \\ inferred", *tasks], [[t, *map(str, row)] for t, row in zip(tasks, cm["counts"])],
                           "l" + "r" * len(tasks)), ""]
    t = index["targets"]
    lines.append("Targets: expert physical success at least 98% on each new task: "
                 + ", ".join(f"{k} {pct(v)}" for k, v in t["expert_98_each_new_task"]["rates"].items())
                 + f" ({'met' if t['expert_98_each_new_task']['met'] else 'not met'}); Rea-rate at 6 tasks at least 98%: "
                 f"{pct(t['rea_rate_98_at_6']['rate'])} ({'met' if t['rea_rate_98_at_6']['met'] else 'not met'}); "
                 "Pre-rate(4.5) on the original three within 3 points of the 3-task model: "
                 f"{_diff(t['pre45_original_within_3_points'])}, p {format_p(t['pre45_original_within_3_points']['p_mcnemar'])} "
                 f"({'met' if t['pre45_original_within_3_points']['met'] else 'not met'}).")
    return "\n".join(lines) + "\n"


def plot_confusion(index: dict, out: Path) -> Path:
    """The reasoning branch's confusion matrices at 6 tasks, each row as shares of its true task."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    items = list(index["confusion"].items())
    fig, axes = plt.subplots(1, len(items), figsize=(5.2 * len(items), 4.6), squeeze=False)
    for ax, (name, cm) in zip(axes[0], items):
        counts = np.asarray(cm["counts"], dtype=float)
        share = counts / np.maximum(counts.sum(axis=1, keepdims=True), 1)
        ax.imshow(share, vmin=0, vmax=1, cmap="Blues")
        ticks = range(len(cm["tasks"]))
        ax.set_xticks(ticks, cm["tasks"], rotation=40, ha="right")
        ax.set_yticks(ticks, cm["tasks"])
        for i in ticks:
            for j in ticks:
                if counts[i, j]:
                    ax.text(j, i, f"{int(counts[i, j])}", ha="center", va="center",
                            color="white" if share[i, j] > 0.5 else "black", fontsize=8)
        ax.set_xlabel("inferred task")
        ax.set_ylabel("true task")
        ax.set_title(LABELS[name])
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


def run_tasks(runs: Path, profile: str, dataset: Path | None = None, test_dataset: Path | None = None, seed: int = 0,
              epochs: int | None = None, workers: int = 1, progress: bool = True, log=print, force: bool = False,
              resources: Resources | None = None) -> dict:
    """Collect (resumably) the six tasks' pair, train the three models, score them and the floor on the held-out
    scenes in closed loop, roll the expert out there; writes tasks.json, tasks.md and tasks_confusion.png."""
    resources = resources or Resources()
    ctx = start_study(runs, profile, tasks_data, dataset, test_dataset, seed, epochs, workers, progress, log, force,
                      resources)
    return run_study(TasksStudy(ctx), resources)
