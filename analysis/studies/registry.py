"""The studies of `workbench reproduce --study NAME`, one entry a study: what runs it, what it reports, and which of
reproduce's own flags belong to it. The command's one dispatcher (commands.cmd_reproduce) reads this table: a flag
given to a study it does not belong to is refused in one line naming the studies it belongs to."""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from workbench.errors import WorkbenchError
from workbench.registry import resolve


def _pretrained(items: list[str]) -> dict[str, Path]:
    from workbench.models.backbones import BACKBONES

    out = {}
    for item in items:
        name, sep, path = item.partition("=")
        if not sep or name not in BACKBONES or not path:
            raise WorkbenchError(f"--pretrained wants BACKBONE=PATH ({', '.join(BACKBONES)}), got {item!r}")
        out[name] = Path(path)
    return out


def _factors(items: list[str] | None) -> Any:
    from workbench.perturb import parse_factors

    return parse_factors(items or ["all"], "--randomise")


def _scenes(items: list[str] | None) -> tuple[str, ...]:
    from workbench.tasks import SCENE_TYPES

    return tuple(items or SCENE_TYPES)


@dataclass(frozen=True)
class Option:
    """A flag of `reproduce` that some studies take: its argparse dest, its default (given = anything else), and the
    study function's keyword with the value it receives."""
    dest: str
    default: Any
    keyword: str
    convert: Callable[[Any], Any] = lambda v: v

    @property
    def flag(self) -> str:
        return "--" + self.dest.replace("_", "-")


OPTIONS = {o.dest: o for o in (
    Option("scaling", None, "scaling", lambda v: None if v is None else tuple(v)),
    Option("pretrained", [], "pretrained", _pretrained),
    Option("closed_loop", False, "closed_loop", bool),
    Option("train_seeds", 1, "train_seeds"),
    Option("fusion", "concat", "fusions", lambda v: tuple(f.strip() for f in v.split(",") if f.strip())),
    Option("randomise", None, "randomise", _factors),
    Option("counts", None, "counts", lambda v: tuple(v) if v else None),
    Option("scenes", None, "scenes", _scenes),
)}


@dataclass(frozen=True)
class StudySpec:
    """run_ref: (runs, profile, dataset, test_dataset, seed, epochs, workers, progress, force, resources, **options)
    -> the study's index; report_ref: (index) -> what the command prints ((index, runs) where `report_reads_runs`);
    outputs: the files in the runs folder it names beside its index's `wrote`."""
    name: str
    about: str
    run_ref: str
    report_ref: str
    options: tuple[str, ...] = ()
    outputs: tuple[str, ...] = ()
    runs_prefix: str = ""
    report_reads_runs: bool = False

    def run(self, **kw) -> dict:
        return resolve(self.run_ref)(**kw)

    def report(self, index: dict, runs: Path) -> str:
        fn = resolve(self.report_ref)
        return fn(index, runs) if self.report_reads_runs else fn(index)

    def default_runs(self, profile: str) -> Path:
        return Path("runs") / f"{self.runs_prefix or self.name}-{profile}"


STUDIES = {s.name: s for s in (
    StudySpec("grid", "Tables I-III (and the data-scaling study)", "workbench.analysis.studies.reproduce:reproduce",
              "workbench.analysis.studies.reproduce:report", ("scaling", "pretrained", "closed_loop"),
              runs_prefix="reproduce", report_reads_runs=True),
    StudySpec("views", "MSRnet by camera and depth (README: views)", "workbench.analysis.studies.views:run_views",
              "workbench.analysis.studies.views:format_views", ("train_seeds", "fusion"), ("views.json", "views.md")),
    StudySpec("robustness", "MSRnet plain and domain-randomised under each perturbation factor, paired with the clean "
              "scenes (docs/robustness.md)", "workbench.analysis.studies.robustness:run_robustness",
              "workbench.analysis.studies.robustness:format_robustness", ("closed_loop", "randomise"),
              ("robustness.json", "robustness.md")),
    StudySpec("bc", "MSRnet against closed-loop behaviour cloning told and not told the task, rolled out on the same "
              "held-out scenes (docs/bc.md)", "workbench.analysis.studies.bc:run_bc",
              "workbench.analysis.studies.bc:format_bc", ("counts", "scenes"), ("bc.json", "bc.md")),
    StudySpec("tasks", "MSRnet on the paper's 3 tasks and on 6, SSP or not (docs/tasks.md)",
              "workbench.analysis.studies.tasks:run_tasks", "workbench.analysis.studies.tasks:format_tasks", (),
              ("tasks.json", "tasks.md")),
)}


def study_options(spec: StudySpec, args: Any) -> dict[str, Any]:
    """The study's keywords from the parsed flags; a flag of another study, given, is refused in one line."""
    for dest, opt in OPTIONS.items():
        if dest not in spec.options and getattr(args, dest) != opt.default:
            owners = [s.name for s in STUDIES.values() if dest in s.options]
            raise WorkbenchError(f"{opt.flag} belongs to --study {', '.join(owners)}, not --study {spec.name}")
    return {OPTIONS[d].keyword: OPTIONS[d].convert(getattr(args, d)) for d in spec.options}
