"""The one study pipeline (analysis/study.py), the table of what each profile collects, the markdown tables."""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from workbench.analysis.report.markdown import md_table
from workbench.analysis.studies.profile_collections import COLLECT, Demos
from workbench.analysis.studies.scheduler import Job, Resources
from workbench.analysis.studies.study import Evaluation, Plan, StudyRun, ensure_datasets, run_study
from workbench.errors import WorkbenchError
from workbench.train.profiles import PROFILE_NAMES


def test_md_table_draws_every_report_alike():
    assert md_table(["a", "b"], [["1", "2"]]) == "| a | b |\n|---|---|\n| 1 | 2 |"
    assert md_table(["", "n", "p"], [], align="lr").splitlines()[1] == "|---|---:|---|"
    with pytest.raises(ValueError, match="3 columns"):
        md_table(["a", "b", "c"], [["1", "2"]])
    with pytest.raises(ValueError):
        md_table(["a"], [], align="c")


def test_every_profile_has_one_row_of_collections():
    assert set(COLLECT) == set(PROFILE_NAMES)
    assert Demos(6, 3).counts == (("simple", 6), ("complex", 3))
    assert Demos(6).counts == (("simple", 6),)                 # a scene type without demos is not collected


def test_given_datasets_are_checked_before_anything_is_collected(tmp_path):
    with pytest.raises(WorkbenchError, match="no such file"):
        ensure_datasets(tmp_path, None, tmp_path / "missing.hdf5", None, 0, 1, False)
    with pytest.raises(WorkbenchError, match="--test-dataset"):
        ensure_datasets(tmp_path, None, None, None, 0, 1, False)


@dataclass
class _Study:
    """A study that trains nothing: its steps say when they were taken."""
    ctx: StudyRun
    settings: dict
    steps: list[str] = field(default_factory=list)
    tag = "test"

    def plans(self) -> list[Plan]:
        self.steps.append("plans")
        return [Plan(self.ctx.runs, self.settings, [self.ctx.runs / "trained"])]

    def jobs(self) -> list[Job]:
        self.steps.append("jobs")
        return []

    def evaluations(self) -> list[Evaluation]:
        self.steps.append("evaluations")

        def make() -> dict:
            raise AssertionError("a written evaluation is not made again")

        return [Evaluation(self.ctx.runs / "run" / "eval", make)]

    def report(self, trained: dict[str, float]) -> dict:
        self.steps.append("report")
        return {"trained": trained}


def test_run_study_takes_its_steps_in_order_and_refuses_another_plan(tmp_path):
    runs = tmp_path / "runs"
    (runs / "run" / "eval").mkdir(parents=True)
    (runs / "run" / "eval" / "results.json").write_text("{}")
    ctx = StudyRun(runs, "smoke", 0, None, Path("train.hdf5"), Path("test.hdf5"), progress=False)
    study = _Study(ctx, {"seed": 0})
    assert run_study(study, Resources()) == {"trained": {}}
    assert study.steps == ["plans", "jobs", "evaluations", "report"]
    written = json.loads((runs / "plan.json").read_text())
    assert written.pop("machine")["cpu"] and written == {"seed": 0}       # the plan, and the machine it ran on
    other = _Study(ctx, {"seed": 1})
    with pytest.raises(WorkbenchError, match="--force"):
        run_study(other, Resources())
    assert other.steps == ["plans"]                           # refused before any training


def test_each_study_takes_its_own_flags_and_refuses_the_others(capsys):
    """reproduce's one dispatcher: a flag of another study is one line naming the studies it belongs to."""
    from tests.helpers import one_line_in_process
    from workbench.analysis.studies.registry import OPTIONS, STUDIES

    given = {"scaling": ["--scaling", "2"], "pretrained": ["--pretrained", "vgg16=x.pth"], "closed_loop": ["--closed-loop"],
             "train_seeds": ["--train-seeds", "2"], "fusion": ["--fusion", "attention"], "randomise": ["--randomise", "light"],
             "counts": ["--counts", "5"], "scenes": ["--scenes", "simple"]}
    assert set(given) == set(OPTIONS)
    for name, spec in STUDIES.items():
        for dest, flag in given.items():
            if dest in spec.options:
                continue
            owners = [s for s, sp in STUDIES.items() if dest in sp.options]
            line = one_line_in_process(capsys, "reproduce", "--study", name, *flag, "--runs", "/nonexistent/r")
            assert f"{OPTIONS[dest].flag} belongs to --study {', '.join(owners)}, not --study {name}" in line, line
