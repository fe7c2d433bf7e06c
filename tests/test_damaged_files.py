"""Nothing stale, nothing damaged accepted: a deleted demo, zeroed bytes or a cut-short file is named in one
line by `collect` (same command), `verify` and the readers, exit 2, and the file is left byte for byte."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import h5py
import pytest

from tests.helpers import INTEGRITY_JOB as JOB
from tests.helpers import ROOT, assert_same_contents, cli_here, one_line_error, one_line_in_process, run_cli, zero, zero_images
from tests.helpers import collect_job as collect
from workbench.errors import WorkbenchError
from workbench.recorders.hdf5 import CHECKSUM_ATTR, PLANNED_ATTR, mask_names, merge
from workbench.recorders.meta import planned_demos

pytestmark = pytest.mark.slow


def first_train_demo(path: Path) -> str:
    with h5py.File(path, "r") as f:
        return mask_names(f, "train")[0]


def refused_everywhere(path: Path, tmp_path: Path, words: tuple[str, ...], readers: tuple[str, ...],
                       lenient: tuple[str, ...] = ()) -> list[str]:
    """The same collect command and verify, then each of `readers`: one line each (exit 2) holding all of
    `words`; each of `lenient` (a reader that may not touch the damaged bytes) exit 0 or one line, never a
    traceback. The file is unchanged afterwards, byte for byte. Returns collect's and verify's lines."""
    before = path.read_bytes()
    runs = {"collect": lambda: collect(path), "verify": lambda: run_cli("verify", str(path)),   # as a user runs them
            "info": lambda: cli_here("info", str(path)),                                        # the readers here
            "show": lambda: cli_here("show", str(path), "--out", str(tmp_path / "sheet.png")),
            "train": lambda: cli_here("train", "--dataset", str(path), "--profile", "smoke", "--epochs", "1",
                                      "--out", str(tmp_path / "run"), "--quiet")}
    lines = []
    for name in ("collect", "verify", *readers):
        line = one_line_error(runs[name]())
        assert all(w in line for w in words), (name, line)
        lines.append(line)
    for name in lenient:
        proc = runs[name]()
        assert proc.returncode == 0 or one_line_error(proc), (name, proc.stderr)
    assert path.read_bytes() == before
    return lines[:2]


def test_verify_a_good_file(original):
    lines = run_cli("verify", str(original), check=True).stdout.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{original}: OK, 9 demos, ") and lines[0].endswith("checksums match")
    with h5py.File(original, "r") as f:
        assert f["data"].attrs[PLANNED_ATTR] == 9
        assert all(len(f["data"][d].attrs[CHECKSUM_ATTR]) == 64 for d in f["data"])
    assert "nothing to do" in collect(original, check=True).stdout
    assert "per-demo checksums" in run_cli("info", str(original), check=True).stdout


def test_deleted_demo_is_named_and_the_same_command_remakes_it(original, copy, tmp_path):
    demo = first_train_demo(copy)
    with h5py.File(copy, "a") as f:
        del f[f"data/{demo}"]
    collect_line, verify_line = refused_everywhere(copy, tmp_path, (demo,), ("info", "show", "train"))
    assert f"{demo} missing" in collect_line and "same command" in collect_line
    assert "workbench collect --tasks pour take_spoon stir --simple 3 --complex 0 --seed 5" in verify_line
    # the recovery the message gives: move it away, run the same command, get the original back
    copy.rename(tmp_path / "cm.hdf5.damaged")
    collect(copy, check=True)
    assert_same_contents(original, copy)


def test_repair_keeps_the_good_demos_and_remakes_only_the_damaged_one(original, copy, tmp_path, capsys):
    """Every image chunk of one demo zeroed: --repair copies the 8 good demos out, keeps the damaged file as
    cm.hdf5.damaged byte for byte, makes the one demo again and gives the original file back."""
    demo = first_train_demo(copy)
    zero_images(copy, demo)
    damaged_bytes = copy.read_bytes()
    assert "--repair" in one_line_error(collect(copy))
    proc = run_cli("collect", *JOB, "--out", str(copy), "--repair", check=True)
    assert "(8 resumed)" in proc.stdout
    assert_same_contents(original, copy)
    assert (tmp_path / "cm.hdf5.damaged").read_bytes() == damaged_bytes
    run_cli("verify", str(copy), check=True)
    again = run_cli("collect", *JOB, "--out", str(copy), "--repair", check=True)   # whole now: nothing to do
    assert "nothing to do" in again.stdout
    with h5py.File(copy, "a") as f:
        del f[f"data/{demo}"]
    assert ".damaged: exists" in one_line_in_process(capsys, "collect", *JOB, "--out", str(copy), "--repair")


def test_zeroed_middle_is_refused(copy, tmp_path):
    """20 KB zeroed at half the file: whatever it hits (image chunks, a demo's or /data's metadata), one line."""
    zero(copy, copy.stat().st_size // 2, 20_000)
    refused_everywhere(copy, tmp_path, ("damaged",), (), lenient=("info", "show", "train"))


def test_zeroed_image_data_names_the_demo(copy, tmp_path, capsys):
    """Every image chunk of one training demo zeroed: gzip will not inflate them; `train` reads frame 0 of it."""
    demo = first_train_demo(copy)
    zero_images(copy, demo)
    lines = refused_everywhere(copy, tmp_path, (demo, "unreadable"), ("show", "train"))
    assert all("1 of 9 demos" in line for line in lines)
    run_cli("info", str(copy), check=True)        # metadata only: the structure is whole, info still reads
    # read in a loader worker process, the error comes back through torch: still one line, no worker traceback
    line = one_line_in_process(capsys, "train", "--dataset", str(copy), "--profile", "smoke", "--epochs", "1",
                                  "--loader-workers", "1", "--out", str(tmp_path / "workers"), "--quiet")
    assert demo in line and "unreadable" in line and "Caught" not in line, line


def test_checksum_catches_bytes_that_still_read(copy, tmp_path):
    """`states` is stored uncompressed: zeroed, it reads back silently; only the checksum tells."""
    with h5py.File(copy, "r") as f:
        demo = sorted(f["data"])[-1]
        ds = f[f"data/{demo}/states"]
        offset, size = ds.id.get_offset(), ds.id.get_storage_size()
    zero(copy, offset, size)
    lines = refused_everywhere(copy, tmp_path, (demo, "fails its checksum"), ())
    assert all("1 of 9 demos" in line for line in lines)


def test_truncated_file_is_refused(copy, tmp_path):
    data = copy.read_bytes()
    copy.write_bytes(data[:len(data) * 9 // 10])
    refused_everywhere(copy, tmp_path, ("truncated", str(copy)), ("info", "show", "train"))


def test_file_from_before_checksums_is_checked_for_structure(copy, tmp_path, capsys):
    with h5py.File(copy, "a") as f:
        del f["data"].attrs[PLANNED_ATTR]
        for d in f["data"]:
            del f["data"][d].attrs[CHECKSUM_ATTR]
    proc = run_cli("verify", str(copy), check=True)
    assert "made before checksums existed, structure checked only" in proc.stdout
    assert "nothing to do" in collect(copy, check=True).stdout
    with h5py.File(copy, "a") as f:
        del f["data/demo_8"]
    assert "demo_8 missing" in one_line_in_process(capsys, "verify", str(copy))


KILL_BEFORE_MERGE = """
import sys
import workbench.cli, workbench.collect
def killed(*args, **kwargs):
    raise SystemExit(137)                  # as if killed after the parts, before the final assembly
workbench.collect.merge = killed
sys.exit(workbench.cli.main(sys.argv[1:]))
"""


def test_resume_from_surviving_parts_equals_an_uninterrupted_run(original, tmp_path):
    out = tmp_path / "resumed.hdf5"
    parts = tmp_path / "resumed.hdf5.parts"
    proc = subprocess.run([sys.executable, "-c", KILL_BEFORE_MERGE, "collect", *JOB, "--out", str(out)], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 137 and not out.exists()
    made = sorted(parts.glob("demo_*.hdf5"))
    assert len(made) == 9
    for p in made[:2]:                     # in flight when killed: lost
        p.unlink()
    with h5py.File(made[2], "a") as f:     # a part written before checksums existed: merge adds its checksum
        del f["data"][made[2].stem].attrs[CHECKSUM_ATTR]
    head = json.loads((parts / "job.json").read_text())
    with pytest.raises(WorkbenchError, match="2 planned demos missing"):
        merge(sorted(parts.glob("demo_*.hdf5")), out, {}, head, planned_demos(head))
    assert not out.exists()
    resumed = collect(out, check=True)
    assert "(7 resumed)" in resumed.stdout
    assert_same_contents(original, out)
    assert not parts.exists()
    assert "checksums match" in run_cli("verify", str(out), check=True).stdout


def test_planned_demos_follow_collects_plan():
    from workbench.collect import CollectConfig, header, plan_slots
    from workbench.recorders.meta import demo_name
    from workbench.scenes.catalogue import load_catalogue

    cfg = CollectConfig(tasks=("pour", "stir"), counts=(("simple", 4), ("complex", 3)), seed=2)
    names = [demo_name(s.index) for s in plan_slots(cfg)]
    cat = load_catalogue()
    assert planned_demos(header(cfg, cat, None)) == names
    assert planned_demos(header(cfg, cat, (1, 3))) == [n for i, n in enumerate(names) if i % 3 == 1]
    assert planned_demos({"env_args": "{}"}) is None


def test_verify_names_what_is_not_a_dataset(tmp_path, capsys):
    assert "no such file" in one_line_in_process(capsys, "verify", str(tmp_path / "none.hdf5"))
    junk = tmp_path / "junk.hdf5"
    junk.write_bytes(os.urandom(4096))
    assert "corrupt" in one_line_in_process(capsys, "verify", str(junk))
