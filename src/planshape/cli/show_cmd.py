"""``planshape show``: pictures of what the knowledge says (the flag maze's Φ and route; a plan's graph; the doors).

``show knowledge`` draws a flag maze's knowledge (its ``next-to`` doors) over the map, and with
``--revised`` or ``--revise`` what a knowledge revision added and removed.
"""

from __future__ import annotations

import argparse
import os
import sys
import textwrap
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


def _world_options(p: argparse.ArgumentParser) -> None:
    """--pair, or --map with --domain/--problem: the flag maze and its knowledge (read by ``_maze_knowledge``)."""
    w = p.add_mutually_exclusive_group()
    w.add_argument("--pair", help="a pair of world and knowledge (default: correct; see docs/flag-maze.md)")
    w.add_argument("--map", help="a built-in map name or a .map file; the knowledge is --domain/--problem")
    p.add_argument("--domain", type=path_arg, help="with --map: PDDL domain (default: pddl/flags/domain.pddl)")
    p.add_argument("--problem", type=path_arg, help="with --map: PDDL problem (default: pddl/flags/problem.pddl)")


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``show`` command and its ``flags`` / ``plan`` / ``knowledge`` subcommands."""
    p = sub.add_parser(
        "show",
        help="pictures: the flag maze's potential and route, a plan's trajectory graph, the knowledge's doors",
        description="Draw what the knowledge says. 'flags' draws a flag maze with the plan's route through its "
        "areas and a heatmap of the potential of every cell given the flags taken; 'plan' draws any task's plan "
        "as a graph of its abstract states with each state's potential; 'knowledge' draws a flag maze's "
        "knowledge (its next-to doors) over the map, and what a knowledge revision added and removed.",
    )
    kinds = p.add_subparsers(dest="kind", metavar="KIND")
    f = kinds.add_parser("flags", help="a flag maze: map, the plan's route, and a heatmap of the potential")
    _world_options(f)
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
    k = kinds.add_parser("knowledge", help="a flag maze's doors as the knowledge says, before and after revision")
    _world_options(k)
    r = k.add_mutually_exclusive_group()
    r.add_argument("--revised", type=path_arg, metavar="REVISED.pddl",
                   help="a revised problem (as env.write_revised_problem writes it): draw the doors it added and "
                   "removed")
    r.add_argument("--revise", action="store_true",
                   help="with a pair: run SARSA with the compiled knowledge revision and draw what it changed")
    k.add_argument("--episodes", type=_positive, default=None,
                   help=f"with --revise: episodes of the run (default: {REVISE_EPISODES})")
    k.add_argument("--seed", type=_int, default=None, help="with --revise: the run's seed (default: 0)")
    k.add_argument("--planner", default=None,
                   help="planner of the route (default: the pair's plan file without a revision, else bfs)")
    k.add_argument("--timeout", type=timeout_seconds, default=60.0,
                   help="planner time-out in seconds (default: %(default)s)")
    k.add_argument("--no-route", action="store_true", help="do not plan nor draw the route")
    k.add_argument("--out", type=_png, required=True, metavar="FILE.png", help="the picture to write")
    k.set_defaults(func=run_knowledge)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


#: ``show knowledge --revise``: episodes of the run by default (SARSA revises both pairs within 100).
REVISE_EPISODES = 2000
#: ``show knowledge --revise``: time steps in a plan state before its expected move counts as refuted.
REVISE_ATTEMPTS = 200


def _positive(text: str) -> int:
    from planshape.cli.types import positive_int

    return positive_int(text)


def _int(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None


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


def _maze_knowledge(args: argparse.Namespace) -> tuple[Any, Any, str, str, str | None, str]:
    """``(pair or None, map, domain, problem, the pair's plan file or None, a name for messages)`` of --pair / --map."""
    from planshape.envs import get_pair, load_map
    from planshape.resources import pddl_path

    if args.map is None and (args.domain is not None or args.problem is not None):
        raise ConfigurationError("--domain and --problem go with --map (a --pair brings its own knowledge)")
    if args.map is not None:
        fmap = load_map(args.map)
        domain = args.domain or str(pddl_path("flags/domain.pddl"))
        problem = args.problem or str(pddl_path("flags/problem.pddl"))
        return None, fmap, domain, problem, None, f"map {args.map}"
    pair = get_pair(args.pair or "correct")
    plan_file = str(pddl_path(pair.plan_file)) if pair.plan_file else None
    return (pair, load_map(pair.map_name), str(pddl_path(pair.domain)), str(pddl_path(pair.problem)), plan_file,
            f"pair {pair.name}")


def run_flags(args: argparse.Namespace) -> int:
    """Run ``planshape show flags``."""
    from planshape.envs import ABSTRACT_PREDICATES
    from planshape.envs.draw import check_flags, draw_maze, plan_areas, save_png
    from planshape.planning import load_task

    _, fmap, domain, problem, default_file, what = _maze_knowledge(args)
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


def _same_objects(before: Any, after: Any, revised: str, problem: str) -> None:
    # A revision changes static facts only: a revised problem with other objects, another goal or
    # other fluent facts (or of another domain) is not a revision of this knowledge, and its picture
    # would say something false.
    if after.lifted.domain_name != before.lifted.domain_name:
        raise ConfigurationError(
            f"{revised} is a problem of domain {after.lifted.domain_name!r}, the knowledge {problem} of "
            f"{before.lifted.domain_name!r}: it is not a revision of it"
        )
    if after.objects != before.objects:
        extra = sorted(set(after.objects) - set(before.objects))
        missing = sorted(set(before.objects) - set(after.objects))
        retyped = sorted(o for o in set(after.objects) & set(before.objects) if after.objects[o] != before.objects[o])
        kinds = (("objects it adds", extra), ("objects it lacks", missing), ("objects of another type", retyped))
        what = "; ".join(f"{label}: {', '.join(names)}" for label, names in kinds if names)
        raise ConfigurationError(
            f"{revised} does not fit the knowledge {problem} (a revision keeps the objects): {what}"
        )
    if after.goal != before.goal:
        raise ConfigurationError(f"{revised} has another goal than the knowledge {problem}: a revision keeps the goal")
    from planshape.atoms import predicate_of

    fluent = sorted(a for a in after.init ^ before.init if predicate_of(a) in before.fluent_predicates)
    if fluent:
        raise ConfigurationError(
            f"{revised} changes facts actions change ({', '.join(fluent)}) of the knowledge {problem}: "
            "a revision changes static facts only"
        )


def _changes(before: Any, after: Any) -> str:
    added = sorted(after.init - before.init)
    removed = sorted(before.init - after.init)
    parts = ([f"added {', '.join(added)}"] if added else []) + ([f"removed {', '.join(removed)}"] if removed else [])
    return "; ".join(parts) or "no change"


def run_knowledge(args: argparse.Namespace) -> int:
    """Run ``planshape show knowledge``."""
    from planshape.envs.draw import draw_knowledge, next_to_pairs, save_png
    from planshape.errors import NoPlanFoundError, UnsolvableError
    from planshape.planning import get_backend, load_task, solve

    if args.revise and args.map is not None:
        raise ConfigurationError("--revise runs on a --pair (its world and knowledge); with --map use --revised")
    if not args.revise and (args.episodes is not None or args.seed is not None):
        raise ConfigurationError("--episodes and --seed go with --revise")
    if args.planner is not None:
        get_backend(args.planner)  # an unknown name fails now, not after a run that may never replan
    pair, fmap, domain, problem, default_file, what = _maze_knowledge(args)
    inputs = [domain, problem] + ([args.revised] if args.revised is not None else [])
    check_outputs([args.out], inputs=inputs)
    with reading(domain, problem):
        before = load_task(domain, problem)
    next_to_pairs(before, fmap)  # flag-maze knowledge that fits the map, or a clear error before any run
    after, plan, note = None, None, ""
    if args.revised is not None:
        with reading(args.revised):
            after = load_task(domain, args.revised)
        _same_objects(before, after, args.revised, problem)
        note = f"before and after {Path(args.revised).name}: {_changes(before, after)}"
    elif args.revise:
        from planshape.experiments.compiled.engine import Learner
        from planshape.experiments.compiled.revise import run_with_revision
        from planshape.planning.revision import Revision

        assert pair is not None  # --revise with --map was refused above
        episodes = REVISE_EPISODES if args.episodes is None else args.episodes
        seed = 0 if args.seed is None else args.seed
        run = run_with_revision(pair.name, Learner("sarsa"), episodes, rng=seed,
                                revision=Revision(attempts=REVISE_ATTEMPTS), planner=args.planner or "bfs",
                                timeout=args.timeout)
        after = run.task
        for event in run.events:
            state = f"in effect from episode {event.episode}" if event.applied else "not applied"
            print(f"revision: {event.event.message} ({state})", file=sys.stderr)
        applied = sum(e.applied for e in run.events)
        note = (f"before and after revision (SARSA, {episodes} episodes, seed {seed}, {applied} revision(s)): "
                f"{_changes(before, after)}")
        if not args.no_route:
            plan = run.plan
    final = before if after is None else after
    if not args.no_route and plan is None:
        try:
            if args.planner is None and after is None and default_file is not None:
                plan = solve(final, "file", plan_file=default_file)
            else:
                plan = solve(final, args.planner or "bfs", timeout=args.timeout)
        except (UnsolvableError, NoPlanFoundError) as exc:  # the picture still shows the doors
            print(f"no route drawn: the knowledge has no plan ({exc})", file=sys.stderr)
    route = f"; plan by {plan.backend}, {plan.length} steps" if plan is not None else ""
    title = f"{what}: knowledge" + (f" {note}" if note else "") + route
    # Long lists of facts: wrap the title rather than let it run off the figure.
    fig = draw_knowledge(fmap, before, after, plan=plan, title="\n".join(textwrap.wrap(title, 110)))
    save_png(fig, args.out)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0
