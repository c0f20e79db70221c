"""``planshape compare``: every planner backend on one task, side by side."""

from __future__ import annotations

import argparse
import sys

from planshape.cli.common import check_outputs, reading
from planshape.cli.types import non_negative_int, path_arg, positive_int, timeout_seconds
from planshape.fileio import write_json_atomic


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``compare`` command."""
    p = sub.add_parser(
        "compare",
        help="run every planner backend on a task and compare plans (and, with --env, learning)",
        description="Solve DOMAIN/PROBLEM with each planner backend and print one table: status, plan length, "
        "cost, planning time, plan states, the flag order (flag domain) and the plan states not on the first "
        "optimal plan. A backend that fails is a row with its status. With --env, also train with each plan.",
    )
    p.add_argument("domain", help="PDDL domain file")
    p.add_argument("problem", help="PDDL problem file")
    p.add_argument("--planners", nargs="+", metavar="NAME", help="backends to run (default: every one but 'file')")
    p.add_argument("--plan-file", type=path_arg, help="also compare this IPC plan file (as backend 'file')")
    p.add_argument("--reader", default="up", choices=["up", "tarski"], help="PDDL reader (default: %(default)s)")
    p.add_argument("--timeout", type=timeout_seconds, default=60.0, help="seconds per backend (default: %(default)s)")
    p.add_argument("--json", type=path_arg, metavar="OUT", help="also write the rows as JSON")
    g = p.add_argument_group("learning (optional)")
    g.add_argument("--env", metavar="PAIR_OR_ID",
                   help="train on this pair's world (e.g. correct, planshape/FlagMaze-v0)")
    g.add_argument("--runs", type=positive_int, default=10, help="runs per backend (default: %(default)s)")
    g.add_argument("--episodes", type=positive_int, default=2000, help="episodes per run (default: %(default)s)")
    g.add_argument("--learner", nargs="+", default=["sarsa"], choices=["sarsa", "dyna-q"],
                   help="learner(s) (default: %(default)s)")
    g.add_argument("--seed", type=non_negative_int, default=0, help="seed of the first run (default: %(default)s)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``planshape compare``."""
    from planshape.errors import PlanningError
    from planshape.experiments.studies.compare import (
        add_learning,
        add_low_level_cost,
        compare_planners,
        format_table,
        resolve_env,
    )
    from planshape.planning import get_backend, load_task

    # An unknown name is an error of the command line, not a row: checked before any planning.
    for name in args.planners or []:
        get_backend(name)
    inputs = [args.domain, args.problem] + ([args.plan_file] if args.plan_file is not None else [])
    check_outputs([args.json], inputs=inputs)
    with reading(args.domain, args.problem):
        task = load_task(args.domain, args.problem, reader=args.reader)
    plan_file = args.plan_file
    env = resolve_env(args.env) if args.env else None  # a bad name fails before the planning
    rows = compare_planners(task, args.planners, timeout=args.timeout, plan_file=plan_file)
    if env:
        add_low_level_cost(rows, env)
        add_learning(rows, task, env, learners=args.learner, runs=args.runs, episodes=args.episodes, seed=args.seed)
    out = sys.stdout
    out.write(f"task {task.lifted.domain_name}/{task.name}: {len(rows)} backends, time-out {args.timeout:g} s")
    out.write(f"; learning on {env}, {args.runs} runs x {args.episodes} episodes\n\n" if env else "\n\n")
    out.write(format_table(rows))
    for r in rows:
        if r.message:
            out.write(f"\n{r.backend}: {r.message.splitlines()[0][:300]}")
    if any(r.message for r in rows):
        out.write("\n")
    if args.json is not None:
        write_json_atomic(
            args.json,
            {
                "domain": task.domain_path,
                "problem": task.problem_path,
                "timeout": args.timeout,
                "env": env,
                "runs": args.runs if env else None,
                "episodes": args.episodes if env else None,
                "rows": [r.to_json() for r in rows],
            },
        )
        out.write(f"\nwrote {args.json}\n")
    if not any(r.plan is not None for r in rows):
        out.flush()
        raise PlanningError(f"no backend found a plan for {task.name} (see the table for each one's status)")
    return 0
