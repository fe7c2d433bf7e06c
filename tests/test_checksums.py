"""Data integrity: one deleted attribute must not turn the checksums off, `merge` checks its shards,
the fingerprint sees the demos' content, a symlinked --out is written through (never replaced), and a demo in
two splits is a problem `verify` names."""
from __future__ import annotations

import os
from pathlib import Path

import h5py
import numpy as np
import pytest

from tests.helpers import INTEGRITY_JOB as JOB
from tests.helpers import assert_same_contents, one_line_error, one_line_in_process, run_cli, zero, zero_images
from tests.helpers import collect_job as collect
from workbench.atomic import leftovers
from workbench.errors import WorkbenchError
from workbench.recorders.hdf5 import (
    CHECKSUM_ATTR,
    PLANNED_ATTR,
    mask_names,
    split_leaks,
    stored_digest,
    verify_dataset,
)
from workbench.recorders.info import dataset_info
from workbench.recorders.meta import dataset_fingerprint, demo_identity, labels_digest
from workbench.train.config import TrainConfig
from workbench.train.trainer import train

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def shards(tmp_path_factory) -> list[Path]:
    """The same job as `original` in two shards (5 and 4 demos)."""
    root = tmp_path_factory.mktemp("shards")
    out = [root / f"s{k}.hdf5" for k in range(2)]
    for k, path in enumerate(out):
        collect(path, "--shard", f"{k}/2", check=True)
    return out


def zero_states(path: Path, demo: str) -> None:
    """`states` is stored uncompressed: zeroed, it still reads back; only its checksum tells."""
    with h5py.File(path, "r") as f:
        ds = f[f"data/{demo}/states"]
        offset, size = ds.id.get_offset(), ds.id.get_storage_size()
    zero(path, offset, size)


def drop_attrs(path: Path, planned: bool = True, digests: tuple[str, ...] = ()) -> None:
    with h5py.File(path, "a") as f:
        if planned:
            del f["data"].attrs[PLANNED_ATTR]
        for d in digests:
            del f["data"][d].attrs[CHECKSUM_ATTR]


def first_of(path: Path, split: str) -> str:
    with h5py.File(path, "r") as f:
        return mask_names(f, split)[0]


def set_mask(path: Path, key: str, names: list[str]) -> None:
    with h5py.File(path, "a") as f:
        del f[f"mask/{key}"]
        f.create_dataset(f"mask/{key}", data=np.array(names, dtype="S"))


# --- 3: one deleted attribute turns no checksum off ---------------------------------------------------
def test_a_deleted_num_demos_leaves_every_checksum_on(original, copy, capsys):
    """num_demos deleted and a demo's images zeroed: verify and collect name the demo, --repair mends it."""
    demo = first_of(copy, "train")
    drop_attrs(copy)
    zero_images(copy, demo)
    damaged = copy.read_bytes()
    line = one_line_in_process(capsys, "verify", str(copy))
    assert f"{demo} unreadable" in line and "1 of 9 demos" in line, line
    line = one_line_error(collect(copy))
    assert demo in line and "--repair" in line and "complete already" not in line, line
    assert copy.read_bytes() == damaged
    proc = collect(copy, "--repair", check=True)
    assert "(8 resumed)" in proc.stdout and "nothing to do" not in proc.stdout
    assert_same_contents(original, copy)
    assert (copy.parent / "cm.hdf5.damaged").read_bytes() == damaged


def test_num_demos_deleted_alone_is_still_checked_by_checksum(copy):
    drop_attrs(copy)
    rep = verify_dataset(copy)
    assert rep.ok and rep.checksums and not rep.legacy
    assert rep.line(copy).endswith("checksums match")
    assert dataset_info(copy)["checksums"]
    demo = first_of(copy, "test")
    zero_states(copy, demo)
    assert verify_dataset(copy).bad == {demo: "fails its checksum"}


def test_one_digest_left_keeps_the_file_checked(copy):
    """Every digest but one and num_demos deleted: the file is not from before checksums, and the demos that
    lost theirs are named; the one that kept its digest is still checked against it."""
    with h5py.File(copy, "r") as f:
        names = sorted(f["data"])
    kept, dropped = names[0], names[1:]
    drop_attrs(copy, digests=tuple(dropped))
    zero_states(copy, kept)
    rep = verify_dataset(copy)
    assert not rep.legacy and rep.checksums
    assert rep.bad == {kept: "fails its checksum"} | {d: "has no checksum" for d in dropped}


def test_num_demos_kept_and_every_digest_deleted_is_not_taken_for_old(copy, capsys):
    with h5py.File(copy, "r") as f:
        names = tuple(f["data"])
    drop_attrs(copy, planned=False, digests=names)
    rep = verify_dataset(copy)
    assert not rep.legacy and set(rep.bad.values()) == {"has no checksum"} and len(rep.bad) == 9
    assert "has no checksum" in one_line_in_process(capsys, "verify", str(copy))


def test_with_no_digest_and_no_num_demos_the_file_is_old_and_structure_checked(copy):
    with h5py.File(copy, "r") as f:
        names = tuple(f["data"])
    drop_attrs(copy, digests=names)
    rep = verify_dataset(copy)
    assert rep.ok and rep.legacy and not rep.checksums
    assert not dataset_info(copy)["checksums"]


# --- 4: merge checks every shard before writing anything -----------------------------------------------
def test_merge_of_whole_shards_gives_the_collection(original, shards, tmp_path):
    out = tmp_path / "merged.hdf5"
    run_cli("merge", *map(str, shards), "--out", str(out), check=True)
    assert_same_contents(original, out)


@pytest.mark.parametrize("damage, why", [(zero_states, "fails its checksum"), (zero_images, "unreadable")])
def test_merge_names_the_damaged_demo_and_its_shard_and_writes_nothing(shards, tmp_path, damage, why, capsys):
    bad = tmp_path / "s1.hdf5"
    bad.write_bytes(shards[1].read_bytes())
    with h5py.File(bad, "r") as f:
        demo = sorted(f["data"])[-1]
    damage(bad, demo)
    before = bad.read_bytes()
    out = tmp_path / "merged.hdf5"
    line = one_line_in_process(capsys, "merge", str(shards[0]), str(bad), "--out", str(out))
    assert f"{bad}: damaged" in line and f"{demo} {why}" in line and "nothing was merged" in line, line
    assert "--shard 1/2" in line, line                            # how to make that shard again
    assert not out.exists() and not leftovers(out.parent)
    assert bad.read_bytes() == before


def test_merge_refuses_a_file_of_no_job_and_a_missing_folder_before_any_work(shards, tmp_path, capsys):
    nojob = tmp_path / "nojob.hdf5"
    with h5py.File(nojob, "w") as f:
        f.create_group("data").attrs["env_args"] = "{}"
    assert "names no job" in one_line_in_process(capsys, "merge", str(nojob), "--out", str(tmp_path / "m.hdf5"))
    line = one_line_in_process(capsys, "merge", *map(str, shards), "--out", str(tmp_path / "none" / "m.hdf5"))
    assert "does not exist" in line and not (tmp_path / "none").exists()


# --- 5: the fingerprint covers every demo's digest -------------------------------------------------------
def edit_labels(path: Path, demo: str) -> None:
    """Change one demo's actions and store the digest that matches them: the file still verifies."""
    with h5py.File(path, "a") as f:
        g = f["data"][demo]
        g["actions"][0] = g["actions"][0] + 0.5
        g.attrs[CHECKSUM_ATTR] = stored_digest(g)


def test_the_fingerprint_changes_with_a_demos_content(copy, original):
    assert dataset_fingerprint(copy) == dataset_fingerprint(original)
    edit_labels(copy, first_of(copy, "train"))
    assert verify_dataset(copy).ok
    assert dataset_fingerprint(copy) != dataset_fingerprint(original)


def test_a_legacy_demo_is_fingerprinted_by_its_attributes(copy):
    with h5py.File(copy, "r") as f:
        names = tuple(f["data"])
    drop_attrs(copy, digests=names)
    before = dataset_fingerprint(copy)
    with h5py.File(copy, "a") as f:
        f["data"][names[0]].attrs["seed"] = 12345
    assert dataset_fingerprint(copy) != before


def test_the_fingerprint_reads_attributes_not_data(copy, monkeypatch):
    """Cheap on a 420-demo file: no dataset under /data is read (a demo's zeroed images do not even matter)."""
    before = dataset_fingerprint(copy)
    zero_images(copy, first_of(copy, "valid"))
    reads = []
    real = h5py.Dataset.__getitem__

    def counted(self, key):
        if self.name.startswith("/data/"):
            reads.append(self.name)
        return real(self, key)

    monkeypatch.setattr(h5py.Dataset, "__getitem__", counted)
    assert dataset_fingerprint(copy) == before
    assert not reads


def test_demo_identity_is_the_digest_or_else_names_the_attributes(copy):
    with h5py.File(copy, "a") as f:
        g = f["data/demo_0"]
        assert demo_identity(g) == f"{g.attrs[CHECKSUM_ATTR]}+{labels_digest(g.attrs)}"     # data and labels
        del g.attrs[CHECKSUM_ATTR]
        legacy = demo_identity(g)
        assert legacy.startswith("attrs:") and legacy == demo_identity(g)
        g.attrs["slot"] = 99
        assert demo_identity(g) != legacy


def test_resume_on_relabelled_data_is_refused(train_dataset, tmp_path):
    data = tmp_path / "train.hdf5"
    data.write_bytes(train_dataset.read_bytes())
    run = tmp_path / "run"
    cfg = dict(dataset=str(data), out=str(run), profile="smoke", epochs=2)
    train(TrainConfig(**cfg, stop_after=1), progress=False)
    last = (run / "last.pt").read_bytes()
    edit_labels(data, first_of(data, "train"))
    with pytest.raises(WorkbenchError, match="other data; cannot resume"):
        train(TrainConfig(**cfg, resume=True), progress=False)
    assert (run / "last.pt").read_bytes() == last


# --- 8: a symlinked --out is written through, never replaced ---------------------------------------------
def test_collect_through_a_symlink_writes_the_target_and_keeps_the_link(original, tmp_path):
    disk = tmp_path / "disk"
    disk.mkdir()
    link = tmp_path / "cm.hdf5"
    link.symlink_to(disk / "cm.hdf5")
    collect(link, check=True)
    assert link.is_symlink() and os.readlink(link) == str(disk / "cm.hdf5")
    assert_same_contents(original, disk / "cm.hdf5")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cm.hdf5", "disk"]     # no parts, lock or tmp here
    assert "nothing to do" in collect(link, check=True).stdout
    # --repair through the link: the damaged file is kept beside the target, the link still names it
    zero_images(disk / "cm.hdf5", "demo_0")
    assert "(8 resumed)" in collect(link, "--repair", check=True).stdout
    assert link.is_symlink() and (disk / "cm.hdf5.damaged").exists()
    assert_same_contents(original, disk / "cm.hdf5")


def test_a_dangling_link_or_a_loop_is_refused_and_left_alone(tmp_path, capsys):
    dangling = tmp_path / "dangling.hdf5"
    dangling.symlink_to(tmp_path / "unmounted" / "cm.hdf5")
    loop_a, loop_b = tmp_path / "a.hdf5", tmp_path / "b.hdf5"
    loop_a.symlink_to(loop_b)
    loop_b.symlink_to(loop_a)
    for link, words in ((dangling, "dangling symlink"), (loop_a, "symlink loop")):
        for argv in (["collect", *JOB, "--out", str(link)], ["merge", str(tmp_path / "x.hdf5"), "--out", str(link)]):
            line = one_line_in_process(capsys, *argv)
            assert words in line and str(link) in line, line
    assert not (tmp_path / "unmounted").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.hdf5", "b.hdf5", "dangling.hdf5"]
    assert all(p.is_symlink() for p in tmp_path.iterdir())


def test_merge_through_a_symlink_writes_the_target_and_refuses_an_existing_one(original, shards, tmp_path, capsys):
    disk = tmp_path / "disk"
    disk.mkdir()
    link = tmp_path / "merged.hdf5"
    link.symlink_to(disk / "merged.hdf5")
    run_cli("merge", *map(str, shards), "--out", str(link), check=True)
    assert link.is_symlink() and os.readlink(link) == str(disk / "merged.hdf5")
    assert_same_contents(original, disk / "merged.hdf5")
    before = (disk / "merged.hdf5").read_bytes()
    assert "exists" in one_line_in_process(capsys, "merge", *map(str, shards), "--out", str(link))
    assert link.is_symlink() and (disk / "merged.hdf5").read_bytes() == before


# --- 2 (verify side): a demo in two splits is a split leak -----------------------------------------------
def test_disjoint_splits_have_no_leak(original):
    with h5py.File(original, "r") as f:
        assert split_leaks(f) == []


@pytest.mark.parametrize("a, b", [("train", "test"), ("valid", "test"), ("train", "valid")])
def test_a_demo_in_two_splits_is_named_by_verify(copy, a, b, capsys):
    demo = first_of(copy, a)
    with h5py.File(copy, "r") as f:
        names = mask_names(f, b)
    set_mask(copy, b, names + [demo])
    with h5py.File(copy, "r") as f:
        assert split_leaks(f) == [f"split leak: mask/{a} and mask/{b} share {demo}"]
    line = one_line_in_process(capsys, "verify", str(copy))
    assert f"split leak: mask/{a} and mask/{b} share {demo}" in line, line


def test_a_leak_of_many_demos_is_one_short_line(copy, capsys):
    """Every demo in every split: one line per pair of splits, each naming three demos and a count."""
    with h5py.File(copy, "r") as f:
        names = sorted(f["data"], key=lambda n: int(n[5:]))
    for key in ("train", "valid", "test"):
        set_mask(copy, key, names)
    with h5py.File(copy, "r") as f:
        leaks = split_leaks(f)
    share = "share 9 demos (demo_0, demo_1, demo_2 and 6 more)"
    assert leaks == [f"split leak: mask/{a} and mask/{b} {share}" for a, b in (("train", "valid"), ("train", "test"),
                                                                                ("valid", "test"))]
    line = one_line_in_process(capsys, "verify", str(copy))
    assert all(leak in line for leak in leaks), line


def test_collect_repair_mends_a_leaky_file(original, copy):
    set_mask(copy, "test", [first_of(copy, "train")])
    assert "split leak" in one_line_error(collect(copy))
    assert "(9 resumed)" in collect(copy, "--repair", check=True).stdout
    assert_same_contents(original, copy)


def test_a_mask_that_is_not_a_list_of_names_is_one_line(copy, capsys):
    with h5py.File(copy, "a") as f:
        del f["mask/test"]
        f.create_dataset("mask/test", data=np.arange(3))
        assert split_leaks(f) == ["masks unreadable (not a list of demo names)"]
    line = one_line_in_process(capsys, "verify", str(copy))
    assert line.count("masks unreadable (not a list of demo names)") == 1, line
