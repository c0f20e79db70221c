"""``planshape compare``: every planner backend on one task side by side, or on many tasks as a competition."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from planshape.cli.common import check_outputs, reading
from planshape.cli.executor_args import add_executor_arguments, executor_from_args
from planshape.cli.types import non_negative_int, path_arg, positive_int, timeout_seconds
from planshape.fileio import write_json_atomic


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``compare`` command."""
    p = sub.add_parser(
        "compare",
        help="run every planner backend on one task or many and compare plans (and, with --env, learning)",
        description="With one PROBLEM: solve DOMAIN/PROBLEM with each installed planner backend and print one "
        "table: status, plan length, cost, planning time, plan states, the flag order (flag domain) and the plan "
        "states not on the first optimal plan; with --env, also train with each plan. With several PROBLEMs, a "
        "FOLDER of problems or --corpus DIR: every backend on every problem, one table per problem and a summary "
        "per backend as in a planning competition (coverage, IPC quality score, cost against the best known, "
        "times). A backend that fails is a row with its status. A plan labelled optimal that costs more than "
        "another valid plan, and 'unsolvable' where another backend found a plan, are flagged as disagreements.",
    )
    p.add_argument("domain", nargs="?", metavar="DOMAIN", help="PDDL domain file (not with --corpus)")
    p.add_argument("problems", nargs="*", metavar="PROBLEM",
                   help="PDDL problem file(s), or a folder whose *.pddl files (other than domains) are the problems")
    p.add_argument("--corpus", type=path_arg, metavar="DIR",
                   help="compare on every DIR/<domain>/domain.pddl with the problem files beside it")
    p.add_argument("--planners", nargs="+", metavar="NAME",
                   help="backends to run, by space or comma (default: every installed one but 'file')")
    p.add_argument("--plan-file", type=path_arg, help="also compare this IPC plan file (as backend 'file'; one "
                   "problem only)")
    p.add_argument("--reader", default="up", choices=["up", "tarski"], help="PDDL reader (default: %(default)s)")
    p.add_argument("--timeout", type=timeout_seconds, default=60.0,
                   help="seconds per planner run (default: %(default)s)")
    p.add_argument("--jobs", type=positive_int, default=1,
                   help="planner runs at once, each in a worker process, and with --env trainings at once "
                   "(default: %(default)s)")
    p.add_argument("--json", type=path_arg, metavar="OUT", help="also write everything as JSON (atomically)")
    p.add_argument("--summary-only", action="store_true",
                   help="several problems: print the summary and the disagreements, not each problem's table")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    g = p.add_argument_group("learning (optional, one problem only)")
    g.add_argument("--env", metavar="PAIR_OR_ID",
                   help="train on this pair's world (e.g. correct, planshape/FlagMaze-v0)")
    g.add_argument("--runs", type=positive_int, default=10, help="runs per backend (default: %(default)s)")
    g.add_argument("--episodes", type=positive_int, default=2000, help="episodes per run (default: %(default)s)")
    g.add_argument("--learner", nargs="+", default=["sarsa"], choices=["sarsa", "dyna-q"],
                   help="learner(s) (default: %(default)s)")
    g.add_argument("--seed", type=non_negative_int, default=0, help="seed of the first run (default: %(default)s)")
    # The trainings, not the planner runs: those stay here, where their times are measured.
    add_executor_arguments(g)
    p.set_defaults(func=run, compare_parser=p)


def _planner_names(values: list[str] | None) -> list[str] | None:
    if not values:
        return None
    names = [n.strip() for v in values for n in v.split(",") if n.strip()]
    return names or None


def run(args: argparse.Namespace) -> int:
    """Run ``planshape compare``."""
    from planshape.experiments.studies.compare import check_planner_names, corpus_problems, problems_in

    parser: argparse.ArgumentParser = args.compare_parser
    # Unknown or repeated names are errors of the command line, not rows: checked before any planning.
    names = _planner_names(args.planners)
    if names is not None:
        check_planner_names(names)
    if args.corpus is not None:
        if args.domain is not None:
            parser.error(f"--corpus {args.corpus} takes no DOMAIN or PROBLEM, got {args.domain!r}")
        pairs = corpus_problems(args.corpus)
        single = False
    else:
        if args.domain is None or not args.problems:
            parser.error("give DOMAIN and PROBLEM (files, or a folder of problems), or --corpus DIR")
        pairs = problems_in(args.domain, args.problems)
        # One problem file keeps the one-task table (and its learning); a folder is a set of problems.
        single = len(args.problems) == 1 and len(pairs) == 1 and not _is_folder(args.problems[0])
    if args.env is None and (args.executor != "local" or args.address is not None):
        parser.error(f"--executor {args.executor} runs the trainings of --env; without --env there is nothing to run "
                     "on it (planner runs stay on this machine, where their times are measured)")
    if not single:
        for option, value in (("--env", args.env), ("--plan-file", args.plan_file)):
            if value is not None:
                parser.error(f"{option} {value} compares on one problem, but {len(pairs)} problem(s) were given")
    if single:
        if args.summary_only:
            parser.error("--summary-only is for several problems; with one problem the table is the summary")
        return _run_single(args, names)
    return _run_many(args, names, pairs)


def _is_folder(path: str) -> bool:
    from planshape.resources import resolve

    return resolve(path).is_dir()


def _run_single(args: argparse.Namespace, names: list[str] | None) -> int:
    from planshape.errors import PlanningError
    from planshape.experiments.studies.compare import (
        add_learning,
        add_low_level_cost,
        compare_planners,
        compare_problems,
        finish_rows,
        format_disagreements,
        format_table,
        resolve_env,
        run_backend,
    )
    from planshape.planning import load_task

    problem = args.problems[0]
    inputs = [args.domain, problem] + ([args.plan_file] if args.plan_file is not None else [])
    check_outputs([args.json], inputs=inputs)
    with reading(args.domain, problem):
        task = load_task(args.domain, problem, reader=args.reader)
    env = resolve_env(args.env) if args.env else None  # a bad name fails before the planning
    if args.jobs == 1:
        rows = compare_planners(task, names, timeout=args.timeout, plan_file=args.plan_file)
    else:
        cmp = compare_problems([(args.domain, problem)], names, timeout=args.timeout, jobs=args.jobs,
                               reader=args.reader, progress=not args.no_progress)
        rows = cmp.problems[0].rows
        if args.plan_file is not None:
            rows.append(run_backend(task, "file", args.timeout, args.plan_file))
        finish_rows(rows)
    if env:
        add_low_level_cost(rows, env)
        with executor_from_args(args, None if args.address is not None else args.jobs) as executor:
            add_learning(rows, task, env, learners=args.learner, runs=args.runs, episodes=args.episodes,
                         seed=args.seed, executor=executor)
    out = sys.stdout
    out.write(f"task {task.lifted.domain_name}/{task.name}: {len(rows)} backends, time-out {args.timeout:g} s")
    out.write(f"; learning on {env}, {args.runs} runs x {args.episodes} episodes\n\n" if env else "\n\n")
    out.write(format_table(rows))
    for r in rows:
        if r.message:
            out.write(f"\n{r.backend}: {r.message.splitlines()[0][:300]}")
    if any(r.message for r in rows):
        out.write("\n")
    solved = [r.backend for r in rows if r.plan is not None]
    by_up = [r.backend for r in rows if r.plan is not None and any(v.startswith("up:") for v in r.validated_by)]
    if solved:
        not_up = [n for n in solved if n not in by_up]
        checked = ", ".join(by_up) if by_up else "none"
        unchecked = f"; not checked by it: {', '.join(not_up)}" if not_up else ""
        out.write(f"\nevery plan was replayed to the goal by planshape; unified-planning's validator accepted "
                  f"{checked}{unchecked}\n")
    _write_footer(out, [r.backend for r in rows if r.deterministic is False], names is None)
    lines = [f"{r.backend} {r.disagreement}" for r in rows if r.disagreement]
    if lines:
        out.write("\n" + format_disagreements(lines))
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
                "disagreements": lines,
            },
        )
        out.write(f"\nwrote {args.json}\n")
    if not any(r.plan is not None for r in rows):
        out.flush()
        raise PlanningError(f"no backend found a plan for {task.name} (see the table for each one's status)")
    return 0


def _write_footer(out: Any, nondeterministic: list[str], defaults: bool) -> None:
    from planshape.experiments.studies.compare import not_installed_planners

    if nondeterministic:
        out.write(f"\nnon-deterministic: {', '.join(nondeterministic)} (their plans can differ from run to run)\n")
    missing = not_installed_planners() if defaults else []
    if missing:
        out.write("\nnot installed here, so not compared: "
                  + "; ".join(f"{n} ({hint})" if hint else n for n, hint in missing) + "\n")


def _run_many(args: argparse.Namespace, names: list[str] | None, pairs: list) -> int:
    from planshape.errors import PlanningError
    from planshape.experiments.studies.compare import (
        compare_problems,
        default_planners,
        format_disagreements,
        format_problem_table,
        format_summary,
    )

    check_outputs([args.json], inputs=[str(p) for pair in pairs for p in pair])
    out = sys.stdout
    shown = names or default_planners()
    out.write(f"compare: {len(pairs)} problem(s) x {len(shown)} backend(s), time-out {args.timeout:g} s per run, "
              f"{args.jobs} job(s), reader {args.reader}\nbackends: {', '.join(shown)}\n")
    out.flush()

    def show(pr: Any) -> None:
        if not args.summary_only:
            out.write("\n" + format_problem_table(pr))
            out.flush()

    cmp = compare_problems(pairs, names, timeout=args.timeout, jobs=args.jobs, reader=args.reader,
                           progress=not args.no_progress, on_result=show)
    not_read = [pr.label for pr in cmp.problems if pr.read_error]
    out.write(f"\nsummary over {len(cmp.problems)} problem(s)"
              + (f", {len(not_read)} not read ({', '.join(not_read)})" if not_read else "")
              + ": solved = coverage; quality = IPC score, sum of best known cost / cost (0 unsolved); "
              "at best = plans of the best known cost; cost/best = mean over solved; total = all runs' time, "
              "median = over solved\n\n")
    out.write(format_summary(cmp))
    _write_footer(out, [s.backend for s in cmp.summary if s.deterministic is False], names is None)
    agree, compared = cmp.optimal_agreement()
    out.write(f"\noptimal plans agree on cost on {agree} of the {compared} problem(s) with two or more of them\n")
    out.write("\n" + format_disagreements(cmp.disagreements))
    out.write(f"\nwall time {cmp.wall_time:.1f} s\n")
    if args.json is not None:
        write_json_atomic(args.json, cmp.to_json())
        out.write(f"wrote {args.json}\n")
    if cmp.disagreements:
        print(f"planshape compare: warning: {len(cmp.disagreements)} disagreement(s) between backends; "
              "see the end of the output", file=sys.stderr)
    if not any(r.plan is not None for pr in cmp.problems for r in pr.rows):
        out.flush()
        raise PlanningError("no backend found a plan for any problem (see the tables for each one's status)")
    return 0
