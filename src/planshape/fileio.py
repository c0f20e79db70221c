"""Atomic file writes: every output planshape writes is complete or absent, never half-written.

Each writer fills a temporary file in the target's folder, flushes it to disk and renames it
over the target (``os.replace`` is atomic on POSIX and Windows), so an interrupted run leaves
either the old file or the new one.

What may be a target:

* a new path (its missing parent folders are created), or an existing **regular file**;
* a **symbolic link** is followed: the file it points to is replaced and the link stays a link
  (a dangling link creates its target);
* anything else (a directory, a FIFO, a device such as ``/dev/full``, a socket) is refused with
  :class:`~planshape.errors.OutputPathError`, before anything is written, rather than replaced.

The new file gets the mode a plain ``open()`` would give it (``0o666`` less the umask), or the
mode of the regular file it replaces; not the ``0o600`` of :func:`tempfile.mkstemp`.
"""

from __future__ import annotations

import json
import os
import stat
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

from planshape.errors import OutputPathError

_UMASK_LOCK = threading.Lock()

_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def _umask() -> int:
    # os.umask can only be read by setting it; the lock keeps other planshape writers from
    # seeing the transient 0.
    with _UMASK_LOCK:
        mask = os.umask(0)
        os.umask(mask)
    return mask


def output_target(path: str | Path) -> Path:
    """The file an atomic write of ``path`` replaces: ``path`` itself, or where its symlink points.

    Raises:
        OutputPathError: the target exists and is not a regular file, or the path is empty.
    """
    if str(path) == "":
        raise OutputPathError("an output path is empty; give a file name")
    target = Path(os.path.realpath(path))
    try:
        mode = target.stat().st_mode
    except (FileNotFoundError, NotADirectoryError):  # new; a parent that is a file is check_output's to say
        return target
    except OSError as exc:
        raise OutputPathError(f"cannot write {path}: {exc.strerror or exc}") from None
    for test, kind in _KINDS:
        if test(mode):
            link = f" (a link to {target})" if target != Path(path).absolute() else ""
            raise OutputPathError(f"cannot write {path}{link}: it is {kind}, not a file; give a file name")
    return target


def check_output(path: str | Path) -> Path:
    """Check, before any work is done, that ``path`` can be an output; return its target.

    The target must be a new path or a regular file (see :func:`output_target`), and its
    nearest existing parent must be a folder planshape can write into.

    Raises:
        OutputPathError: it cannot.
    """
    target = output_target(path)
    parent = target.parent
    while not (parent.exists() or parent.is_symlink()) and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise OutputPathError(f"cannot write {path}: {parent} is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputPathError(f"cannot write {path}: the folder {parent} is not writable")
    return target


def write_atomic(path: str | Path, write: Callable[[IO[bytes]], Any]) -> Path:
    """Call ``write(binary_file)`` on a temporary file, then rename it over ``path``'s target.

    Returns:
        ``path`` (as a Path).

    Raises:
        OutputPathError: ``path`` is neither a new path nor a regular file (nor a link to one),
            or its folder cannot be made or written.
    """
    path = Path(path)
    target = check_output(path)
    try:
        previous = target.stat().st_mode
    except FileNotFoundError:
        previous = None
    mode = stat.S_IMODE(previous) if previous is not None else 0o666 & ~_umask()
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            if hasattr(os, "fchmod"):
                os.fchmod(fh.fileno(), mode)
            else:  # Windows before Python 3.13
                os.chmod(tmp, mode)
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write UTF-8 text atomically."""
    return write_atomic(path, lambda fh: fh.write(text.encode("utf-8")))


def write_json_atomic(path: str | Path, data: Any, *, indent: int = 2) -> Path:
    """Write JSON atomically (with a final newline)."""
    return write_text_atomic(path, json.dumps(data, indent=indent) + "\n")
