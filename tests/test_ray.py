"""Collection as Ray tasks on a local Ray of 2 CPUs: the same file as the local pool's, resumable, errors in one line.

Ray is the `ray` extra, which `make test` installs; without it these tests say so and skip."""
import os
import signal
import subprocess
import sys
import time

import pytest

from tests.helpers import ROOT, SMALL, assert_same_contents, one_line_error, run_cli

pytestmark = pytest.mark.slow          # collections, trainings or whole studies: `make test-fast` leaves them out

pytest.importorskip("ray", reason="Ray is the optional extra `.[ray]` (make test installs it)")

ARGS = ["collect", "--simple", "2", "--complex", "2", "--seed", "7", *SMALL]


def test_ray_collection_equals_the_local_pools(small_dataset, tmp_path):
    out = tmp_path / "ray.hdf5"
    run_cli(*ARGS, "--backend", "ray", "--workers", "2", "--out", str(out), check=True)
    assert_same_contents(small_dataset, out)
    assert not (tmp_path / "ray.hdf5.parts").exists()
    again = run_cli(*ARGS, "--backend", "ray", "--workers", "2", "--out", str(out), check=True)
    assert "complete already" in again.stdout


def test_a_killed_ray_driver_resumes_with_the_same_command(small_dataset, tmp_path):
    out, parts = tmp_path / "killed.hdf5", tmp_path / "killed.hdf5.parts"
    cmd = [sys.executable, "-m", "workbench.cli", *ARGS, "--backend", "ray", "--workers", "2", "--out", str(out)]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.time() + 180
    while time.time() < deadline and len(list(parts.glob("demo_*.hdf5"))) < 2:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)          # the driver and the local Ray it started
    proc.wait()
    made = len(list(parts.glob("demo_*.hdf5")))
    assert 2 <= made < 12 and not out.exists()
    resumed = run_cli(*ARGS, "--backend", "ray", "--workers", "2", "--out", str(out), check=True)
    assert f"({made} resumed)" in resumed.stdout
    assert_same_contents(small_dataset, out)


def test_an_address_with_no_cluster_is_one_line(tmp_path):
    out = tmp_path / "none.hdf5"
    line = one_line_error(run_cli(*ARGS, "--backend", "ray", "--address", "127.0.0.1:1", "--out", str(out),
                                  timeout=180))
    assert "Ray" in line and not out.exists()
    assert "needs --backend ray" in one_line_error(run_cli(*ARGS, "--address", "auto", "--out", str(out)))


def test_a_failing_ray_task_is_one_line_and_the_demos_made_are_kept(tmp_path):
    from workbench.collect import CollectConfig, Slot, header
    from workbench.collect.backends import make_demos
    from workbench.errors import WorkbenchError
    from workbench.scenes.catalogue import load_catalogue

    cfg = CollectConfig(tasks=("pour",), counts=(("simple", 1),), seed=7, resolution=(96, 72))
    head = header(cfg, load_catalogue(), None)
    made = []
    with pytest.raises(WorkbenchError, match="a Ray task failed: KeyError") as info:
        make_demos(cfg, head, [Slot(0, "pour", "simple", 0), Slot(1, "no_such_task", "simple", 0)], tmp_path,
                   made.append, None, 2)
    assert "\n" not in str(info.value)
    assert [p.name for p in tmp_path.glob("demo_*.hdf5")] == ["demo_0.hdf5"] and [r["index"] for r in made] == [0]
