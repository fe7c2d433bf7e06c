"""`workbench export --format lerobot`: frames/s and the exported size against the HDF5 file's, at 160x120 and
640x480, on one machine in one run (docs/throughput.md's figures). Collects its own small files unless given them.

    python benchmarks/export_lerobot.py [--demos-per-task 10] [--resolutions 160x120 640x480]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(*args: str) -> str:
    return subprocess.run([sys.executable, "-m", "workbench.cli", *args], check=True, cwd=ROOT, capture_output=True,
                          text=True).stdout


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--demos-per-task", type=int, default=10)
    ap.add_argument("--resolutions", nargs="+", default=["160x120", "640x480"])
    a = ap.parse_args()
    from workbench.machine import machine_line

    print(f"machine: {machine_line()}")
    with tempfile.TemporaryDirectory() as tmp:
        for res in a.resolutions:
            data, out = Path(tmp) / f"{res}.hdf5", Path(tmp) / f"{res}-lerobot"
            run("collect", "--simple", str(a.demos_per_task), "--complex", "0", "--resolution", res, "--water", "none",
                "--out", str(data), "--quiet")
            line = run("export", str(data), "--out", str(out), "--quiet").strip()
            info = json.loads((out / "meta" / "info.json").read_text())
            size = sum(p.stat().st_size for p in out.rglob("*") if p.is_file())
            print(f"{res}: {info['total_frames']} frames; {line.split('; ', 1)[1]}; "
                  f"size {size / data.stat().st_size:.2f}x the HDF5 file's")


if __name__ == "__main__":
    main()
