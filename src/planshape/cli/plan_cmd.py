"""``planshape plan``: the plan, its trajectory and each state's potential."""

from __future__ import annotations

import argparse
import sys

from planshape.cli.common import check_outputs, reading
from planshape.cli.types import finite_float, path_arg, timeout_seconds
from planshape.fileio import write_json_atomic
from planshape.planning import load_task, solve
from planshape.potentials import PlanPotential


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``plan`` command."""
    p = sub.add_parser(
        "plan",
        help="solve a PDDL task and print the plan, its trajectory and the Fig. 1 potential",
        description="Solve DOMAIN/PROBLEM with a planner backend (or read a plan file) and print the plan, "
        "the abstract trajectory and each plan state's potential.",
    )
    p.add_argument("domain", help="PDDL domain file")
    p.add_argument("problem", help="PDDL problem file")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--planner", default="fast-downward-opt", help="planner backend (default: %(default)s)")
    g.add_argument("--plan-file", type=path_arg, help="read this IPC plan file instead of planning")
    p.add_argument("--reader", default="up", choices=["up", "tarski"], help="PDDL reader (default: %(default)s)")
    p.add_argument("--timeout", type=timeout_seconds, default=60.0,
                   help="planner time-out in seconds (default: %(default)s)")
    p.add_argument("--scale", type=finite_float, default=1.0, help="potential scale omega (default: %(default)s)")
    p.add_argument("--json", type=path_arg, metavar="OUT", help="also write the plan and potential table as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``planshape plan``."""
    inputs = [args.domain, args.problem] + ([args.plan_file] if args.plan_file is not None else [])
    check_outputs([args.json], inputs=inputs)
    with reading(args.domain, args.problem):
        task = load_task(args.domain, args.problem, reader=args.reader)
    if args.plan_file is not None:
        plan = solve(task, "file", plan_file=args.plan_file)
    else:
        plan = solve(task, args.planner, timeout=args.timeout)
    potential = PlanPotential(plan.states, scale=args.scale)
    out = sys.stdout
    out.write(
        f"task {task.lifted.domain_name}/{task.name}: plan by {plan.backend} ({plan.status}), "
        f"{plan.length} steps, cost {plan.cost:g}, {plan.wall_time:.2f} s\n\n"
    )
    width = max((len(a) for a in plan.actions), default=0)
    out.write(f"{'step':>4}  {'action':<{width}}  {'potential':>9}  abstract state\n")
    rows = []
    for i, z in enumerate(plan.states):
        action = plan.actions[i - 1] if i > 0 else ""
        step = potential.step_of(z)
        value = potential.value_of_step(step)
        state = " ".join(sorted(z))
        out.write(f"{i:>4}  {action:<{width}}  {value:>9g}  {state}\n")
        rows.append({"step": i, "action": action or None, "plan_step": step, "potential": value, "state": sorted(z)})
    if args.json is not None:
        write_json_atomic(
            args.json,
            {
                "domain": task.domain_path,
                "problem": task.problem_path,
                "backend": plan.backend,
                "status": plan.status,
                "length": plan.length,
                "cost": plan.cost,
                "wall_time": plan.wall_time,
                "scale": args.scale,
                "actions": list(plan.actions),
                "trajectory": rows,
            },
        )
        out.write(f"\nwrote {args.json}\n")
    return 0
