"""`workbench reproduce --study robustness`: how far MSRnet carries when the light, the colours, the camera, the
clutter, the background or the sensor change, and whether domain randomisation holds it up.

MSRnet is trained twice on the same demos (the same seed: the same scenes, poses and labels): once on the clean
collection, once on its randomised twin (`collect --randomise all`: every factor drawn per demo from its training
ranges, at render time, so the pictures are the renderer's own, not an image-space imitation). The held-out set is
collected clean and once under each factor and under all of them together (`collect --perturb`, the held-out
ranges), each a twin of the clean one: the same scenes demo for demo, checked here before anything is scored. So
each drop from clean is a paired difference, demo for demo, with its interval and exact McNemar p (compare.py).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path

import numpy as np

from workbench.analysis.eval.results import load_results
from workbench.analysis.report.markdown import md_table
from workbench.analysis.report.style import PALETTE, percent_bars
from workbench.analysis.stats.compare import compare, format_p
from workbench.analysis.studies.profile_collections import Collections, StudyData
from workbench.analysis.studies.scheduler import Job, Resources
from workbench.analysis.studies.study import Evaluation, Plan, StudyRun, checkpoint_evaluation, run_study, start_study
from workbench.errors import WorkbenchError
from workbench.jsonio import write_json
from workbench.perturb import ALL, FACTORS, describe
from workbench.rates import percent_with_interval as pct
from workbench.recorders.meta import dataset_fingerprint
from workbench.tasks import PAPER_RADIUS_KEYS

CLEAN = "clean"
TEST_SETS = (CLEAN, *FACTORS, ALL)          # the held-out set clean, under each factor alone, under all of them
MODELS = ("plain", "randomised")            # trained on the clean collection, and on its randomised twin
EVAL = "eval_{}"                            # a model's folder of its results on one test set
TARGET_SHARE = 1 / 3                        # the randomised model's drop at most this share of the plain one's
CLEAN_WITHIN = 0.02                         # and on clean within this of it
EVERY = tuple((f, 1.0) for f in FACTORS)    # the default randomisation: every factor at its full range


def planned(factors: tuple[tuple[str, float], ...]) -> list:
    """How plan.json records a randomisation: factor names alone at full level (as before levels), else pairs."""
    return [n if lv == 1 else [n, lv] for n, lv in factors]


def robustness_data(c: Collections) -> StudyData:
    return StudyData(c.robustness, c.robustness_test, c.resolution)


def twin_path(runs: Path, key: str) -> Path:
    """Where the study keeps a held-out twin (key: a factor or all) or the randomised training set."""
    return runs / ("cm-randomised.hdf5" if key == "randomised" else f"test-{key}.hdf5")


def collect_twins(runs: Path, dataset: Path, test_dataset: Path, workers: int, progress: bool, log,
                  randomise: tuple[tuple[str, float], ...] = EVERY) -> dict[str, Path]:
    """The randomised training twin (its `randomise` factors drawn per demo) and the perturbed held-out twins, each
    from its clean file's own job (so the twins of a given collection are its twins); a collection already made is
    not made again."""
    from workbench.collect import collect

    train, test = _job(dataset), _job(test_dataset)
    for path, cfg in ((dataset, train), (test_dataset, test)):
        if cfg.perturb or cfg.randomise:
            raise WorkbenchError(f"{path}: already perturbed or randomised; the study wants a clean collection")
    out = {"randomised": (replace(train, randomise=tuple(randomise)), twin_path(runs, "randomised"))}
    for key in (*FACTORS, ALL):
        factors = FACTORS if key == ALL else (key,)
        out[key] = (replace(test, perturb=tuple((f, 1.0) for f in factors)), twin_path(runs, key))
    for key, (cfg, path) in out.items():
        if not path.exists():
            log(f"[robustness] collecting {path.name} "
                f"({'randomised: ' + describe(randomise) if key == 'randomised' else key})")
            collect(cfg, path, workers, progress=progress)
    return {key: path for key, (_, path) in out.items()}


def _job(path: Path):
    """The collection config a file was made with, read from its header (a damaged one is named in one line)."""
    from workbench.collect import config_from_header
    from workbench.recorders.meta import DatasetMeta

    return config_from_header(DatasetMeta.read(path).head)


def check_twins(clean: Path, other: Path) -> None:
    """Refuse, in one line, a file that is not its clean one's twin: the same job (tasks, counts, seed, recording)
    and the same demos with the same seeds and tasks; only the drawn factors may differ."""
    from workbench.recorders.reading import open_dataset

    if replace(_job(other), perturb=(), randomise=()) != _job(clean):
        raise WorkbenchError(f"{other} is not a twin of {clean}: collected by another job")
    with open_dataset(clean) as a, open_dataset(other) as b:
        for name in a["data"]:
            if name not in b["data"]:
                raise WorkbenchError(f"{other} is not a twin of {clean}: it lacks {name}")
            ga, gb = a["data"][name].attrs, b["data"][name].attrs
            if (int(ga["seed"]), int(ga["task"])) != (int(gb["seed"]), int(gb["task"])):
                raise WorkbenchError(f"{other} is not a twin of {clean}: {name} holds another scene")


@dataclass
class RobustnessStudy:
    """Two MSRnets (plain, randomised) scored on the clean held-out set and on each perturbed twin."""
    ctx: StudyRun
    twins: dict[str, Path]           # "randomised" -> the training twin; a factor (or all) -> its held-out twin
    closed_loop: bool = False
    randomise: tuple[tuple[str, float], ...] = ()   # (factor, level) its training twin draws (default: every one)
    tag = "reproduce"

    @cached_property
    def tests(self) -> dict[str, Path]:
        return {CLEAN: self.ctx.test_dataset} | {k: self.twins[k] for k in TEST_SETS[1:]}

    def train_set(self, model: str) -> Path:
        return self.ctx.dataset if model == "plain" else self.twins["randomised"]

    def plans(self) -> list[Plan]:
        ctx = self.ctx
        settings = {"study": "robustness", **ctx.plan_settings(), "closed_loop": self.closed_loop,
                    "randomise": planned(self.randomise or EVERY),
                    "randomised": dataset_fingerprint(self.twins["randomised"]),
                    "test_sets": {k: dataset_fingerprint(p) for k, p in self.tests.items()}}
        return [Plan(ctx.runs, settings, [ctx.runs / m for m in MODELS])]

    def jobs(self) -> list[Job]:
        from workbench.train.config import TrainConfig

        ctx = self.ctx
        return [Job(m, TrainConfig(dataset=str(self.train_set(m)), out=str(ctx.runs / m), scenes="simple",
                                   profile=ctx.profile, seed=ctx.seed, epochs=ctx.epochs),
                    what=f"{m} (MSRnet, simple scenes" + (f", randomised: {describe(self.randomise or EVERY)})"
                                                          if m == "randomised" else ")"))
                for m in MODELS]

    def evaluations(self) -> list[Evaluation]:
        ctx = self.ctx
        return [checkpoint_evaluation(ctx.runs / m, path, "all", "simple", EVAL.format(key),
                                      f"[robustness] evaluating {m} on {key}", self.closed_loop)
                for m in MODELS for key, path in self.tests.items()] + [
            ctx.floor_evaluation(ctx.test_dataset, "all", "simple", ctx.runs / "floor" / EVAL.format(CLEAN))]

    def results(self) -> dict[str, dict[str, dict]]:
        return {m: {k: load_results(self.ctx.runs / m / EVAL.format(k) / "results.json") for k in TEST_SETS}
                for m in MODELS}

    def report(self, trained: dict[str, float]) -> dict:
        ctx = self.ctx
        floor = load_results(ctx.runs / "floor" / EVAL.format(CLEAN) / "results.json")
        index = summarise(self.results(), floor, ctx.profile, self.tests, self.twins["randomised"], trained)
        index["randomise"] = [[n, lv] for n, lv in self.randomise or EVERY]
        index["wall_s_this_call"] = ctx.elapsed()
        write_json(ctx.runs / "robustness.json", index)
        (ctx.runs / "robustness.md").write_text(format_robustness(index))
        index["wrote"] = [str(plot_drops(index, ctx.runs / "robustness.png")),
                          str(contact_sheet(self.tests, ctx.runs / "robustness_sheet.png"))]
        return index


def _rates(r: dict) -> dict:
    out = {"pre_rate": {k: r["overall"]["pre_rate"][k] for k in PAPER_RADIUS_KEYS}}
    if "task_done" in r["overall"]:
        out["task_done"] = r["overall"]["task_done"]
    return out


def summarise(results: dict[str, dict[str, dict]], floor: dict, profile: str, tests: dict[str, Path],
              randomised: Path, trained: dict[str, float] | None = None) -> dict:
    """Every model's rates on every test set, its drop from clean (paired, twin for twin), the randomised model
    against the plain one on each set (paired: the same file), and the study's targets read off them."""
    rows, drops = [], {}
    for m in MODELS:
        clean = results[m][CLEAN]
        for key in TEST_SETS:
            r = results[m][key]
            row = {"model": m, "test_set": key, "n": len(r["samples"]), **_rates(r)}
            if key != CLEAN:
                # clean minus perturbed: a positive drop is a loss
                row["drop"] = {k: compare(clean, r, k, f"{m} on clean", f"{m} on {key}", twins=True)
                               for k in PAPER_RADIUS_KEYS}
                drops[m, key] = row["drop"]
            rows.append(row)
    versus = {key: {k: compare(results["randomised"][key], results["plain"][key], k, "randomised", "plain")
                    for k in PAPER_RADIUS_KEYS} for key in TEST_SETS}
    strict, loose = PAPER_RADIUS_KEYS[-1], PAPER_RADIUS_KEYS[0]
    clean_gap = versus[CLEAN][loose]["diff"]
    holds = abs(clean_gap) <= CLEAN_WITHIN
    targets = []
    for key in TEST_SETS[1:]:
        plain, rand = drops["plain", key][loose]["diff"], drops["randomised", key][loose]["diff"]
        small = rand <= TARGET_SHARE * max(plain, 0.0) or rand <= 0
        # a model that learnt nothing drops nothing: a small drop counts only from a model that holds on clean scenes
        targets.append({"test_set": key, "plain_drop": plain, "randomised_drop": rand,
                        "share": (rand / plain) if plain > 0 else None, "small_drop": small, "met": small and holds})
    return {"study": "robustness", "profile": profile, "tests": {k: str(p) for k, p in tests.items()},
            "randomised_train_set": str(randomised), "rows": rows, "versus": versus, "targets": targets,
            "clean_gap": {"diff": clean_gap, "met": holds},
            "floor": {k: floor["overall"]["pre_rate"][k] for k in PAPER_RADIUS_KEYS},
            "train_wall_s": trained or {}, "radii": [loose, strict]}


def _drop(c: dict) -> str:
    lo, hi = c["ci95"]
    return f"{100 * c['diff']:+.1f} [{100 * lo:+.1f}, {100 * hi:+.1f}], p {format_p(c['p_mcnemar'])}"


def format_robustness(index: dict) -> str:
    loose, strict = index["radii"]
    rows = index["rows"]
    n = rows[0]["n"] if rows else 0
    done = any("task_done" in r for r in rows)
    head = ["model", "test set", f"Pre-rate({loose}) %", f"Pre-rate({strict}) %",
            f"drop from clean ({loose}), points [95% CI], McNemar", f"drop from clean ({strict})"] + (
        ["task done (physics) %"] if done else [])
    body = []
    for r in rows:
        cells = [r["model"], r["test_set"], pct(r["pre_rate"][loose]), pct(r["pre_rate"][strict]),
                 _drop(r["drop"][loose]) if "drop" in r else "-", _drop(r["drop"][strict]) if "drop" in r else "-"]
        body.append(cells + ([pct(r.get("task_done"))] if done else []))
    fl = index["floor"]
    body.append(["per-task-mean floor", CLEAN, pct(fl[loose]), pct(fl[strict]), "-", "-"] + (["-"] if done else []))
    summary = [[t["test_set"], f"{100 * t['plain_drop']:+.1f}", f"{100 * t['randomised_drop']:+.1f}",
                "-" if t["share"] is None else f"{t['share']:.2f}",
                "met" if t["met"] else ("not met: the randomised model does not hold on clean scenes"
                                        if t.get("small_drop") else "not met")]
               for t in index["targets"]]
    vs = [[key, *(f"{100 * c['rate_a']:.1f} vs {100 * c['rate_b']:.1f}: {_drop(c)}"
                  for c in (index["versus"][key][k] for k in (loose, strict)))] for key in index["versus"]]
    gap = index["clean_gap"]
    drawn = tuple((n, float(lv)) for n, lv in index.get("randomise") or EVERY)
    lines = [f"### Robustness: MSRnet ({index['profile']} profile), simple scenes, the held-out set clean and under "
             f"each factor (n = {n} a set, the same scenes in every set)", "",
             f"plain: trained on the clean collection; randomised: on its twin with "
             f"{'every factor' if drawn == EVERY else describe(drawn)} drawn per demo.", "",
             "Drop from clean: the model's rate on the clean set minus its rate on the perturbed twin, paired demo for "
             "demo (positive: a loss).", "", md_table(head, body, "llrrrr" + ("r" if done else "")), "",
             f"The target: the randomised model's drop at Pre-rate({loose}) at most a third of the plain model's, on "
             f"every factor; on the clean set within {100 * CLEAN_WITHIN:.0f} points of the plain model "
             f"(randomised minus plain: {100 * gap['diff']:+.1f}, {'met' if gap['met'] else 'not met'}).", "",
             md_table(["test set", f"plain drop ({loose}), points", "randomised drop", "share", "target"], summary,
                      "lrrrl"), "",
             "The randomised model against the plain one on each set (the same demos: randomised minus plain):", "",
             md_table(["test set", f"Pre-rate({loose}) %", f"Pre-rate({strict}) %"], vs)]
    return "\n".join(lines) + "\n"


MODEL_COLOURS = PALETTE


def model_label(index: dict, model: str) -> str:
    """A model's name in the figure: what its training drew (the study's two models; a merged one keeps its own)."""
    if model == "plain":
        return "plain (trained clean)"
    if model == "randomised":
        drawn = tuple((n, float(lv)) for n, lv in index.get("randomise") or EVERY)
        return f"randomised: {'every factor' if drawn == EVERY else describe(drawn)}"
    return model


def _cell(rows: dict, key: str, radius: str, what: str) -> tuple[float, float, float]:
    """(value, below, above) in %/points of one model's rate ("pre_rate") or drop ("drop") on one set; NaN where the
    index has none (no bar), NaN errors where it has no interval (no error bar)."""
    v = (rows.get(key) or {}).get(what, {}).get(radius)
    mid, below, above = percent_bars([v], "rate" if what == "pre_rate" else "diff")
    return float(mid[0]), float(below[0]), float(above[0])


def _bars(ax, keys: list[str], rows: dict, radius: str, what: str, offset: float, width: float, colour: str,
          label: str) -> np.ndarray:
    """One model's bars over `keys` (rates or drops) with their 95% intervals; its values, in %."""
    vals = np.array([_cell(rows, k, radius, what) for k in keys]).reshape(len(keys), 3)
    ax.bar(np.arange(len(keys)) + offset, vals[:, 0], width, yerr=[vals[:, 1], vals[:, 2]], capsize=2, color=colour,
           label=label)
    return vals[:, 0]


def _model_rows(index: dict) -> dict[str, dict[str, dict]]:
    """model -> test set -> its row, models in the index's order."""
    out: dict[str, dict[str, dict]] = {}
    for r in index["rows"]:
        out.setdefault(r["model"], {})[r["test_set"]] = r
    return out


def _robustness_row(axes, index: dict, radius: str) -> None:
    """One radius: each model's rate on every set beside its own clean rate (dashed, its colour) and the floor
    (black), and its drop from clean beside the drop that would take it to the floor (dotted, its colour)."""
    left, right = axes
    models = _model_rows(index)
    width = 0.8 / len(models)
    floor = 100 * index["floor"][radius]["rate"]
    drops = list(TEST_SETS[1:])
    for i, (m, rows) in enumerate(models.items()):
        colour, off = MODEL_COLOURS[i % len(MODEL_COLOURS)], (i - (len(models) - 1) / 2) * width
        rates = _bars(left, list(TEST_SETS), rows, radius, "pre_rate", off, width, colour, model_label(index, m))
        _bars(right, drops, rows, radius, "drop", off, width, colour, model_label(index, m))
        if np.isfinite(rates[0]):
            left.axhline(rates[0], color=colour, ls="--", lw=1.0)
            right.axhline(rates[0] - floor, color=colour, ls=":", lw=1.2)
    left.axhline(floor, color="k", ls="-", lw=1.2, label="per-task-mean floor (black)")
    left.annotate(f"floor\n{floor:.1f}%", (1.0, floor), xycoords=("axes fraction", "data"), xytext=(3, 0),
                  textcoords="offset points", ha="left", va="center", fontsize=7)      # outside: on no bar
    left.plot([], [], color="#555", ls="--", lw=1.0, label="dashed: the model's own clean rate")
    left.plot([], [], color="#555", ls=":", lw=1.2, label="dotted (right): clean minus floor, a drop to the floor")
    left.set_xticks(np.arange(len(TEST_SETS)), TEST_SETS, rotation=30)
    left.set_ylabel(f"Pre-rate({radius} cm) %")
    left.set_ylim(0, 105)
    left.set_title(f"Pre-rate({radius} cm) on each held-out set (the same scenes), 95% interval", fontsize=9)
    right.axhline(0, color="k", lw=0.6)
    right.set_xticks(np.arange(len(drops)), drops, rotation=30)
    right.set_ylabel("drop from clean, points")
    right.set_title(f"drop from clean at {radius} cm, paired demo for demo (95% interval)", fontsize=9)
    for ax in axes:
        ax.grid(axis="y", alpha=0.3)


def plot_drops(index: dict, out: Path, data: str | None = None, note: str | None = None) -> Path:
    """Every model's Pre-rate on every set and its drop from clean at each radius (a row each), with 95% intervals,
    each model's clean level and the floor drawn, so a model at the floor (which has nothing to drop) shows as one."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    radii = index["radii"]
    fig, axes = plt.subplots(len(radii), 2, figsize=(14, 3.9 * len(radii) + 1.0), squeeze=False, layout="constrained",
                             gridspec_kw={"width_ratios": [len(TEST_SETS), len(TEST_SETS) - 1]})
    for row, radius in enumerate(radii):
        _robustness_row(axes[row], index, radius)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=min(4, len(labels)), fontsize=8)
    n = index["rows"][0]["n"] if index["rows"] else 0
    where = data or f"the held-out set {Path(str(index.get('tests', {}).get(CLEAN, 'test'))).name}"
    fig.suptitle(f"Robustness: MSRnet ({index['profile']} profile) on {where}, clean and under each factor "
                 f"(n = {n} a set)" + (f"\n{note}" if note else ""), fontsize=10)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def contact_sheet(tests: dict[str, Path], out: Path, per_task: int = 1) -> Path:
    """One scene a task (a row) under each test set's factors (a column): the first frame each set recorded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from workbench.recorders.reading import open_dataset

    with open_dataset(tests[CLEAN]) as f:
        picks: list[str] = []
        seen: dict[str, int] = {}
        for name in sorted(f["data"], key=lambda s: int(s.split("_")[1])):
            task = str(f["data"][name].attrs["task_name"])
            if seen.get(task, 0) < per_task:
                seen[task] = seen.get(task, 0) + 1
                picks.append(name)
    fig, axes = plt.subplots(len(picks), len(tests), figsize=(1.6 * len(tests), 1.3 * len(picks)), squeeze=False)
    for j, (key, path) in enumerate(tests.items()):
        with open_dataset(path) as f:
            for i, name in enumerate(picks):
                ax = axes[i][j]
                ax.imshow(f["data"][name]["obs/agentview_image"][0])
                ax.set_xticks([])
                ax.set_yticks([])
                if i == 0:
                    ax.set_title(key, fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def run_robustness(runs: Path, profile: str, dataset: Path | None = None, test_dataset: Path | None = None,
                   seed: int = 0, epochs: int | None = None, workers: int = 1, progress: bool = True, log=print,
                   force: bool = False, resources: Resources | None = None, closed_loop: bool = False,
                   randomise: tuple[tuple[str, float], ...] | None = None) -> dict:
    """Collect (resumably) the clean pair and their twins, train the plain and the randomised MSRnet, score both
    on every test set; writes robustness.json, robustness.md, robustness.png and robustness_sheet.png."""
    resources = resources or Resources()
    ctx = start_study(runs, profile, robustness_data, dataset, test_dataset, seed, epochs, workers, progress, log,
                      force, resources)
    randomise = tuple(randomise or EVERY)
    twins = collect_twins(runs, ctx.dataset, ctx.test_dataset, workers, progress, log, randomise)
    check_twins(ctx.dataset, twins["randomised"])
    for key in TEST_SETS[1:]:
        check_twins(ctx.test_dataset, twins[key])
    return run_study(RobustnessStudy(ctx, twins, closed_loop, randomise), resources)

