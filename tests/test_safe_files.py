"""safe_files: no write through a link, no unbounded or blocking read."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from uuv_casadi.safe_files import (
    UnsafePathError,
    check_no_links_below,
    open_for_write,
    read_regular_file,
    replace_file,
    write_bytes,
)


def test_write_creates_and_truncates(tmp_path: Path) -> None:
    target = tmp_path / "a.txt"
    write_bytes(target, b"longer text")
    write_bytes(target, b"short")
    assert target.read_bytes() == b"short"


def test_write_refuses_a_symlink_and_leaves_its_target(tmp_path: Path) -> None:
    outside = tmp_path / "outside.txt"
    outside.write_bytes(b"keep me")
    (tmp_path / "root").mkdir()
    link = tmp_path / "root" / "log.txt"
    link.symlink_to(outside)
    with pytest.raises(UnsafePathError, match="symbolic link"):
        write_bytes(link, b"overwritten")
    assert outside.read_bytes() == b"keep me"


def test_write_refuses_a_dangling_symlink(tmp_path: Path) -> None:
    link = tmp_path / "log.txt"
    link.symlink_to(tmp_path / "would_be_created.txt")
    with pytest.raises(UnsafePathError, match="symbolic link"):
        write_bytes(link, b"x")
    assert not (tmp_path / "would_be_created.txt").exists()


def test_write_refuses_a_hard_link(tmp_path: Path) -> None:
    outside = tmp_path / "outside.txt"
    outside.write_bytes(b"keep me")
    os.link(outside, tmp_path / "second_name.txt")
    with pytest.raises(UnsafePathError, match="hard link"):
        write_bytes(tmp_path / "second_name.txt", b"overwritten")
    assert outside.read_bytes() == b"keep me"


def test_write_refuses_a_fifo_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(UnsafePathError):
        open_for_write(fifo)


def test_linked_folder_below_the_root_is_refused(tmp_path: Path) -> None:
    outside = tmp_path / "outside"
    outside.mkdir()
    root = tmp_path / "root"
    root.mkdir()
    (root / "configs").symlink_to(outside)
    with pytest.raises(UnsafePathError, match="configs"):
        write_bytes("configs/a.yaml", b"x", root=root)
    assert not (outside / "a.yaml").exists()
    with pytest.raises(UnsafePathError, match="outside"):
        check_no_links_below(root, "../escape.txt")


def test_replace_swaps_a_planted_link_for_a_file(tmp_path: Path) -> None:
    outside = tmp_path / "outside.txt"
    outside.write_bytes(b"keep me")
    link = tmp_path / "log.txt"
    link.symlink_to(outside)
    replace_file(link, b"new")
    assert not link.is_symlink() and link.read_bytes() == b"new"
    assert outside.read_bytes() == b"keep me"
    assert [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")] == []


def test_read_is_bounded_and_regular_only(tmp_path: Path) -> None:
    data = tmp_path / "data.bin"
    data.write_bytes(b"0123456789")
    assert read_regular_file(data, 10) == b"0123456789"
    with pytest.raises(UnsafePathError, match="larger than 9"):
        read_regular_file(data, 9)
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(UnsafePathError, match="not a regular file"):
        read_regular_file(fifo, 10)
    with pytest.raises(UnsafePathError, match="not a regular file"):
        read_regular_file("/dev/zero", 10)
