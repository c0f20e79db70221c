"""Checks and progress shared by the commands: outputs validated before any work, slow reads announced."""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import threading
from collections.abc import Iterable, Iterator
from pathlib import Path

from planshape.errors import OutputPathError
from planshape.fileio import check_output

#: Seconds of reading PDDL after which the command says on stderr that it is still reading.
SLOW_READ_SECONDS = 2.0


def _probe_folder(folder: Path, shown: str) -> None:
    # os.access says yes to root on a read-only filesystem: only creating a file tells.
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder, prefix=".planshape-probe-"):
            pass
    except OSError as exc:
        raise OutputPathError(f"cannot write {shown}: {exc.strerror or exc}") from None


def check_outputs(files: Iterable[str | None], *, inputs: Iterable[str] = ()) -> None:
    """Check, before any work, that each output file (``None``: not asked for) can be written.

    An output must be a new path or a regular file whose folder takes new files (missing
    folders are created now, as the write would), and must not be one of ``inputs``.

    Raises:
        OutputPathError: it cannot, or it would overwrite an input.
    """
    existing = [p for p in inputs if os.path.exists(p)]
    for path in files:
        if path is None:
            continue
        target = check_output(path)
        for source in existing:
            if target.exists() and os.path.samefile(target, source):
                raise OutputPathError(f"cannot write {path}: it is the input {source}; give another file name")
        _probe_folder(target.parent, path)


def check_output_folder(path: str) -> Path:
    """Check, before any work, that ``path`` is (or can be made) a folder that takes new files; make it.

    Raises:
        OutputPathError: it is empty, a file, under a file, or not writable.
    """
    if path == "":
        raise OutputPathError("the output folder is empty; give a folder name")
    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise OutputPathError(f"cannot write into {path}: it is a file, not a folder; give a folder name")
    check_output(folder / "probe")  # a parent that is a file, or not writable, says so here
    _probe_folder(folder, path)
    return folder


@contextlib.contextmanager
def reading(*paths: str) -> Iterator[None]:
    """Say on stderr, once, when reading ``paths`` takes longer than :data:`SLOW_READ_SECONDS`."""
    names = " and ".join(str(p) for p in paths)
    timer = threading.Timer(
        SLOW_READ_SECONDS,
        lambda: print(f"reading {names} (large files take a while) ...", file=sys.stderr, flush=True),
    )
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()
