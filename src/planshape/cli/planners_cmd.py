"""``planshape planners``: every planner backend, whether it runs here, and what it guarantees."""

from __future__ import annotations

import argparse
import json

from planshape.planning import planners


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``planners`` command."""
    p = sub.add_parser(
        "planners",
        help="list the planner backends (planshape's and every one-shot planner of unified-planning's factory)",
        description="List every planner backend: planshape's own, every one-shot planner installed in "
        "unified-planning's engine factory, and the known ones that are not installed, with what to install.",
    )
    p.add_argument("--json", action="store_true", help="print the list as JSON (one object per backend)")
    p.set_defaults(func=run)


def _word(value: bool | None, yes: str, no: str) -> str:
    return "?" if value is None else (yes if value else no)


def run(args: argparse.Namespace) -> int:
    """Run ``planshape planners``."""
    infos = planners()
    if getattr(args, "json", False):
        rows = [{"name": i.name, "installed": i.installed, "optimal": i.optimal, "deterministic": i.deterministic,
                 "seeded": i.seeded, "up_engine": i.up_engine, "source": i.source, "description": i.description,
                 "install_hint": i.install_hint} for i in infos]
        print(json.dumps(rows, indent=2))
        return 0
    print(f"{'name':<18} {'guarantee':<11} {'deterministic':<17} {'installed':<10} description / what to install")
    for info in infos:
        kind = _word(info.optimal, "optimal", "satisficing")
        det = _word(info.deterministic, "yes", "no")
        if info.seeded and info.deterministic:
            det = "yes (seeded)"
        state = "yes" if info.installed else "no"
        rest = info.description if info.installed else info.install_hint
        print(f"{info.name:<18} {kind:<11} {det:<17} {state:<10} {rest}")
    print("\noptimal: the planner declares an optimality guarantee (per task: PlannerInfo.optimal_for(task), from "
          "unified-planning's engine metadata for the task's kind); deterministic: the same plan in every run "
          "and process (measured; see docs/planners.md).")
    return 0
