"""common.atomic_write: the content arrives intact, a failure leaves the old file and no
temporary file, and the replacement is a rename (readers holding the old file keep it)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from common.atomic_write import atomic_write_bytes, atomic_write_text


def test_text_and_bytes_arrive_intact(tmp_path: Path) -> None:
    target = tmp_path / "m.json"
    text = '{"name": "Zürich \\u2192 north"}\n' + "x" * 100_000 + "\r\n"
    assert atomic_write_text(target, text) == target
    assert target.read_bytes() == text.encode("utf-8")
    data = bytes(range(256)) * 10
    atomic_write_bytes(target, data)
    assert target.read_bytes() == data
    assert [p.name for p in tmp_path.iterdir()] == ["m.json"]


def test_a_failed_rename_keeps_the_old_file_and_leaves_no_temp(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "p.params"
    target.write_text("old\n")

    def crash(*_a: object, **_k: object) -> None:
        raise OSError("disk pulled out mid-write")

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(OSError, match="disk pulled out"):
        atomic_write_text(target, "new\n")
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["p.params"]


def test_a_failed_write_leaves_no_temp(tmp_path: Path) -> None:
    target = tmp_path / "t.txt"
    with pytest.raises(UnicodeEncodeError):
        atomic_write_text(target, "\udcff", encoding="utf-8")  # lone surrogate
    assert list(tmp_path.iterdir()) == []


def test_replaces_by_rename_not_in_place(tmp_path: Path) -> None:
    target = tmp_path / "m.json"
    target.write_text("old")
    with target.open() as reader:  # a reader that opened the old file keeps reading it
        inode_before = os.fstat(reader.fileno()).st_ino
        atomic_write_text(target, "new")
        assert reader.read() == "old"
    assert target.read_text() == "new"
    assert os.stat(target).st_ino != inode_before


def test_missing_directory_is_an_error_not_a_stray_file(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        atomic_write_text(tmp_path / "nowhere" / "m.json", "x")
    assert list(tmp_path.iterdir()) == []
