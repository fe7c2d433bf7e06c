"""Resuming and repairing: where a job's parts go, which demos an interrupted run of the same job already made, what
an existing file of the job is (complete, damaged, or another job's), and the good demos a damaged one keeps."""
from __future__ import annotations

import json
import os
from pathlib import Path

from workbench.atomic import leftovers
from workbench.collect.hints import REMAKE
from workbench.errors import WorkbenchError
from workbench.recorders.hdf5 import READ_ERRORS, check_dataset, copy_part
from workbench.recorders.meta import DatasetMeta, demo_index, demo_order
from workbench.recorders.reading import open_dataset
from workbench.render import mix_refused


def resolve_out(out: Path) -> Path:
    """The file an --out that is a symlink names, resolved once before anything is written: the parts folder,
    the lock and the final rename then happen beside the real file, so the link is kept and its target written
    (a rename onto the link itself would replace the link with a regular file). A link into a folder that is
    not there (an unmounted disk, a moved tree) or a loop is refused in one line: nothing to write through to."""
    if not out.is_symlink():
        return out
    try:
        target = out.resolve(strict=False)
    except (RuntimeError, OSError):                  # Python 3.11 raises RuntimeError on a loop, 3.13 OSError
        target = None
    if target is None or target.is_symlink():
        raise WorkbenchError(f"{out}: a symlink loop; point it at a file or remove it")
    if not target.parent.is_dir():
        raise WorkbenchError(f"{out}: a dangling symlink to {target}, whose folder {target.parent} does not exist; "
                             "mount or make that folder, or point the link elsewhere")
    return target


def parts_dir(out: Path) -> Path:
    return out.with_name(out.name + ".parts")


def check_parts(parts: Path, head: dict) -> set[int]:
    """Demos already made by an earlier, interrupted run of the same job; stale temp files removed."""
    job_file = parts / "job.json"
    if job_file.exists():
        try:
            theirs = json.loads(job_file.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError):
            raise WorkbenchError(f"{job_file}: corrupt (not JSON); the parts beside it cannot be trusted to belong to "
                                 "this job: remove the folder to start afresh") from None
        if theirs != head:
            raise WorkbenchError(f"{parts}: holds parts of a different collection{mix_refused(theirs, head)}; "
                                 "remove it or change --out")
    else:
        job_file.write_text(json.dumps(head, sort_keys=True))
    done = set()
    for p in parts.glob("demo_*.hdf5"):
        try:
            with open_dataset(p):
                pass
            done.add(demo_index(p.stem))
        except (WorkbenchError, ValueError):
            p.unlink()                       # a part is renamed into place only when whole; be safe
    for p in [*parts.glob("*.tmp"), *leftovers(parts)]:
        p.unlink(missing_ok=True)
    return done


def salvage(out: Path, head: dict, parts: Path) -> int | None:
    """Copy every good demo of a damaged `out` into its parts folder, then move `out` to OUT.damaged (kept byte
    for byte); the collection then makes only what is missing. None when `out` is whole."""
    damaged = out.with_name(out.name + ".damaged")
    try:
        with open_dataset(out) as f:
            if DatasetMeta.of(f).head != head:
                raise WorkbenchError(f"{out}: exists with another configuration; --repair mends a file of this job only")
            report = check_dataset(f, checksums=True)
            if report.ok:
                return None
            if damaged.exists():
                raise WorkbenchError(f"{damaged}: exists; move it away before repairing {out} again")
            check_parts(parts, head)
            good = [n for n in DatasetMeta(head).planned or sorted(f["data"], key=demo_order)
                    if n not in report.bad and n in f["data"] and not (parts / f"{n}.hdf5").exists()]
            for name in good:
                try:
                    copy_part(parts / f"{name}.hdf5", f["data"][name], head)
                except READ_ERRORS:                   # read back whole a moment ago; if not now, remake it too
                    continue
    except WorkbenchError as exc:
        raise WorkbenchError(f"{exc}; cannot repair: move it away and run the same command without --repair "
                             f"({REMAKE})") from None
    os.replace(out, damaged)
    return len(good)


def finished(out: Path, head: dict) -> dict:
    """An existing file of this job is "complete" only once every planned demo is there and matches its
    checksum; a damaged one is named in one line and left exactly as it is (the good data are the user's)."""
    hint = (f"run the same command with --repair (keeps the good demos, moves the file to {out.name}.damaged, "
            f"remakes the rest), or move it away and run it again: {REMAKE}")
    try:
        with open_dataset(out) as f:
            theirs = DatasetMeta.of(f).head
            same = theirs == head
            report = check_dataset(f, checksums=True) if same else None
    except WorkbenchError as exc:
        raise WorkbenchError(f"{exc}; if this command made it, {hint}") from None
    if report is None:
        raise WorkbenchError(f"{out}: exists with another configuration{mix_refused(theirs, head)}; choose another "
                             "--out or remove it")
    if not report.ok:
        raise WorkbenchError(f"{report.line(out)}; nothing was changed; {hint}")
    return {"out": str(out), "status": "complete already", "demos": 0, "checked": report.planned}
