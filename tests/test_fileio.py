"""upu_mb.fileio: the destination is either the old file or the complete new one, never a partial one."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from upu_mb.fileio import atomic_open, atomic_path, write_bytes, write_text


def _leftovers(d: Path) -> list[str]:
    return sorted(p.name for p in d.iterdir() if p.name.startswith("."))


def test_write_text_and_bytes(tmp_path: Path) -> None:
    p = write_text(tmp_path / "a.txt", "héllo\n")
    assert p.read_text(encoding="utf-8") == "héllo\n"
    assert write_bytes(tmp_path / "b.bin", b"\x00\xff").read_bytes() == b"\x00\xff"
    write_text(tmp_path / "a.txt", "second")  # over an existing file
    assert (tmp_path / "a.txt").read_text(encoding="utf-8") == "second"
    assert _leftovers(tmp_path) == []


def test_failure_keeps_the_old_file_and_leaves_no_temporary(tmp_path: Path) -> None:
    dest = tmp_path / "out.csv"
    dest.write_text("old", encoding="utf-8")
    with pytest.raises(RuntimeError, match="boom"), atomic_open(dest) as fh:
        fh.write("half of the new")
        raise RuntimeError("boom")
    assert dest.read_text(encoding="utf-8") == "old"
    assert _leftovers(tmp_path) == []
    with pytest.raises(KeyboardInterrupt), atomic_path(dest) as tmp:
        tmp.write_text("x", encoding="utf-8")
        raise KeyboardInterrupt
    assert dest.read_text(encoding="utf-8") == "old"
    assert _leftovers(tmp_path) == []


def test_temporary_is_in_the_same_folder_and_keeps_the_suffix(tmp_path: Path) -> None:
    with atomic_path(tmp_path / "fig.png") as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".png" and tmp.name.startswith(".fig.png.")
        assert tmp.exists() and not (tmp_path / "fig.png").exists()  # invisible until complete
        tmp.write_bytes(b"png")
    assert (tmp_path / "fig.png").read_bytes() == b"png"


def test_permissions_follow_the_umask(tmp_path: Path) -> None:
    old = os.umask(0o027)
    try:
        p = write_text(tmp_path / "m.txt", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE(p.stat().st_mode) == 0o640  # 0666 & ~027, not mkstemp's 0600


def test_missing_folder(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        write_text(tmp_path / "no" / "such" / "x.txt", "x")
    assert write_text(tmp_path / "no" / "such" / "x.txt", "x", mkdir=True).read_text(encoding="utf-8") == "x"


def test_newline_is_passed_through(tmp_path: Path) -> None:
    with atomic_open(tmp_path / "n.csv", newline="") as fh:
        fh.write("a\r\nb\n")
    assert (tmp_path / "n.csv").read_bytes() == b"a\r\nb\n"
