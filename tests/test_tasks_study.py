"""`reproduce --study tasks`: its trainings as planned, the rates, confusion matrix, paired differences and targets
read off the results, its table and figure (on made-up results: the study's own run is in docs/results.md)."""
from __future__ import annotations

from pathlib import Path

import pytest
from helpers import one_line_in_process

from workbench.analysis.studies.study import StudyRun
from workbench.analysis.studies.tasks import (
    FLOOR,
    RUNS,
    SIX,
    TasksStudy,
    confusion,
    format_tasks,
    paired,
    plot_confusion,
    summarise,
)
from workbench.errors import WorkbenchError
from workbench.tasks import PAPER_TASKS


def results(tasks, pre: dict[str, float], rea: dict[str, float] | None = None, done: float = 1.0,
            n: int = 20, wrong: str = "stir") -> dict:
    """n demos a task; the first pre[t] share of each task's demos hit at 4.5 cm (half of those at 2.25), the first
    rea[t] share name the task (the rest `wrong`), the first `done` share are done in physics."""
    samples = []
    for t in tasks:
        for i in range(n):
            hit = i < pre.get(t, 0) * n
            named = rea is None or i < rea.get(t, 1.0) * n
            samples.append({"demo": f"{t}_{i}", "task": t, "pred_task": t if named else wrong,
                            "success": {"4.5": hit, "2.25": hit and i % 2 == 0},
                            "closed_loop": {"outcome": {"success": i < done * n}}})
    return {"samples": samples}


def made_up(pre6: float = 0.8) -> tuple[dict, dict]:
    res = {"msrnet-3": results(PAPER_TASKS, {t: 0.8 for t in PAPER_TASKS}),
           "msrnet-6": results(SIX, {t: pre6 for t in SIX}, {"stow_spoon": 0.8}),
           "msrnet-nossp-6": results(SIX, {t: 0.6 for t in SIX}, {"stow_spoon": 0.5}),
           FLOOR: results(SIX, {t: 0.1 for t in SIX}, done=0.0)}
    for s in res[FLOOR]["samples"]:
        s["pred_task"] = None
    expert = {"overall": {"successes": [True] * 120}, "per_task": {t: {"successes": [True] * 20} for t in SIX}}
    return res, expert


def test_paired_and_confusion_count_demo_for_demo():
    a, b = results(("pour",), {"pour": 0.9}), results(("pour",), {"pour": 0.6})
    c = paired(a["samples"], b["samples"], lambda s: s["success"]["4.5"], "A", "B", ("pour",))
    assert (c["n"], c["b_only_a"], c["c_only_b"]) == (20, 6, 0) and c["diff"] == pytest.approx(0.3)
    with pytest.raises(WorkbenchError, match="different demos"):
        paired(a["samples"], results(("pour",), {}, n=5)["samples"], lambda s: True, "A", "B", ("pour",))
    m = confusion(results(SIX, {}, {"stow_spoon": 0.5})["samples"], SIX)
    assert m[SIX.index("stow_spoon")][SIX.index("stir")] == 10 and m[0][0] == 20 and sum(map(sum, m)) == 120


def test_the_targets_are_read_off_the_results():
    res, expert = made_up()
    index = summarise(res, expert, {"msrnet-6": 100.0}, "smoke")
    t = index["targets"]
    assert t["expert_98_each_new_task"]["met"] and t["pre45_original_within_3_points"]["met"]
    assert t["rea_rate_98_at_6"]["rate"]["rate"] == pytest.approx(1 - 4 / 120) and not t["rea_rate_98_at_6"]["met"]
    worse = summarise(made_up(pre6=0.7)[0], expert, {}, "smoke")["targets"]["pre45_original_within_3_points"]
    assert worse["diff"] == pytest.approx(-0.1) and not worse["met"]
    first = next(c for c in index["comparisons"] if c["b"] == "msrnet-nossp-6" and c["what"] == "Rea-rate")
    assert first["diff"] == pytest.approx(6 / 120)
    rows = {(r["model"], r["task"]): r for r in index["rows"]}
    assert rows[("msrnet-3", "all")]["pre_4.5"]["n"] == 60 and ("msrnet-3", "add_sugar") not in rows
    assert rows[(FLOOR, "all")]["rea"] is None and rows[("msrnet-6", "original three")]["pre_4.5"]["n"] == 60


def test_the_table_and_the_figure_are_written(tmp_path: Path):
    res, expert = made_up()
    index = summarise(res, expert, {}, "smoke")
    md = format_tasks(index)
    assert "MSRnet, 6 tasks" in md and "| stow_spoon | 0 | 0 | 4 | 0 | 16 | 0 |" in md and "(not met)" in md
    assert plot_confusion(index, tmp_path / "c.png").stat().st_size > 10_000


def test_the_study_trains_what_it_plans(tmp_path: Path):
    ctx = StudyRun(tmp_path, "smoke", 0, None, tmp_path / "d.hdf5", tmp_path / "t.hdf5")
    jobs = {j.name: j.cfg for j in TasksStudy(ctx).jobs()}
    assert set(jobs) == set(RUNS) and jobs["msrnet-3"].tasks == PAPER_TASKS and jobs["msrnet-nossp-6"].tasks == SIX
    assert all(cfg.scenes == "simple" for cfg in jobs.values())


def test_options_of_other_studies_are_refused(capsys):
    line = one_line_in_process(capsys, "reproduce", "--study", "tasks", "--closed-loop")
    assert "not --study tasks" in line
