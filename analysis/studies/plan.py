"""Provenance of a runs folder: what made it is written once (`plan.json`), and a later call that asks for
something else is refused in one line instead of reporting the old models under the new settings."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

from workbench.errors import WorkbenchError
from workbench.jsonio import write_json
from workbench.machine import machine_record

PLAN = "plan.json"
RECORDED = ("machine",)        # written with a plan, never compared: a study resumed on another machine goes on


def _grown(new, old) -> bool:
    """Whether one list extends the other: a study asked for more (or fewer) models of the same kind."""
    if not (isinstance(new, list) and isinstance(old, list)):
        return False
    short, long = sorted((new, old), key=len)
    return long[:len(short)] == short


def check_plan(runs: Path, plan: dict, force: bool, owned: list[Path], grows: tuple[str, ...] = ()) -> None:
    """Refuse (or, with `force`, clear `owned`) a runs folder made with another plan, or with none recorded
    while it already holds runs (made before plans were recorded); then record this plan. A key in `grows`
    may differ by models added at the end (or left off): the runs both plans share were made the same way. The
    plan is recorded with the machine of this call (RECORDED)."""
    path = runs / PLAN
    if path.exists():
        try:
            old = json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError):
            raise WorkbenchError(f"{path}: not JSON (corrupt?); pass --force to retrain") from None
        if isinstance(old.get("recipe"), dict):
            from workbench.train.profiles import Recipe

            old["recipe"] = Recipe.completed(old["recipe"])
            if "precision" in plan:
                old.setdefault("precision", "fp32")        # plans from before precisions were recorded ran at fp32
        diff = [k for k in sorted(set(plan) | set(old)) if k not in RECORDED
                and plan.get(k) != old.get(k) and not (k in grows and _grown(plan.get(k), old.get(k)))]
        reason = (f"was made with {diff[0]}={old.get(diff[0])!r}, this call asks {plan.get(diff[0])!r}"
                  if diff else None)
    else:
        made = [p for p in owned if p.exists()]
        reason = f"holds runs ({made[0].name}) made without a recorded plan" if made else None
    if reason and not force:
        raise WorkbenchError(f"{runs}: {reason}; pick another --runs or pass --force to retrain")
    if reason:
        for p in owned:
            shutil.rmtree(p, ignore_errors=True)
    runs.mkdir(parents=True, exist_ok=True)
    write_json(path, plan | {"machine": machine_record()})


DONE = "done.json"


def train_once(cfg, progress: bool, log=print, starting: str = "", skipping: str = "") -> dict:
    """Train `cfg` (a TrainConfig) unless its folder holds a finished run, resuming a killed one from its
    last.pt; returns the finished run's record (`done.json`: wall time, best validation, training demos)."""
    from workbench.train.trainer import train

    done = Path(cfg.out) / DONE
    if done.exists():
        if skipping:
            log(skipping)
    else:
        if starting:
            log(starting)
        cfg.resume = (Path(cfg.out) / "last.pt").exists()
        result = train(cfg, progress=progress)
        write_json(done, {"wall_s": result["wall_s"], "best": result["best"], "train_demos": result["train_demos"]},
                   indent=None)
    return done_record(Path(cfg.out))


def done_record(folder: Path) -> dict:
    """A finished run's record (its done.json), which a study's report reads instead of training again."""
    return json.loads((folder / DONE).read_text())
