"""``planshape show``: pictures of what the knowledge says (the flag maze's Φ and route; a plan's graph)."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from planshape.cli.common import check_outputs, reading
from planshape.cli.types import path_arg, timeout_seconds
from planshape.errors import ConfigurationError


def _png(text: str) -> str:
    # The picture is a PNG: refuse another suffix before any work, showing what was given.
    path = path_arg(text)
    if path.endswith(("/", os.sep)) or Path(path).suffix.lower() != ".png":
        raise argparse.ArgumentTypeError(f"the output must be a .png file, got {text!r}")
    return path


def _scale(text: str) -> float | str:
    if text == "auto":
        return text
    from planshape.cli.types import finite_float

    return finite_float(text)


def _common(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--planner", default=None, help="planner backend (default: the pair's plan file, else bfs)")
    g.add_argument("--plan-file", type=path_arg, help="read this IPC plan file instead of planning")
    p.add_argument("--timeout", type=timeout_seconds, default=60.0,
                   help="planner time-out in seconds (default: %(default)s)")
    p.add_argument("--scale", type=_scale, default=1.0, help="potential scale omega, or auto (default: %(default)s)")
    # Required: planshape never writes into the current folder unless told to.
    p.add_argument("--out", type=_png, required=True, metavar="FILE.png", help="the picture to write")


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``show`` command and its ``flags`` / ``plan`` subcommands."""
    p = sub.add_parser(
        "show",
        help="pictures: the flag maze's potential and route, or a plan's trajectory graph",
        description="Draw what the knowledge says. 'flags' draws a flag maze with the plan's route through its "
        "areas and a heatmap of the potential of every cell given the flags taken; 'plan' draws any task's plan "
        "as a graph of its abstract states with each state's potential.",
    )
    kinds = p.add_subparsers(dest="kind", metavar="KIND")
    f = kinds.add_parser("flags", help="a flag maze: map, the plan's route, and a heatmap of the potential")
    w = f.add_mutually_exclusive_group()
    w.add_argument("--pair", help="a pair of world and knowledge (default: correct; see docs/flag-maze.md)")
    w.add_argument("--map", help="a built-in map name or a .map file; the knowledge is --domain/--problem")
    f.add_argument("--domain", type=path_arg, help="with --map: PDDL domain (default: pddl/flags/domain.pddl)")
    f.add_argument("--problem", type=path_arg, help="with --map: PDDL problem (default: pddl/flags/problem.pddl)")
    f.add_argument("--potential", default="plan", help="a potential of planshape.potentials (default: %(default)s)")
    f.add_argument("--flags", default="", help="flags already taken, e.g. A,C (default: none)")
    _common(f)
    f.set_defaults(func=run_flags)
    g = kinds.add_parser("plan", help="a plan's abstract trajectory as a graph, with each state's potential")
    g.add_argument("domain", help="PDDL domain file")
    g.add_argument("problem", help="PDDL problem file")
    g.add_argument("--potential", default="plan", help="a potential of planshape.potentials (default: %(default)s)")
    g.add_argument("--per-row", type=_per_row, default=6, help="nodes per row (default: %(default)s)")
    _common(g)
    g.set_defaults(func=run_plan)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def _per_row(text: str) -> int:
    from planshape.cli.types import positive_int

    n = positive_int(text)
    if n < 2:
        raise argparse.ArgumentTypeError(f"expected at least 2 nodes per row, got {text!r}")
    return n


def _plan(task: Any, args: argparse.Namespace, default_file: str | None) -> Any:
    from planshape.planning import solve

    if args.plan_file is not None:
        return solve(task, "file", plan_file=args.plan_file)
    if args.planner is None and default_file is not None:
        return solve(task, "file", plan_file=default_file)
    return solve(task, args.planner or "bfs", timeout=args.timeout)


def _potential(name: str, task: Any, plan: Any, scale: float | str, max_return: float,
               predicates: Any = None) -> Any:
    from planshape.potentials import POTENTIALS, build_potential, potential_options

    if name not in POTENTIALS:
        raise ConfigurationError(f"unknown potential {name!r}; known potentials: {', '.join(POTENTIALS)}")
    accepted = potential_options(name)
    options: dict[str, Any] = {}
    if "count_predicates" in accepted and predicates is not None:
        options["count_predicates"] = ("taken",)
    if name == "mdp-return":
        from planshape.envs.maze_map import FLAG_REWARD

        options |= {"end_atoms": [a for a in task.goal if a.startswith("robot-in(")], "reward_per_atom": FLAG_REWARD}
    return build_potential(name, task, plan, scale=scale, max_return=max_return, predicates=predicates, **options)


def run_flags(args: argparse.Namespace) -> int:
    """Run ``planshape show flags``."""
    from planshape.envs import ABSTRACT_PREDICATES, get_pair, load_map
    from planshape.envs.draw import check_flags, draw_maze, plan_areas, save_png
    from planshape.planning import load_task
    from planshape.resources import pddl_path

    if args.map is None and (args.domain is not None or args.problem is not None):
        raise ConfigurationError("--domain and --problem go with --map (a --pair brings its own knowledge)")
    if args.map is not None:
        fmap = load_map(args.map)
        domain = args.domain or str(pddl_path("flags/domain.pddl"))
        problem = args.problem or str(pddl_path("flags/problem.pddl"))
        default_file, what = None, f"map {args.map}"
    else:
        pair = get_pair(args.pair or "correct")
        fmap = load_map(pair.map_name)
        domain, problem = str(pddl_path(pair.domain)), str(pddl_path(pair.problem))
        default_file = str(pddl_path(pair.plan_file)) if pair.plan_file else None
        what = f"pair {pair.name}"
    flags = check_flags(fmap, [f for f in args.flags.split(",") if f.strip()])
    inputs = [domain, problem] + ([args.plan_file] if args.plan_file is not None else [])
    check_outputs([args.out], inputs=inputs)
    with reading(domain, problem):
        task = load_task(domain, problem)
    plan = _plan(task, args, default_file)
    plan_areas(plan, fmap)  # the plan's areas are the map's, or a clear error now
    pot = _potential(args.potential, task, plan, args.scale, fmap.max_return, ABSTRACT_PREDICATES)
    taken = " ".join(f.removeprefix("flag").upper() for f in flags) or "none"
    title = f"{what}: {args.potential} potential, flags taken: {taken}; plan by {plan.backend}, {plan.length} steps"
    save_png(draw_maze(fmap, potential=pot, flags=flags, plan=plan, title=title), args.out)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


def run_plan(args: argparse.Namespace) -> int:
    """Run ``planshape show plan``."""
    from planshape.planning import load_task
    from planshape.potentials.draw import draw_plan_graph, save_png

    inputs = [args.domain, args.problem] + ([args.plan_file] if args.plan_file is not None else [])
    check_outputs([args.out], inputs=inputs)
    with reading(args.domain, args.problem):
        task = load_task(args.domain, args.problem)
    plan = _plan(task, args, None)
    pot = _potential(args.potential, task, plan, args.scale, 1.0)
    title = (f"{task.lifted.domain_name}/{task.name}: plan by {plan.backend}, {plan.length} steps, "
             f"{args.potential} potential")
    save_png(draw_plan_graph(plan, pot, per_row=args.per_row, title=title), args.out)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0
