"""``planshape generate``: random flag problems, and the cost-aware flag PDDL of a pair."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from planshape.cli.common import check_output_folder, check_outputs
from planshape.cli.types import non_negative_int, path_arg, positive_int
from planshape.errors import OutputPathError
from planshape.fileio import write_text_atomic


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``generate`` command and its ``flags`` / ``costs`` subcommands."""
    p = sub.add_parser(
        "generate",
        help="generate PDDL: random flag problems, or cost-aware flag tasks of a maze",
        description="Generate PDDL files. 'flags' writes a random solvable problem for pddl/flags/domain.pddl; "
        "'costs' writes the cost-aware domain and problem of a pair's maze (moves between key points cost "
        "their low-level BFS distance).",
    )
    kinds = p.add_subparsers(dest="kind", metavar="KIND")
    f = kinds.add_parser("flags", help="a random flag problem (connected doors, flags, start, goal)")
    f.add_argument("--areas", type=positive_int, required=True, help="number of areas")
    f.add_argument("--flags", type=non_negative_int, required=True, help="number of flags")
    f.add_argument("--seed", type=non_negative_int, default=0, help="random seed (default: %(default)s)")
    f.add_argument("--extra-doors", type=non_negative_int, help="doors beyond the spanning tree (default: areas // 4)")
    f.add_argument("--out", type=path_arg, metavar="FILE", help="write here instead of standard output")
    f.add_argument("--force", action="store_true", help="replace --out if it exists")
    f.set_defaults(func=run_flags)
    c = kinds.add_parser("costs", help="the cost-aware flag domain and problem of a pair's maze")
    c.add_argument("pair", nargs="?", default="correct", help="pair name (default: %(default)s)")
    # Required: planshape never writes into the current folder unless told to.
    c.add_argument("--out", type=path_arg, required=True, metavar="DIR",
                   help="output folder (e.g. --out . for the current one)")
    c.add_argument("--force", action="store_true", help="replace domain.pddl / problem*.pddl there if they exist")
    c.set_defaults(func=run_costs)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def run_flags(args: argparse.Namespace) -> int:
    """Run ``planshape generate flags``."""
    from planshape.envs.generate import generate_flags_problem

    if args.out is not None:
        out = Path(args.out)
        if (out.exists() or out.is_symlink()) and not args.force:
            raise OutputPathError(f"{out} exists; pass --force to replace it")
        check_outputs([args.out])
    text = generate_flags_problem(args.areas, args.flags, args.seed, extra_doors=args.extra_doors)
    if args.out is not None:
        write_text_atomic(out, text)
        print(f"wrote {out} ({args.areas} areas, {args.flags} flags, seed {args.seed})", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return 0


def run_costs(args: argparse.Namespace) -> int:
    """Run ``planshape generate costs``."""
    from planshape.envs.flag_costs import write_cost_pddl

    check_output_folder(args.out)
    dom, prob = write_cost_pddl(args.pair, args.out, overwrite=args.force)
    print(f"wrote {dom} and {prob}")
    return 0
