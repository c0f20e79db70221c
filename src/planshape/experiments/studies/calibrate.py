"""Calibrate Dyna-Q's planning steps ``n`` against the paper's no-shaping Dyna-Q result.

The paper (Section VII-A2) reports that Dyna-Q without shaping collects 5.4 flags on
average (10 runs, 10^5 episodes) but does not give ``n``. :func:`calibrate` runs
no-shaping Dyna-Q on the correct world for several ``n`` and reports the final mean flags
(mean over runs of the last-1000-episodes mean), so the ``n`` closest to 5.4 can be chosen.

Run it with ``python -m planshape.experiments.studies.calibrate [--jobs 2] [--runs 10] [--episodes 100000]``.

The way to do this now is a sweep of the reproduction's ``fig7`` config, whose runs are stored,
fingerprinted and resumable like the reproduction's and whose table has 95 % intervals
(:mod:`planshape.experiments.sweep`)::

    planshape sweep fig7 --grid planning_steps=5,10,20 --shapings none

This module stays for its table and its own seeds (``SeedSequence([seed, n, run])``, not the
reproduction's), so its numbers are not the sweep's run for run.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence

import numpy as np

from planshape.experiments.executors import LocalExecutor
from planshape.experiments.stats import final_mean, final_window

#: The ``n`` values tried by default.
DEFAULT_NS: tuple[int, ...] = (1, 2, 5, 10, 20, 50)
#: The paper's no-shaping Dyna-Q final flags.
PAPER_FLAGS = 5.4


def _one(args: tuple[int, int, int, int, int]) -> tuple[int, int, float, float, float]:
    n, run, episodes, seed, last = args
    from planshape.experiments.compiled.engine import Learner, run_engine
    from planshape.experiments.compiled.tabulate import world_of

    world = world_of("correct")
    rng = np.random.default_rng(np.random.SeedSequence([seed, n, run]))
    t0 = time.perf_counter()
    res = run_engine(world, None, Learner(kind="dyna_q", planning_steps=n), episodes, rng)
    dt = time.perf_counter() - t0
    return n, run, final_mean(res.flags, last), final_mean(res.env_return, last), dt


def calibrate(
    ns: Sequence[int] = DEFAULT_NS,
    *,
    runs: int = 10,
    episodes: int = 100_000,
    jobs: int | None = None,
    seed: int = 2024,
    last: int | None = None,
) -> list[dict[str, float]]:
    """Run no-shaping Dyna-Q for each ``n`` and summarise the final flags.

    Args:
        ns: planning-step counts to try.
        runs: independent runs per ``n``.
        episodes: episodes per run.
        jobs: worker processes (default: the CPUs available; capped at them).
        seed: base seed.
        last: the final-performance window (default :func:`~planshape.experiments.stats.final_window`).

    Returns:
        One row per ``n``: ``n``, ``mean_flags``, ``min_flags``, ``max_flags``,
        ``runs_6_flags`` (runs whose final mean flags >= 5.5), ``mean_return``, ``seconds_per_run``.
    """
    window = final_window(episodes) if last is None else int(last)
    tasks = [(int(n), r, int(episodes), int(seed), window) for n in ns for r in range(runs)]
    results = []
    for _, result in LocalExecutor(jobs).map_unordered(_one, [(t,) for t in tasks]):
        if isinstance(result, BaseException):
            raise result
        results.append(result)
    results.sort()  # (n, run, ...): the order of the tasks, whichever finished first
    rows = []
    for n in ns:
        mine = [x for x in results if x[0] == n]
        flags = np.array([x[2] for x in mine])
        rows.append(
            {
                "n": int(n),
                "mean_flags": float(flags.mean()),
                "min_flags": float(flags.min()),
                "max_flags": float(flags.max()),
                "runs_6_flags": int((flags >= 5.5).sum()),
                "mean_return": float(np.mean([x[3] for x in mine])),
                "seconds_per_run": float(np.mean([x[4] for x in mine])),
            }
        )
    return rows


def format_table(rows: list[dict[str, float]]) -> str:
    """A Markdown table of :func:`calibrate`'s rows."""
    lines = [
        "| n | mean flags | min | max | runs with 6 flags | mean return | s/run |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['n']} | {r['mean_flags']:.2f} | {r['min_flags']:.2f} | {r['max_flags']:.2f} | "
            f"{r['runs_6_flags']} | {r['mean_return']:.1f} | {r['seconds_per_run']:.1f} |"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry: print the calibration table."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ns", type=int, nargs="+", default=list(DEFAULT_NS))
    p.add_argument("--runs", type=int, default=10)
    p.add_argument("--episodes", type=int, default=100_000)
    p.add_argument("--jobs", type=int, default=None)
    p.add_argument("--seed", type=int, default=2024)
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    rows = calibrate(args.ns, runs=args.runs, episodes=args.episodes, jobs=args.jobs, seed=args.seed)
    best = min(rows, key=lambda r: abs(r["mean_flags"] - PAPER_FLAGS))
    sys.stdout.write(
        format_table(rows)
        + f"\n\nclosest to the paper's {PAPER_FLAGS} flags: n = {best['n']} ({time.perf_counter() - t0:.0f} s total)\n"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
