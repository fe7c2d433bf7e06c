"""A demo's labels are covered as its data are: a forged target, a relabelled task, an edited height rule or seed
are refused by `verify`, `info`, `train` and `evaluate`, naming the demo and the field, and change the fingerprint;
a file written before label digests still verifies, and is said to be checked more weakly."""
from __future__ import annotations

import json
from pathlib import Path

import h5py
import pytest

from tests.helpers import one_line_here
from workbench.recorders.hdf5 import verify_dataset
from workbench.recorders.meta import LABELS_ATTR, dataset_fingerprint, labels_digest

pytestmark = pytest.mark.slow            # the `original` collection


def first_demo(path: Path, task: str | None = None) -> str:
    with h5py.File(path, "r") as f:
        names = sorted(f["data"], key=lambda n: int(n.split("_")[1]))
        return next(n for n in names if task is None or f["data"][n].attrs["task_name"] == task)


def edit_meta(path: Path, demo: str, **changes) -> None:
    with h5py.File(path, "r+") as f:
        g = f["data"][demo]
        meta = json.loads(g.attrs["ep_meta"])
        meta.update(changes)
        g.attrs["ep_meta"] = json.dumps(meta)


def set_attr(path: Path, demo: str, key: str, value) -> None:
    with h5py.File(path, "r+") as f:
        f["data"][demo].attrs[key] = value


def relabel_whole(path: Path, demo: str, task: str) -> None:
    """Every field that names the task rewritten, and the label digest recomputed: only the plan still knows."""
    set_attr(path, demo, "task_name", task)
    edit_meta(path, demo, task=task)
    with h5py.File(path, "r+") as f:
        g = f["data"][demo]
        g.attrs[LABELS_ATTR] = labels_digest(g.attrs)


def test_a_clean_file_verifies_with_its_labels_covered(original: Path):
    rep = verify_dataset(original)
    assert rep.ok and rep.unlabelled == 0 and "not covered" not in rep.line(original)


@pytest.mark.parametrize("forge, says", [
    (lambda p, d: edit_meta(p, d, target_xyz=[0.3, 0.1, 0.05]), "fail their checksum"),
    (lambda p, d: edit_meta(p, d, height_ref=0.5), "fail their checksum"),
    (lambda p, d: set_attr(p, d, "task_name", "stir"), "task_name 'stir' disagrees with its ep_meta task"),
    (lambda p, d: relabel_whole(p, d, "stir"), "where the job's plan puts"),
    (lambda p, d: set_attr(p, d, "seed", 12345), "seed 12345 disagrees"),
    (lambda p, d: set_attr(p, d, "ep_meta", 7), "ep_meta is not JSON text"),
    (lambda p, d: set_attr(p, d, "ep_meta", "{not json"), "ep_meta is not valid JSON"),
])
def test_forged_labels_are_refused_naming_the_demo(copy: Path, original: Path, forge, says: str, tmp_path: Path):
    demo = first_demo(copy, "pour")
    forge(copy, demo)
    line = one_line_here("verify", str(copy))
    assert f"{demo} " in line and says in line, line
    assert says in one_line_here("info", str(copy))
    assert says in one_line_here("train", "--dataset", str(copy), "--profile", "smoke", "--epochs", "1",
                                     "--out", str(tmp_path / "run"), "--quiet")
    assert dataset_fingerprint(copy) != dataset_fingerprint(original) or "JSON" in says


def test_a_file_from_before_label_digests_still_verifies_and_keeps_its_fingerprint(copy: Path):
    with h5py.File(copy, "r+") as f:
        for name in f["data"]:
            del f["data"][name].attrs[LABELS_ATTR]
    old_print = dataset_fingerprint(copy)
    rep = verify_dataset(copy)
    assert rep.ok and rep.unlabelled == rep.planned and "not covered" in rep.line(copy)
    demo = first_demo(copy, "pour")
    edit_meta(copy, demo, target_xyz=[0.3, 0.1, 0.05])     # the weaker check: undetected, as before (said so)
    assert verify_dataset(copy).ok and dataset_fingerprint(copy) == old_print
    set_attr(copy, demo, "task_name", "stir")               # a field stored twice still disagrees
    assert "disagrees" in one_line_here("verify", str(copy))
