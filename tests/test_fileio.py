"""The atomic writer: what it may replace, what it refuses, and the modes it leaves."""

from __future__ import annotations

import os
import stat
import sys

import pytest

from planshape.errors import OutputPathError, PlanshapeError
from planshape.fileio import check_output, write_json_atomic, write_text_atomic

posix = pytest.mark.skipif(sys.platform == "win32", reason="POSIX file kinds and modes")


def _mode(path):
    return stat.S_IMODE(os.stat(path).st_mode)


def test_new_file_and_missing_parents(tmp_path):
    out = write_json_atomic(tmp_path / "a" / "b" / "x.json", {"k": 1})
    assert out.read_text() == '{\n  "k": 1\n}\n'
    assert [p.name for p in out.parent.iterdir()] == ["x.json"]  # no temporary file left


@posix
def test_new_files_follow_the_umask_not_mkstemps_0600(tmp_path):
    old = os.umask(0o022)
    try:
        write_text_atomic(tmp_path / "x.txt", "x")
        os.umask(0o077)
        write_text_atomic(tmp_path / "y.txt", "y")
    finally:
        os.umask(old)
    assert _mode(tmp_path / "x.txt") == 0o644
    assert _mode(tmp_path / "y.txt") == 0o600


@posix
def test_replacing_a_file_keeps_its_mode(tmp_path):
    f = tmp_path / "x.txt"
    f.write_text("old")
    f.chmod(0o640)
    write_text_atomic(f, "new")
    assert f.read_text() == "new" and _mode(f) == 0o640


@posix
def test_a_fifo_is_refused_and_left_alone(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(OutputPathError, match="it is a FIFO, not a file"):
        write_text_atomic(fifo, "x")
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe"]


@posix
@pytest.mark.parametrize("device", ["/dev/null", "/dev/full"])
def test_a_device_is_refused_and_left_alone(device):
    if not os.path.exists(device):
        pytest.skip(f"{device} is absent")
    with pytest.raises(OutputPathError, match="character device"):
        write_text_atomic(device, "x")
    assert stat.S_ISCHR(os.stat(device).st_mode)


def test_a_directory_is_refused(tmp_path):
    with pytest.raises(OutputPathError, match="it is a directory"):
        write_text_atomic(tmp_path, "x")
    assert tmp_path.is_dir()


@posix
def test_a_symlink_is_followed_and_stays_a_link(tmp_path):
    real = tmp_path / "real.txt"
    real.write_text("old")
    link = tmp_path / "link.txt"
    link.symlink_to(real)
    write_text_atomic(link, "new")
    assert link.is_symlink() and real.read_text() == "new"
    dangling = tmp_path / "dangling.txt"
    dangling.symlink_to(tmp_path / "made.txt")
    write_text_atomic(dangling, "made")
    assert dangling.is_symlink() and (tmp_path / "made.txt").read_text() == "made"


@posix
def test_a_symlink_to_a_fifo_is_refused_naming_the_target(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    link = tmp_path / "out.json"
    link.symlink_to(fifo)
    with pytest.raises(OutputPathError, match=r"out.json \(a link to .*pipe\): it is a FIFO"):
        write_json_atomic(link, {})


def test_check_output_before_the_work(tmp_path):
    f = tmp_path / "file"
    f.write_text("")
    with pytest.raises(OutputPathError, match="is a file, not a folder"):
        check_output(f / "under" / "x.json")
    with pytest.raises(OutputPathError, match="empty"):
        check_output("")
    assert check_output(tmp_path / "new" / "x.json") == (tmp_path / "new" / "x.json").resolve()
    assert issubclass(OutputPathError, PlanshapeError)
