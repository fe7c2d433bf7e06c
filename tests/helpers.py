"""Test helpers shared by the test files (imported as `tests.helpers`; conftest.py keeps only fixtures)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np

from workbench.recorders.hdf5 import IMAGE_KEY

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "tests" / "reference"          # torchvision names and reference logits, shipped
SMALL = ["--resolution", "96x72", "--quiet"]
# the smoke grid's settings (conftest's smoke_grid; test_evaluate runs it again on a copy with these)
SMOKE_GRID = ["--profile", "smoke", "--epochs", "1", "--cpus-per-run", "1", "--scaling", "2", "--quiet"]


def run_cli(*args: str, check: bool = False, timeout: float = 600,
            env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """Run the `workbench` CLI in a subprocess, as a user would (`env`: its environment, default this one's)."""
    proc = subprocess.run([sys.executable, "-m", "workbench.cli", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT, env=env)
    if check and proc.returncode != 0:
        raise AssertionError(f"workbench {' '.join(args)} failed ({proc.returncode}):\n{proc.stderr}")
    return proc


def one_line_error(proc: subprocess.CompletedProcess) -> str:
    """Bad input's promise: exit code 2 and one line on stderr, never a traceback; returns the line."""
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "error" in lines[0] and "Traceback" not in proc.stderr, proc.stderr
    return lines[0]


def one_line_in_process(capsys, *argv: str) -> str:
    """`one_line_here` under the name and signature its many callers use (their `capsys` is not needed: `cli_here`
    captures the command's output itself)."""
    return one_line_here(*argv)


def copy_run(run: Path, folder: Path) -> Path:
    """A private copy of a shared run folder (conftest's smoke_run), to evaluate into or damage."""
    import shutil

    return Path(shutil.copytree(run, folder))


def cli_here(*argv: str) -> subprocess.CompletedProcess:
    """The CLI run in this interpreter, its exit code and output as `run_cli` gives them: for the many refusals
    whose start-up is not what a test is about (run_cli pays seconds for each interpreter and its imports)."""
    import contextlib
    import io

    from workbench.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        try:
            rc = main(list(argv))
        except SystemExit as exc:                # argparse's refusals
            rc = exc.code if isinstance(exc.code, int) else 1
    return subprocess.CompletedProcess(["workbench", *argv], rc or 0, out.getvalue(), err.getvalue())


def one_line_here(*argv: str) -> str:
    """`one_line_error` of the command run in this interpreter (`cli_here`): the refusal's one line."""
    return one_line_error(cli_here(*argv))


def pybullet_tcp(qs: np.ndarray) -> np.ndarray:
    """TCP positions that PyBullet gives for joint vectors, one body, one at a time."""
    import pybullet as p

    from workbench.arm import JOINT_NAMES
    from workbench.urdf import ARM, urdf_path

    cid = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(urdf_path(ARM)), useFixedBase=True, physicsClientId=cid)
        index = {p.getJointInfo(body, i, physicsClientId=cid)[1].decode(): i
                 for i in range(p.getNumJoints(body, physicsClientId=cid))}
        links = {p.getJointInfo(body, i, physicsClientId=cid)[12].decode(): i
                 for i in range(p.getNumJoints(body, physicsClientId=cid))}
        out = []
        for q in qs:
            for name, v in zip(JOINT_NAMES, q):
                p.resetJointState(body, index[name], float(v), physicsClientId=cid)
            out.append(p.getLinkState(body, links["tcp"], computeForwardKinematics=True, physicsClientId=cid)[4])
        return np.array(out)
    finally:
        p.disconnect(cid)


def h5_contents(path: Path) -> dict:
    """Every dataset's value and every attribute of a file, by path, for equality checks."""
    out: dict = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            for k, v in obj.attrs.items():
                out[f"{name}@{k}"] = v
            if isinstance(obj, h5py.Dataset):
                out[name] = obj[()]
        f.visititems(visit)
        for k, v in f["data"].attrs.items():
            out[f"data@{k}"] = v
    return out


def assert_same_contents(a: Path, b: Path) -> None:
    ca, cb = h5_contents(a), h5_contents(b)
    assert sorted(ca) == sorted(cb)
    for k in ca:
        va, vb = ca[k], cb[k]
        if isinstance(va, np.ndarray):
            assert va.dtype == vb.dtype and va.shape == vb.shape and np.array_equal(va, vb), k
        else:
            assert va == vb, k


def zero(path: Path, offset: int, size: int) -> None:
    with open(path, "r+b") as fh:
        fh.seek(offset)
        fh.write(b"\0" * size)


def zero_images(path: Path, demo: str) -> None:
    """Zero every image chunk of one demo: gzip will not inflate them, the rest of the file still reads."""
    with h5py.File(path, "r") as f:
        ds = f[f"data/{demo}/{IMAGE_KEY}"]
        chunks = [ds.id.get_chunk_info(i) for i in range(ds.id.get_num_chunks())]
    for c in chunks:
        zero(path, c.byte_offset, c.size)


# the integrity tests' job: 3 simple demos per task (every stratum a train, a valid and a test demo), small frames
INTEGRITY_JOB = ["--simple", "3", "--complex", "0", "--seed", "5", "--workers", "1", "--resolution", "64x48", "--quiet"]


def collect_job(out: Path, *extra: str, check: bool = False) -> subprocess.CompletedProcess:
    """`collect` of the integrity tests' job into `out` (with `extra` options, e.g. a shard)."""
    return run_cli("collect", *INTEGRITY_JOB, *extra, "--out", str(out), check=check)


def with_path(*dirs: Path) -> dict[str, str]:
    """This environment with `dirs` first on PYTHONPATH: what installing a package there does for the finder."""
    import os

    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([*map(str, dirs), *filter(None, [env.get("PYTHONPATH")])])
    return env


def installed_plugin(folder: Path, name: str, group: str, entry: str) -> dict[str, str]:
    """A distribution `name` whose one entry point of `group` is `entry` ("key = module:attr"), as an install leaves
    its dist-info in `folder`; returns the environment that sees it."""
    info = folder / f"{name.replace('-', '_')}-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[{group}]\n{entry}\n")
    return with_path(folder)
