"""`reproduce --study bc`: its trainings and rollouts as planned, the paired statistics and targets read off
the rollouts, its table and its failure heatmaps (on made-up rollouts: the study's own run is docs/bc.md's)."""
from __future__ import annotations

from pathlib import Path

import pytest
from helpers import one_line_in_process

from workbench.analysis.studies.bc import (
    CEILING,
    POLICIES,
    BCStudy,
    format_bc,
    paired,
    plot_failures,
    run_name,
    summarise,
)
from workbench.analysis.studies.study import StudyRun
from workbench.errors import WorkbenchError

TASKS = ("pour", "take_spoon", "stir")


def info(successes: list[bool], demos: list[str] | None = None, steps: int = 10) -> dict:
    demos = demos or [f"demo_{i}" for i in range(len(successes))]
    eps = [{"demo": d, "task": TASKS[i % 3], "success": ok, "steps": steps, "target_xyz": [0.25, 0.05 * (i % 5), 0.0]}
           for i, (d, ok) in enumerate(zip(demos, successes))]
    per_task = {t: {"successes": [e["success"] for e in eps if e["task"] == t]} for t in TASKS}
    return {"per_episode": eps, "per_task": per_task, "overall": {"policy_steps_per_s": 50.0}}


def test_a_paired_difference_counts_the_discordant_episodes():
    a, b = info([True] * 8 + [False] * 2), info([True] * 5 + [False] * 5)
    c = paired(a, b, "bc", "msrnet")
    assert (c["n"], c["b_only_a"], c["c_only_b"]) == (10, 3, 0) and c["diff"] == pytest.approx(0.3)
    assert c["ci95"][0] < 0.3 < c["ci95"][1] and 0 < c["p_mcnemar"] <= 0.25
    with pytest.raises(WorkbenchError, match="different scenes"):
        paired(a, info([True] * 10, [f"other_{i}" for i in range(10)]), "bc", "msrnet")


def rollouts(bc_simple: list[bool]) -> dict:
    out = {}
    for scene in ("simple", "complex"):
        out[(CEILING, scene, None)] = info([True] * 10)
        for n in (2, 4):
            out[("msrnet", scene, n)] = info([True] * 6 + [False] * 4)
            out[("bc-told", scene, n)] = info([True] * 9 + [False])
            out[("bc", scene, n)] = info(bc_simple if scene == "simple" else [False] * 10)
    return out


def test_the_targets_are_read_off_the_paired_rollouts():
    trained = {run_name(p, s, n): 60.0 for p in POLICIES for s in ("simple", "complex") for n in (2, 4)}
    good = summarise(rollouts([True] * 7 + [False] * 3), ("simple", "complex"), (2, 4), trained, "smoke")
    t = good["targets"]["bc_reaches_msrnet_simple"]
    assert t["demos_per_task"] == 4 and t["diff"] == pytest.approx(0.1) and t["met"]
    assert good["targets"]["bc_trains_within_60_min"]["met"]
    bad = summarise(rollouts([True] * 3 + [False] * 7), ("simple", "complex"), (2, 4),
                    trained | {"bc-simple-4": 4000.0}, "smoke")
    assert not bad["targets"]["bc_reaches_msrnet_simple"]["met"] and not bad["targets"]["bc_trains_within_60_min"]["met"]
    nothing = summarise(rollouts([False] * 10) | {("msrnet", "simple", 4): info([False] * 10)}, ("simple",), (2, 4),
                        trained, "smoke")
    assert not nothing["targets"]["bc_reaches_msrnet_simple"]["met"]         # a tie at zero is no success
    rows = [r for r in good["rows"] if r["scene"] == "simple" and r["demos_per_task"] == 4]
    assert [r["policy"] for r in rows] == list(POLICIES)
    bc = next(r for r in rows if r["policy"] == "bc")
    assert bc["vs_told"]["diff"] == pytest.approx(-0.2) and bc["success"]["k"] == 7


def test_the_table_and_the_heatmaps_are_written(tmp_path: Path):
    index = summarise(rollouts([True] * 7 + [False] * 3), ("simple", "complex"), (2, 4), {}, "smoke")
    md = format_bc(index)
    assert "BC, not told the task" in md and "expert (ceiling)" in md and "(met)" in md
    assert md.count("\n| simple |") == 7 and "+10.0" in md
    png = plot_failures(rollouts([True] * 10), ("simple", "complex"), 4, tmp_path / "h.png")
    assert png.stat().st_size > 10_000


def test_the_study_trains_every_policy_on_the_same_slots_and_rolls_all_out_on_one_held_out_set(tmp_path: Path):
    ctx = StudyRun(tmp_path, "smoke", 3, None, tmp_path / "cm.hdf5", tmp_path / "test.hdf5")
    study = BCStudy(ctx, ("simple",), (2, 4))
    jobs = study.jobs()
    assert [j.name for j in jobs] == [run_name(p, "simple", n) for n in (2, 4) for p in POLICIES]
    assert {(j.cfg.variant, j.cfg.demos_per_task, j.cfg.scenes, j.cfg.seed) for j in jobs} == {
        (p, n, "simple", 3) for p in POLICIES for n in (2, 4)}
    evals = study.evaluations()
    assert len(evals) == 1 + len(jobs)
    assert all(e.argv[e.argv.index("--dataset") + 1] == str(ctx.test_dataset) for e in evals)
    kinds = [e.argv[e.argv.index("--policy") + 1] for e in evals]
    assert kinds == [CEILING] + ["msrnet", "bc", "bc"] * 2


@pytest.mark.parametrize("args", [["--study", "bc", "--scaling", "3"], ["--study", "grid", "--counts", "3"],
                                  ["--study", "bc", "--closed-loop"], ["--study", "bc", "--scenes", "outdoor"]])
def test_bad_study_options_are_one_line(tmp_path: Path, capsys, args):
    one_line_in_process(capsys, "reproduce", *args, "--profile", "smoke", "--runs", str(tmp_path / "r"))
    assert not (tmp_path / "r").exists()                                    # refused before any work
