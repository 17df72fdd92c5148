"""atomic_write: whole files or none, with the umask's permissions, no leftovers."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from rcr_sumo import files
from rcr_sumo.files import atomic_write


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


@pytest.fixture
def umask():
    """Set the process umask for one test (it is process-wide: restored afterwards)."""
    previous = os.umask(0o022)
    os.umask(previous)
    yield os.umask
    os.umask(previous)


def test_bytes_and_text_are_written_whole(tmp_path):
    with atomic_write(tmp_path / "a.bin") as stream:
        stream.write(b"\x00\x01")
    with atomic_write(tmp_path / "b.txt", "w") as stream:
        stream.write("grün\r\nzwei\n")
    assert (tmp_path / "a.bin").read_bytes() == b"\x00\x01"
    assert (tmp_path / "b.txt").read_bytes() == "grün\r\nzwei\n".encode()  # as written
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.bin", "b.txt"]


@pytest.mark.parametrize(("mask", "expected"), [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_the_new_file_has_the_permissions_the_umask_gives(tmp_path, umask, mask, expected):
    umask(mask)
    with atomic_write(tmp_path / "shared.npz") as stream:
        stream.write(b"x")
    assert _mode(tmp_path / "shared.npz") == expected


@pytest.mark.parametrize("error", [ValueError("disk full"), KeyboardInterrupt()])
def test_a_failure_in_the_middle_leaves_the_old_file_and_no_temporary(tmp_path, error):
    target = tmp_path / "map.npz"
    target.write_bytes(b"old map")
    with pytest.raises(type(error)), atomic_write(target) as stream:
        stream.write(b"half of a new ma")
        raise error
    assert target.read_bytes() == b"old map"
    assert [p.name for p in tmp_path.iterdir()] == ["map.npz"]


def test_a_failure_without_an_old_file_leaves_nothing(tmp_path):
    with pytest.raises(RuntimeError), atomic_write(tmp_path / "new.json", "w") as stream:
        stream.write('{"half": ')
        raise RuntimeError("the writer died")
    assert list(tmp_path.iterdir()) == []


def test_a_failing_rename_removes_the_temporary(tmp_path):
    target = tmp_path / "taken"
    target.mkdir()  # a folder cannot be replaced by a file
    (target / "inside").write_text("kept")
    with pytest.raises(IsADirectoryError), atomic_write(target) as stream:
        stream.write(b"data")
    assert [p.name for p in tmp_path.iterdir()] == ["taken"]
    assert (target / "inside").read_text() == "kept"


def test_the_data_is_on_disk_before_the_rename(tmp_path, monkeypatch):
    events = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(files.os, "fsync", lambda fd: (events.append("fsync"), real_fsync(fd)))
    monkeypatch.setattr(
        files.os, "replace", lambda a, b: (events.append("replace"), real_replace(a, b))
    )
    with atomic_write(tmp_path / "note.json", "w") as stream:
        stream.write("{}")
    assert events == ["fsync", "replace"]


def test_two_writers_of_one_file_both_succeed(tmp_path):
    # A batch's workers cache the same file at once: another writer finishes while this
    # one is still writing.
    target = tmp_path / "streets.json"
    with atomic_write(target, "w") as first:
        first.write("first")
        with atomic_write(target, "w") as second:
            second.write("second")
        assert target.read_text() == "second"
    assert target.read_text() == "first"  # the last rename wins
    assert [p.name for p in tmp_path.iterdir()] == ["streets.json"]


def test_a_missing_folder_or_a_bad_mode_is_an_error(tmp_path):
    with pytest.raises(FileNotFoundError), atomic_write(tmp_path / "no" / "file"):
        pass
    with pytest.raises(ValueError, match="mode"), atomic_write(tmp_path / "f", "a"):
        pass
    assert list(tmp_path.iterdir()) == []
