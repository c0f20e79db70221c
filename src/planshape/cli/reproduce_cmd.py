"""``planshape reproduce``: run the paper's experiments and write arrays, CSV, plots and report.md."""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from pathlib import Path

from planshape.cli.executor_args import add_executor_arguments, executor_from_args
from planshape.cli.types import non_negative_int, output_folder, positive_int

#: ``--quick``: runs and episodes per experiment, over the configs of
#: :data:`planshape.experiments.reproduction.configs.QUICK` when ``--only`` is not given (every
#: config but the level sweep's intermediate constants; about 35 s of compute, under 30 s on 2 cores).
QUICK_RUNS = 3
QUICK_EPISODES = 3000


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``reproduce`` command."""
    p = sub.add_parser(
        "reproduce",
        help="reproduce the paper's experiments (Section VII) and write a report",
        description="Run the experiments of Grzes & Kudenko (SARSA / Dyna-Q x five shapings on the correct and "
        "wrong-knowledge pairs), then write out/runs/**.npz, summary.csv, config.json, plots/*.png and report.md. "
        "Restarting with the same --out skips complete runs.",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help=f"{QUICK_RUNS} runs x {QUICK_EPISODES} episodes of a short form of every family: the level sweep at "
        "c = 0, 84, 600 only (default out: results/quick)",
    )
    p.add_argument("--only", nargs="+", metavar="NAME",
                   help="experiments or aliases (fig3, fig7, fig8, paper, variants, level, sensitivity, maps, ...)")
    p.add_argument("--runs", type=positive_int, help="runs per experiment (default 10)")
    p.add_argument("--episodes", type=positive_int, help="episodes per run (default 100000)")
    p.add_argument("--jobs", type=positive_int, default=None,
                   help="worker processes, or CPUs of a Ray started here (default: CPU count)")
    add_executor_arguments(p)
    p.add_argument("--out", type=output_folder, help="output folder (default results/reproduce, or results/quick)")
    p.add_argument("--seed", type=non_negative_int, default=None, help="base seed")
    p.add_argument("--planning-steps", type=non_negative_int, default=None,
                   help="Dyna-Q's n (default from planshape.agents)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``planshape reproduce``."""
    from planshape.experiments.reproduction.configs import QUICK, select_configs
    from planshape.experiments.reproduction.plots import make_plots
    from planshape.experiments.reproduction.report import write_report
    from planshape.experiments.reproduction.runner import (
        DEFAULT_SEED,
        RunInterrupted,
        lock_output,
        run_configs,
        terminate_raises,
    )

    runs, episodes = args.runs, args.episodes
    only = args.only
    if args.quick:
        runs = runs or QUICK_RUNS
        episodes = episodes or QUICK_EPISODES
        only = only or list(QUICK)
    out = Path(args.out or ("results/quick" if args.quick else "results/reproduce"))
    extra = {} if args.planning_steps is None else {"planning_steps": args.planning_steps}
    configs = select_configs(only, runs=runs, episodes=episodes, **extra)
    seed = DEFAULT_SEED if args.seed is None else args.seed
    executor = None
    if args.executor != "local" or args.address is not None:
        # Checked (and Ray started or joined) before any work; the local default is made by
        # run_configs, which sizes its pool to the runs left to do.
        executor = executor_from_args(args, args.jobs)
    t0 = time.perf_counter()
    # One lock over the runs, the plots and the report: a second reproduce into --out fails at once.
    with lock_output(out), terminate_raises(), executor or contextlib.nullcontext():
        try:
            stats = run_configs(configs, out, jobs=args.jobs, base_seed=seed, progress=not args.no_progress,
                                executor=executor)
        except RunInterrupted as exc:
            # The complete runs are kept; the report and plots describe them, as summary.csv does.
            if exc.stats is not None and exc.stats.described:
                make_plots(out, exc.stats.described)
                write_report(out, exc.stats.described)
            done = exc.stats.complete if exc.stats is not None else 0
            print(
                f"planshape reproduce: interrupted ({exc}); {done} complete runs kept in {out}, "
                "run the same command to finish",
                file=sys.stderr,
            )
            return 128 + exc.signum
        plots = make_plots(out, stats.described)
        report = write_report(out, stats.described)
    total = time.perf_counter() - t0
    print(
        f"{stats.jobs} runs ({stats.ran} run, {stats.skipped} already complete), {stats.total_steps:,} steps, "
        f"{total:.1f} s; {len(plots)} plots in {out / 'plots'}"
    )
    print(f"report: {report}")
    return 0
