"""``planshape scale``: planners and the abstract-MDP enumeration on growing flag problems."""

from __future__ import annotations

import argparse
import sys

from planshape.cli.common import check_output_folder
from planshape.cli.types import non_negative_int, path_arg, positive_int, state_limit, timeout_seconds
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
    p.add_argument("--areas", type=positive_int, nargs="+", default=list(DEFAULT_AREAS),
                   help="area counts (default: %(default)s)")
    p.add_argument("--flags", type=non_negative_int, nargs="+", help="flag counts: one for all sizes or one per size "
                   "(default: areas // 2)")
    p.add_argument("--planners", nargs="+", default=list(DEFAULT_PLANNERS), metavar="NAME",
                   help="backends (default: %(default)s)")
    p.add_argument("--timeout", type=timeout_seconds, default=30.0,
                   help="seconds per backend and size (default: %(default)s)")
    p.add_argument("--state-limit", type=state_limit, default=DEFAULT_STATE_LIMIT,
                   help="abstract states before the MDP enumeration stops (default: %(default)g)")
    p.add_argument("--seed", type=non_negative_int, default=0, help="generator seed (default: %(default)s)")
    p.add_argument("--out", type=path_arg, default="scale-results", help="output folder (default: %(default)s)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``planshape scale``."""
    from planshape.experiments.studies.scale import markdown_table, plot, run_scale, sizes, write_csv
    from planshape.planning import get_backend

    for name in args.planners:
        get_backend(name)  # an unknown name fails now, not after the first sizes
    size_list = sizes(args.areas, args.flags)
    out = check_output_folder(args.out)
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
