"""outputs.atomic_write: the file it leaves is an ordinary file, not the temporary's private one."""

from __future__ import annotations

import os
import stat

import pytest

from sodschema.base.outputs import atomic_write

pytestmark = pytest.mark.skipif(os.name != "posix", reason="file modes are POSIX")


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def test_new_file_gets_the_mode_open_would_give(tmp_path):
    mask = os.umask(0o022)
    try:
        atomic_write(tmp_path / "a.sod", b"x")
        with open(tmp_path / "b.sod", "wb") as f:
            f.write(b"x")
    finally:
        os.umask(mask)
    assert _mode(tmp_path / "a.sod") == _mode(tmp_path / "b.sod") == 0o644


def test_replaced_file_keeps_its_mode(tmp_path):
    target = tmp_path / "a.sod"
    target.write_bytes(b"old")
    os.chmod(target, 0o640)
    atomic_write(target, b"new")
    assert target.read_bytes() == b"new"
    assert _mode(target) == 0o640


def test_no_temporary_left_behind(tmp_path):
    atomic_write(tmp_path / "a.sod", b"x")
    assert [p.name for p in tmp_path.iterdir()] == ["a.sod"]
