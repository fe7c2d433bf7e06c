"""Joining the shard files of one collection (`collect --shard K/N`, `workbench merge`): every shard checked whole
and of the same job before one byte is written, then one dataset with the job's global masks."""
from __future__ import annotations

import json
import tempfile
from pathlib import Path

from workbench.collect.config import config_from_header
from workbench.collect.hints import recovery_hint
from workbench.collect.plan import plan_slots, split_masks
from workbench.collect.resume import resolve_out
from workbench.errors import WorkbenchError
from workbench.recorders.hdf5 import check_dataset, merge
from workbench.recorders.meta import DatasetMeta, demo_name
from workbench.recorders.reading import open_dataset
from workbench.render import mix_refused


def merge_shards(shards: list[Path], out: Path) -> int:
    """Join the shard files of one collection (`--shard K/N`) into one dataset with global masks. Every shard is
    checked whole first (structure and checksums): a damaged demo is named with its shard before anything is
    written, not found later in the merged file where only remaking everything would mend it."""
    target = resolve_out(out)
    if target.exists():
        raise WorkbenchError(f"{out}: exists; choose another --out")
    _require_folder(target)
    heads = [_shard_header(path) for path in shards]          # the cheap checks first: one collection, all there
    base = {k: v for k, v in heads[0].items() if k != "shard"}
    for path, h in zip(shards, heads):
        if {k: v for k, v in h.items() if k != "shard"} != base:
            raise WorkbenchError(f"{path}: belongs to another collection than {shards[0]}{mix_refused(h, heads[0])}")
    present: set[str] = set()
    for path, h in zip(shards, heads):
        present |= _whole_shard(path, h)
    cfg = config_from_header(heads[0])
    expected = {demo_name(s.index) for s in plan_slots(cfg)}
    if expected - present:
        raise WorkbenchError(f"{len(expected - present)} demos missing (e.g. {sorted(expected - present)[0]}): "
                             "are all shards given and finished?")
    head = base | {"shard": json.dumps(None)}
    return merge(list(shards), target, split_masks(cfg, plan_slots(cfg)), head,
                 [demo_name(s.index) for s in plan_slots(cfg)])


def _require_folder(out: Path) -> None:
    """The folder the merged file goes to must be there and take a new file, said before the shards are checked
    (a probe file, not os.access: root passes that test where sysfs still refuses)."""
    folder = out.parent
    if not folder.is_dir():
        raise WorkbenchError(f"{out}: the folder {folder} does not exist")
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".workbench-probe-"):
            pass
    except OSError as exc:
        raise WorkbenchError(f"{out}: cannot write there ({exc.strerror or exc})") from None


def _shard_header(path: Path) -> dict:
    """A shard's header; a file that no `collect` job made (no job to plan its demos from) is refused."""
    head = DatasetMeta.read(path).head
    try:
        config_from_header(head)
    except (KeyError, TypeError, ValueError):
        raise WorkbenchError(f"{path}: not a file of a `workbench collect` job (its header names no job)") from None
    return head


def _whole_shard(path: Path, head: dict) -> set[str]:
    """The demos of a shard in which every demo is present and matches its checksum; else one line naming the
    shard and its damaged demos, and how to make that shard again."""
    with open_dataset(path) as f:
        report = check_dataset(f, checksums=True)
        names = set(f["data"]) if report.ok else set()
    if not report.ok:
        raise WorkbenchError(f"{report.line(path)}; nothing was merged; {recovery_hint(head, path)}")
    return names
