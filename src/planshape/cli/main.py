"""The ``planshape`` command line.

Exit statuses: 0 success; 1 an error the command reports in one line (a
:class:`~planshape.errors.PlanshapeError`, an ``OSError``, or an unexpected exception, whose
traceback ``--debug`` shows); 2 a usage error (a bad option or value, one line); 130 an
interrupt; 141 (128 + SIGPIPE, the shell's convention) when standard output is closed early,
e.g. piped into ``head``, which ends the command quietly.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
import traceback
from collections.abc import Sequence

from planshape import __version__
from planshape.errors import PlanshapeError

# Each command lives in its own module; imported lazily so `planshape plan` does not load numba.
_COMMANDS = ["plan_cmd", "planners_cmd", "reproduce_cmd", "bench_cmd", "compare_cmd", "scale_cmd", "generate_cmd",
             "study_cmd", "sweep_cmd", "show_cmd"]


#: Exit status when standard output is closed under the command (128 + SIGPIPE, as a shell reports).
EXIT_BROKEN_PIPE = 141


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line (the usage is one ``--help`` away)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered command."""
    parser = _Parser(
        prog="planshape",
        description="Plan-based reward shaping for reinforcement learning (Grzes & Kudenko).",
    )
    parser.add_argument("--version", action="version", version=f"planshape {__version__}")
    parser.add_argument("--debug", action="store_true", help="show the traceback of an unexpected error")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _COMMANDS:
        importlib.import_module(f"planshape.cli.{name}").add_parser(sub)
    return parser


def _show_progress_logs() -> None:
    # Library code reports progress through logging; the command shows planshape's INFO lines
    # on stderr, once, without touching the root logger of a program that embeds the CLI.
    logger = logging.getLogger("planshape")
    if not any(getattr(h, "_planshape_cli", False) for h in logger.handlers):
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("%(message)s"))
        handler._planshape_cli = True  # type: ignore[attr-defined]
        logger.addHandler(handler)
    logger.setLevel(logging.INFO)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    _show_progress_logs()
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    name = f"planshape {args.command}"
    try:
        status = int(args.func(args) or 0)
        # Flushed here, not at exit, so that a closed pipe is seen by the handler below.
        sys.stdout.flush()
        return status
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except PlanshapeError as exc:
        _error_line(name, str(exc))
        return 1
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        _error_line(name, f"{where}{exc.strerror or exc}")
        return 1
    except KeyboardInterrupt:
        print(f"{name}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        if args.debug:
            traceback.print_exc()
        else:
            _error_line(name, f"unexpected {type(exc).__name__}: {exc}; run with --debug for the traceback")
        return 1


def _error_line(name: str, message: str) -> None:
    # One line: a message with newlines (e.g. a planner's log) would read as several errors.
    text = " ".join(message.split())
    print(f"{name}: error: {text}", file=sys.stderr)


def _silence_stdout() -> None:
    # The reader is gone: point stdout at /dev/null so the flush at interpreter exit does not
    # fail again (and print "Exception ignored ...").
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # stdout is not a real file (e.g. captured): nothing to silence
        pass


if __name__ == "__main__":
    sys.exit(main())
