"""``planshape reproduce``: run the paper's experiments and write arrays, CSV, plots and report.md."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

#: ``--quick``: runs and episodes per experiment (about a minute on 2 cores).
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
        help=f"{QUICK_RUNS} runs x {QUICK_EPISODES} episodes (default out: results/quick)",
    )
    p.add_argument("--only", nargs="+", metavar="NAME", help="experiments or aliases (fig3, fig7, fig8, ...)")
    p.add_argument("--runs", type=int, help="runs per experiment (default 10)")
    p.add_argument("--episodes", type=int, help="episodes per run (default 100000)")
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default: CPU count)")
    p.add_argument("--out", help="output folder (default results/reproduce, or results/quick)")
    p.add_argument("--seed", type=int, default=None, help="base seed")
    p.add_argument("--planning-steps", type=int, default=None, help="Dyna-Q's n (default from planshape.agents)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``planshape reproduce``."""
    from planshape.experiments.reproduction.configs import select_configs
    from planshape.experiments.reproduction.plots import make_plots
    from planshape.experiments.reproduction.report import write_report
    from planshape.experiments.reproduction.runner import DEFAULT_SEED, run_configs

    runs, episodes = args.runs, args.episodes
    if args.quick:
        runs = runs or QUICK_RUNS
        episodes = episodes or QUICK_EPISODES
    out = Path(args.out or ("results/quick" if args.quick else "results/reproduce"))
    extra = {} if args.planning_steps is None else {"planning_steps": args.planning_steps}
    configs = select_configs(args.only, runs=runs, episodes=episodes, **extra)
    seed = DEFAULT_SEED if args.seed is None else args.seed
    t0 = time.perf_counter()
    stats = run_configs(configs, out, jobs=args.jobs, base_seed=seed, progress=not args.no_progress)
    plots = make_plots(out, configs)
    report = write_report(out, configs)
    total = time.perf_counter() - t0
    print(
        f"{stats.jobs} runs ({stats.ran} run, {stats.skipped} already complete), {stats.total_steps:,} steps, "
        f"{total:.1f} s; {len(plots)} plots in {out / 'plots'}"
    )
    print(f"report: {report}")
    return 0
