"""``planshape bench``: engine vs generic path throughput; ``planshape bench wrapper``: ShapeReward's cost."""

from __future__ import annotations

import argparse

from planshape.cli.types import non_negative_int, positive_int


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``bench`` command."""
    p = sub.add_parser(
        "bench",
        help="measure the engine's and the generic path's throughput and estimate the full reproduction's time",
        description="Plan shaping on the correct world: steps/s of the numba engine and of FlagMazeEnv + "
        "ShapeReward + the Python learners, their ratio, and an estimate of the full reproduction's wall time "
        "(from one timed run of every experiment at --estimate-episodes episodes). "
        "'planshape bench wrapper' instead times one gymnasium env raw, under TransformReward and under "
        "ShapeReward (a cheap abstraction and a tiny PDDL task), on one fixed action sequence, and prints "
        "the µs per step of each, what each wrapper adds and the ratio to the raw env.",
    )
    p.add_argument(
        "mode",
        nargs="?",
        choices=["engine", "wrapper"],
        default="engine",
        help="engine: the engine against the generic path (default); wrapper: the cost of ShapeReward per step",
    )
    p.add_argument("--episodes", type=positive_int, default=5000,
                   help="engine episodes per learner (default %(default)s)")
    p.add_argument("--generic-episodes", type=positive_int, default=30,
                   help="generic-path episodes (default %(default)s)")
    p.add_argument(
        "--estimate-episodes",
        type=non_negative_int,
        default=100_000,
        help="episodes of the timed full set (1 run per experiment; 0 skips; default %(default)s)",
    )
    p.add_argument("--jobs", type=positive_int, default=None, help="worker processes for the estimate")
    wrapper = p.add_argument_group("wrapper mode")
    wrapper.add_argument("--env", default="Taxi-v4", help="Taxi-v4 (default) or FrozenLake-v1")
    wrapper.add_argument("--steps", type=positive_int, default=100_000, help="steps per variant (default %(default)s)")
    wrapper.add_argument("--block", type=positive_int, default=1000, help="steps per timed block (default %(default)s)")
    wrapper.add_argument("--seed", type=non_negative_int, default=0,
                         help="seeds the resets and the actions (default %(default)s)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``planshape bench``."""
    import os

    if args.mode == "wrapper":
        return run_wrapper(args)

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


def run_wrapper(args: argparse.Namespace) -> int:
    """Run ``planshape bench wrapper``."""
    from planshape.experiments.studies.bench import wrapper_overhead

    t = wrapper_overhead(args.env, args.steps, block=args.block, seed=args.seed)
    print(
        f"{t.env_id}: {t.steps:,} steps per variant, the same actions; medians over {t.steps // t.block} blocks "
        f"of {t.block} steps"
    )
    print(f"{'variant':<16} {'µs/step':>8} {'added µs/step':>14} {'ratio':>6}")
    print(f"{'raw env':<16} {t.raw_us:>8.2f} {'':>14} {1.0:>6.2f}")
    print(f"{'TransformReward':<16} {t.transform_us:>8.2f} {t.transform_overhead_us:>14.2f} "
          f"{t.transform_us / t.raw_us:>6.2f}")
    print(f"{'ShapeReward':<16} {t.shape_us:>8.2f} {t.shape_overhead_us:>14.2f} {t.ratio:>6.2f}")
    return 0
