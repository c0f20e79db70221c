"""``planshape bench``: steps per second of the compiled engine vs the generic gymnasium path."""

from __future__ import annotations

import argparse


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``bench`` command."""
    p = sub.add_parser(
        "bench",
        help="measure the engine's and the generic path's throughput and estimate the full reproduction's time",
        description="Plan shaping on the correct world: steps/s of the numba engine and of FlagMazeEnv + "
        "ShapeReward + the Python learners, their ratio, and an estimate of the full reproduction's wall time "
        "(from one timed run of every experiment at --estimate-episodes episodes).",
    )
    p.add_argument("--episodes", type=int, default=5000, help="engine episodes per learner (default %(default)s)")
    p.add_argument("--generic-episodes", type=int, default=30, help="generic-path episodes (default %(default)s)")
    p.add_argument(
        "--estimate-episodes",
        type=int,
        default=100_000,
        help="episodes of the timed full set (1 run per experiment; 0 skips; default %(default)s)",
    )
    p.add_argument("--jobs", type=int, default=None, help="worker processes for the estimate")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``planshape bench``."""
    import os

    from planshape.experiments.studies.bench import engine_rate, generic_rate, measure_full_set

    print(f"{'learner':<8} {'engine steps/s':>15} {'generic steps/s':>16} {'ratio':>8}")
    for learner in ("sarsa", "dyna_q"):
        e, _ = engine_rate(learner, args.episodes)
        g, _ = generic_rate(learner, args.generic_episodes)
        print(f"{learner:<8} {e:>15,.0f} {g:>16,.0f} {e / g:>8.0f}")
    if args.estimate_episodes > 0:
        jobs = args.jobs or os.cpu_count() or 1
        est = measure_full_set(episodes=args.estimate_episodes, runs=1, jobs=jobs)
        print(
            f"\none run of every experiment at {args.estimate_episodes} episodes: {est['measured_seconds']:.0f} s, "
            f"{est['measured_steps']:,.0f} steps with {jobs} jobs; full reproduction (10 runs) estimated at "
            f"{est['estimated_full_seconds'] / 60:.1f} min"
        )
    return 0
