"""Every replaced file goes through one atomic write: a link planted at a predictable temporary name is never
followed, a failed write leaves nothing behind, and the result keeps the umask's permissions."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

from workbench.atomic import atomic_path, leftovers
from workbench.jsonio import write_json


@pytest.mark.parametrize("planted", ["results.json.tmp", ".results.json.tmp"])
def test_a_planted_link_is_never_written_through(tmp_path: Path, planted: str):
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    (tmp_path / planted).symlink_to(victim)
    write_json(tmp_path / "results.json", {"ok": 1})
    assert victim.read_text() == "keep me"
    assert not (tmp_path / "results.json").is_symlink() and (tmp_path / "results.json").read_text() == '{\n "ok": 1\n}\n'


def test_a_failed_write_leaves_neither_file_nor_temporary(tmp_path: Path):
    with pytest.raises(ValueError):
        write_json(tmp_path / "r.json", {"x": float("nan")})
    with pytest.raises(RuntimeError), atomic_path(tmp_path / "r.bin") as tmp:
        tmp.write_bytes(b"half")
        raise RuntimeError("killed")
    assert list(tmp_path.iterdir()) == [] and not leftovers(tmp_path)


def test_the_result_has_the_umasks_permissions(tmp_path: Path):
    old = os.umask(0o022)
    try:
        write_json(tmp_path / "r.json", {})
    finally:
        os.umask(old)
    assert (tmp_path / "r.json").stat().st_mode & 0o777 == 0o644
