"""``planshape sweep CONFIG --grid name=v1,v2 ...``: a grid over one reproduction config's parameters."""

from __future__ import annotations

import argparse
import contextlib
import shlex
import sys
from pathlib import Path

from planshape.cli.executor_args import add_executor_arguments, executor_from_args
from planshape.cli.types import non_negative_int, output_folder, path_arg, positive_int


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``sweep`` command."""
    p = sub.add_parser(
        "sweep",
        help="run a grid over one reproduction config's parameters and write a table and plots",
        description="Run every point of a grid over the fields of one reproduction config (each point is the "
        "config with those fields replaced, named CONFIG@name=value,...) and write OUT/sweep.csv, sweep.md, "
        "plots/<param>.png and sweep.json, besides the runs and summary.csv of `planshape reproduce`. "
        "Restarting with the same --out reuses the runs whose fingerprint matches.",
    )
    p.add_argument("config", help="a reproduction config (e.g. fig3, fig7, level-c0; see `planshape reproduce`)")
    p.add_argument("--grid", action="append", metavar="NAME=V1,V2,...", default=[],
                   help="a config field and its values (repeat for a product grid), e.g. --grid alpha=0.05,0.1")
    p.add_argument("--shapings", nargs="+", metavar="SHAPING", help="the shapings to run (default: the config's)")
    p.add_argument("--runs", type=positive_int, help="runs per point and shaping (default: the config's)")
    p.add_argument("--episodes", type=positive_int, help="episodes per run (default: the config's)")
    p.add_argument("--out", type=output_folder, help="output folder (default results/sweep/CONFIG)")
    p.add_argument("--jobs", type=positive_int, default=None,
                   help="worker processes, or CPUs of a Ray started here (default: CPU count)")
    add_executor_arguments(p)
    p.add_argument("--seed", type=non_negative_int, default=None, help="base seed")
    p.add_argument("--yes", action="store_true", help="run a sweep of more than 10,000 runs")
    p.add_argument("--json", type=path_arg, metavar="OUT", help="also write the rows and settings here (atomically)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _command(argv: list[str]) -> str:
    return "planshape " + " ".join(shlex.quote(a) for a in argv)


def run(args: argparse.Namespace) -> int:
    """Run ``planshape sweep``."""
    from planshape.cli.common import check_outputs
    from planshape.errors import ConfigurationError
    from planshape.experiments.reproduction.runner import DEFAULT_SEED, RunInterrupted
    from planshape.experiments.sweep import (
        MAX_RUNS,
        base_config,
        count_runs,
        describe,
        grid_points,
        parse_grid,
        run_sweep,
    )
    from planshape.fileio import write_json_atomic

    base = base_config(args.config)
    grid = parse_grid(args.grid)
    points = grid_points(base, grid, shapings=args.shapings, runs=args.runs, episodes=args.episodes)
    n = count_runs(points)
    print(describe(base, grid, points), flush=True)
    if n > MAX_RUNS and not args.yes:
        raise ConfigurationError(f"the sweep is {n:,} runs, more than {MAX_RUNS:,}; make the grid smaller or "
                                 "pass --yes to run it")
    out = Path(args.out or f"results/sweep/{base.name}")
    check_outputs([args.json])
    seed = DEFAULT_SEED if args.seed is None else args.seed
    argv = sys.argv[1:] if sys.argv[1:2] == ["sweep"] else None
    if argv is None:
        parts = ["sweep", base.name, *(f"--grid={g}" for g in args.grid)]
        parts += ["--shapings", *args.shapings] if args.shapings else []
        parts += [f"--runs={args.runs}"] if args.runs else []
        parts += [f"--episodes={args.episodes}"] if args.episodes else []
        parts += [f"--seed={args.seed}"] if args.seed is not None else []
        argv = parts
    settings = {"command": _command(argv), "out": str(out), "runs": points[0].config.runs,
                "episodes": points[0].config.episodes, "shapings": list(points[0].config.shapings),
                "executor": args.executor, "address": args.address}
    executor = None
    if args.executor != "local" or args.address is not None:
        # Checked (and Ray started or joined) before any work, as in `planshape reproduce`; the
        # local default is made by run_configs, which sizes its pool to the runs left to do.
        executor = executor_from_args(args, args.jobs)
    try:
        with executor or contextlib.nullcontext():
            res = run_sweep(base, grid, out, shapings=args.shapings, runs=args.runs, episodes=args.episodes,
                            jobs=args.jobs, base_seed=seed, progress=not args.no_progress, settings=settings,
                            run_kwargs={"executor": executor})
    except RunInterrupted as exc:
        done = exc.stats.complete if exc.stats is not None else 0
        print(f"planshape sweep: interrupted ({exc}); {done} complete runs kept in {out}, run the same command "
              "to finish", file=sys.stderr)
        return 128 + exc.signum
    if args.json is not None:
        write_json_atomic(args.json, {"settings": dict(settings, base_seed=seed, ran=res.stats.ran,
                                                       reused=res.stats.skipped),
                                      "rows": res.files["rows"]})
    st = res.stats
    print(f"{st.jobs} runs ({st.ran} run, {st.skipped} already complete), {st.seconds:.1f} s; "
          f"{len(res.files['plots'])} plots in {out / 'plots'}")
    print(f"table: {res.files['md']}")
    return 0
