"""Argument types of the ``planshape`` commands: each rejects a bad value at parse time, showing it.

Used as argparse ``type=`` functions; a rejected value is one line on stderr, naming the option
and the value, and exit status 2 (argparse's convention for a usage error).
"""

from __future__ import annotations

import argparse
import math

#: The longest planner time-out accepted, in seconds (about 11.6 days): beyond it the waits of
#: the planner processes overflow (``--timeout 1e308``); a longer wait is no time-out at all.
MAX_TIMEOUT = 1e6


def _float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def _int(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None


def timeout_seconds(text: str) -> float:
    """A positive, finite number of seconds, at most :data:`MAX_TIMEOUT`."""
    value = _float(text)
    if not (0 < value <= MAX_TIMEOUT):  # also rejects nan
        raise argparse.ArgumentTypeError(
            f"expected a positive number of seconds up to {MAX_TIMEOUT:g}, got {text!r}"
        )
    return value


def finite_float(text: str) -> float:
    """Any finite number (not nan or inf)."""
    value = _float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def state_limit(text: str) -> float:
    """A finite number of states, at least 1 (``1e6`` is accepted)."""
    value = _float(text)
    if not (math.isfinite(value) and value >= 1):
        raise argparse.ArgumentTypeError(f"expected a finite number of states >= 1, got {text!r}")
    return value


def non_negative_int(text: str) -> int:
    """A whole number >= 0 (a seed, or a count where 0 means none)."""
    value = _int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}")
    return value


def positive_int(text: str) -> int:
    """A whole number >= 1 (runs, episodes, jobs, steps)."""
    value = _int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return value


def path_arg(text: str) -> str:
    """A non-empty path (an empty ``--json ""`` would otherwise be silently ignored)."""
    if text == "":
        raise argparse.ArgumentTypeError("expected a path, got an empty string ''")
    return text


def output_folder(text: str) -> str:
    """A folder to write into: not empty, not a file, not under a file, its nearest existing parent writable.

    Checked without creating anything (the command makes the folder when it writes).
    """
    from pathlib import Path

    from planshape.errors import OutputPathError
    from planshape.fileio import check_output

    if text == "":
        raise argparse.ArgumentTypeError("expected a folder, got an empty string ''")
    if Path(text).exists() and not Path(text).is_dir():
        raise argparse.ArgumentTypeError(f"expected a folder, got {text!r}, which is a file")
    try:
        check_output(Path(text) / "probe")
    except OutputPathError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text
