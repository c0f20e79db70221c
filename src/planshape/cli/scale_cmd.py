"""``planshape scale``: planners and the abstract-MDP enumeration on growing flag problems."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from planshape.fileio import write_text_atomic


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``scale`` command."""
    from planshape.experiments.studies.scale import DEFAULT_AREAS, DEFAULT_PLANNERS, DEFAULT_STATE_LIMIT

    p = sub.add_parser(
        "scale",
        help="time planners and the abstract-MDP enumeration on growing random flag problems",
        description="Generate random flag problems of growing size, run each planner backend (with a time-out) "
        "and the abstract-MDP enumeration (with a state limit), and write a CSV, a markdown table and a "
        "log-scale plot.",
    )
    p.add_argument("--areas", type=int, nargs="+", default=list(DEFAULT_AREAS),
                   help="area counts (default: %(default)s)")
    p.add_argument("--flags", type=int, nargs="+", help="flag counts: one for all sizes or one per size "
                   "(default: areas // 2)")
    p.add_argument("--planners", nargs="+", default=list(DEFAULT_PLANNERS), metavar="NAME",
                   help="backends (default: %(default)s)")
    p.add_argument("--timeout", type=float, default=30.0, help="seconds per backend and size (default: %(default)s)")
    p.add_argument("--state-limit", type=float, default=DEFAULT_STATE_LIMIT,
                   help="abstract states before the MDP enumeration stops (default: %(default)g)")
    p.add_argument("--seed", type=int, default=0, help="generator seed (default: %(default)s)")
    p.add_argument("--out", default="scale-results", help="output folder (default: %(default)s)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``planshape scale``."""
    from planshape.errors import ConfigurationError
    from planshape.experiments.studies.scale import markdown_table, plot, run_scale, sizes, write_csv

    if args.timeout <= 0 or args.state_limit < 1:
        raise ConfigurationError("--timeout must be positive and --state-limit >= 1")
    if any(a < 1 for a in args.areas) or any(f < 0 for f in args.flags or []):
        raise ConfigurationError("--areas must be >= 1 and --flags >= 0")
    out = Path(args.out)
    size_list = sizes(args.areas, args.flags)
    print(f"scaling over {len(size_list)} sizes, {len(args.planners)} planners (time-out {args.timeout:g} s), "
          f"MDP state limit {int(args.state_limit):,}", file=sys.stderr)
    rows = run_scale(size_list, args.planners, timeout=args.timeout, state_limit=int(args.state_limit),
                     seed=args.seed, problem_dir=out / "problems", progress=True)
    table = markdown_table(rows)
    csv_path = write_csv(rows, out / "scale.csv")
    md_path = out / "scale.md"
    write_text_atomic(md_path, table)
    png = plot(rows, out / "scale.png", timeout=args.timeout)
    sys.stdout.write(table)
    sys.stdout.write(f"\nwrote {csv_path}, {md_path}, {png}\n")
    return 0
