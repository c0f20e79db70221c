"""The ``planshape`` command line."""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence

from planshape import __version__
from planshape.errors import PlanshapeError

# Each command lives in its own module; imported lazily so `planshape plan` does not load numba.
_COMMANDS = ["plan_cmd", "planners_cmd", "reproduce_cmd", "bench_cmd", "compare_cmd", "scale_cmd", "generate_cmd",
             "study_cmd"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered command."""
    parser = argparse.ArgumentParser(
        prog="planshape",
        description="Plan-based reward shaping for reinforcement learning (Grzes & Kudenko).",
    )
    parser.add_argument("--version", action="version", version=f"planshape {__version__}")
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
    try:
        return int(args.func(args) or 0)
    except PlanshapeError as exc:
        print(f"planshape {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"planshape {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
