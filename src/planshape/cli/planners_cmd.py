"""``planshape planners``: the registered backends and whether each runs here."""

from __future__ import annotations

import argparse

from planshape.planning import planners


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``planners`` command."""
    p = sub.add_parser("planners", help="list the planner backends and whether each is installed")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``planshape planners``."""
    for info in planners():
        state = "available" if info.available else f"not installed ({info.install_hint})"
        kind = "optimal" if info.optimal else "satisficing"
        print(f"{info.name:<18} {kind:<12} {state:<10}  {info.description}")
    return 0
