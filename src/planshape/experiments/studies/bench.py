"""Throughput of the engine and the generic path, a wall-time estimate, and the wrapper's cost.

Both paths run the same experiment: plan shaping (Fig. 5 plan) on the correct world. The
generic path is ``FlagMazeEnv`` + :class:`~planshape.wrappers.ShapeReward` + the Python
learners of :mod:`planshape.agents`. :func:`wrapper_overhead` times one gymnasium env raw,
under ``TransformReward`` and under ``ShapeReward`` with a cheap abstraction, on one fixed
action sequence.
"""

from __future__ import annotations

import statistics
import tempfile
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from planshape.experiments.compiled.engine import Learner, run_engine
from planshape.experiments.compiled.tabulate import world_of
from planshape.experiments.reproduction.configs import ExperimentConfig, select_configs
from planshape.experiments.reproduction.runner import shaping_for


def _plan_config(learner: str) -> ExperimentConfig:
    return ExperimentConfig("bench", "bench", "correct", learner, shapings=("plan",))


def engine_rate(learner: str, episodes: int, seed: int = 0) -> tuple[float, int]:
    """``(steps per second, steps)`` of the engine (compile excluded by a warm-up run)."""
    cfg = _plan_config(learner)
    shaping, _ = shaping_for(cfg, "plan")
    world = world_of("correct")
    lr = Learner(kind=learner, planning_steps=cfg.planning_steps)
    run_engine(world, shaping, lr, 2, np.random.default_rng(seed))
    t0 = time.perf_counter()
    res = run_engine(world, shaping, lr, episodes, np.random.default_rng(seed))
    dt = time.perf_counter() - t0
    return float(res.steps.sum()) / dt, int(res.steps.sum())


def generic_rate(learner: str, episodes: int, seed: int = 0) -> tuple[float, int]:
    """``(steps per second, steps)`` of FlagMazeEnv + ShapeReward + the Python learner."""
    import gymnasium as gym

    from planshape.agents import DynaQ, Sarsa, train
    from planshape.envs import flag_maze_abstraction, get_pair
    from planshape.experiments.reproduction.runner import plan_for
    from planshape.potentials import build_potential
    from planshape.wrappers.shape_reward import ShapeReward

    cfg = _plan_config(learner)
    task, plan, _ = plan_for(cfg)
    pot = build_potential("plan", task, plan, scale="auto", max_return=cfg.max_return, predicates=("robot-in", "taken"))
    env = ShapeReward(
        gym.make(get_pair("correct").env_id), pot, cfg.gamma, abstraction=flag_maze_abstraction, task=task
    )
    n_s, n_a = int(env.observation_space.n), int(env.action_space.n)
    rng = np.random.default_rng(seed)
    agent: Any = (
        Sarsa(n_s, n_a, rng=rng) if learner == "sarsa" else DynaQ(n_s, n_a, planning_steps=cfg.planning_steps, rng=rng)
    )
    t0 = time.perf_counter()
    res = train(env, agent, episodes, seed=seed)
    dt = time.perf_counter() - t0
    return float(res.steps.sum()) / dt, int(res.steps.sum())


def measure_full_set(episodes: int = 100_000, runs: int = 1, jobs: int = 2, out: str | None = None) -> dict[str, float]:
    """Run every config (``runs`` runs of ``episodes``) and time it; extrapolate to 10 runs.

    Since runs of one config differ only in seed, ``10 / runs`` times the measured wall time
    estimates the full reproduction.
    """
    import tempfile

    from planshape.experiments.reproduction.runner import run_configs

    configs = select_configs(None, runs=runs, episodes=episodes)
    with tempfile.TemporaryDirectory() as tmp:
        stats = run_configs(configs, out or tmp, jobs=jobs, progress=False)
    full_runs = max(c.runs for c in select_configs(None))
    return {
        "measured_seconds": stats.seconds,
        "measured_steps": float(stats.total_steps),
        "jobs": float(stats.jobs),
        "estimated_full_seconds": stats.seconds * full_runs / runs,
        "estimated_full_steps": float(stats.total_steps) * full_runs / runs,
    }


# A tiny task for Taxi: where the passenger is (one of the four stops, or in the taxi).
_TAXI_DOMAIN = """(define (domain taxi-passenger)
  (:requirements :strips :typing)
  (:types stop)
  (:predicates (passenger-at ?s - stop) (in-taxi))
  (:action pick :parameters (?s - stop)
    :precondition (passenger-at ?s) :effect (and (not (passenger-at ?s)) (in-taxi)))
  (:action drop :parameters (?s - stop)
    :precondition (in-taxi) :effect (and (not (in-taxi)) (passenger-at ?s))))
"""
_TAXI_PROBLEM = """(define (problem taxi-to-g) (:domain taxi-passenger)
  (:objects r g y b - stop)
  (:init (passenger-at b))
  (:goal (passenger-at g)))
"""
# Taxi's observation is ((row * 5 + col) * 5 + passenger) * 4 + destination; passenger 4 = in the taxi.
_TAXI_ATOMS = (["passenger-at(r)"], ["passenger-at(g)"], ["passenger-at(y)"], ["passenger-at(b)"], ["in-taxi()"])


def _taxi_passenger(observation: Any, info: Any) -> list[str]:
    return _TAXI_ATOMS[(int(observation) // 4) % 5]


# A tiny task for FrozenLake (4x4): the agent's row, as in docs/shaping-a-new-environment.md.
_ROW_ATOMS = tuple([f"at(row{r})"] for r in range(4))


def _lake_row(observation: Any, info: Any) -> list[str]:
    return _ROW_ATOMS[int(observation) // 4]


#: The envs :func:`wrapper_overhead` knows: id -> (domain, problem, abstraction, predicates).
WRAPPER_BENCH_ENVS: dict[str, tuple[str | None, str | None, Any, tuple[str, ...]]] = {
    "Taxi-v4": (_TAXI_DOMAIN, _TAXI_PROBLEM, _taxi_passenger, ("passenger-at", "in-taxi")),
    "FrozenLake-v1": (None, None, _lake_row, ("at",)),
}


@dataclass(frozen=True)
class WrapperTiming:
    """Median µs per step of one env raw, under ``TransformReward`` and under ``ShapeReward``.

    Attributes:
        env_id: the gymnasium id.
        steps: steps timed per variant (resets included, as a learner sees them).
        block: steps per timed block; the medians are over blocks.
        raw_us, transform_us, shape_us: median µs per step of each variant.
        shape_overhead_us, transform_overhead_us: what each wrapper adds per step (µs): the
            median over rounds of its block's time minus the raw env's block of the same round.
    """

    env_id: str
    steps: int
    block: int
    raw_us: float
    transform_us: float
    shape_us: float
    shape_overhead_us: float
    transform_overhead_us: float

    @property
    def ratio(self) -> float:
        """``ShapeReward``'s median µs per step over the raw env's."""
        return self.shape_us / self.raw_us


def _shaped(env_id: str, gamma: float) -> Any:
    import gymnasium as gym

    from planshape.abstraction import Abstraction
    from planshape.planning.backends import solve
    from planshape.planning.readers import load_task
    from planshape.potentials.registry import build_potential
    from planshape.resources import pddl_path
    from planshape.wrappers.shape_reward import ShapeReward

    domain, problem, fn, predicates = WRAPPER_BENCH_ENVS[env_id]
    with tempfile.TemporaryDirectory(prefix="planshape-bench-") as tmp:
        if domain is None:
            dom, prob = pddl_path("frozenlake/domain.pddl"), pddl_path("frozenlake/problem.pddl")
        else:
            dom, prob = Path(tmp) / "domain.pddl", Path(tmp) / "problem.pddl"
            dom.write_text(domain)
            prob.write_text(problem)
        task = load_task(dom, prob)
        plan = solve(task, "bfs")  # inside the with: the task was read from the temporary files
    pot = build_potential("plan", task, plan, predicates=predicates)
    abstraction = Abstraction(fn, predicates=predicates, name=fn.__name__)
    kwargs = {"is_slippery": False} if env_id == "FrozenLake-v1" else {}
    return ShapeReward(gym.make(env_id, **kwargs), pot, gamma, abstraction=abstraction, task=task, plan=plan)


def wrapper_overhead(
    env_id: str = "Taxi-v4", steps: int = 100_000, *, block: int = 1000, seed: int = 0
) -> WrapperTiming:
    """Time ``env_id`` raw, under ``TransformReward`` and under ``ShapeReward``, in one run.

    The three variants are separate instances of the same env, reset with the same seed and
    stepped with the same fixed action sequence, so they follow the same trajectory. Steps
    run in blocks of ``block``; the variants take turns block by block (in a rotating order,
    so that a slow moment of a shared machine does not fall on one variant), and the result is
    the median over blocks of each variant's µs per step.

    Args:
        env_id: a key of :data:`WRAPPER_BENCH_ENVS` (``"Taxi-v4"``, ``"FrozenLake-v1"``).
        steps: steps per variant; a multiple of ``block``.
        block: steps per timed block.
        seed: seeds the first reset and the action sequence.

    Raises:
        ConfigurationError: an unknown env id, or ``steps`` / ``block`` out of range.
    """
    import gymnasium as gym
    from gymnasium.wrappers import TransformReward

    from planshape.errors import ConfigurationError
    from planshape.planning.names import closest

    if env_id not in WRAPPER_BENCH_ENVS:
        raise ConfigurationError(
            f"no wrapper benchmark for env {env_id!r} ({closest(env_id, WRAPPER_BENCH_ENVS)}); "
            f"known: {', '.join(WRAPPER_BENCH_ENVS)}"
        )
    if isinstance(block, bool) or not isinstance(block, int) or block < 1:
        raise ConfigurationError(f"block must be a positive int, got {block!r}")
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < block or steps % block:
        raise ConfigurationError(f"steps must be a positive multiple of block={block}, got {steps!r}")
    kwargs = {"is_slippery": False} if env_id == "FrozenLake-v1" else {}
    with warnings.catch_warnings():
        # Taxi starts anywhere; the tiny task's :init matches only some starts, which is fine here.
        warnings.simplefilter("ignore", UserWarning)
        envs = {
            "raw": gym.make(env_id, **kwargs),
            "transform": TransformReward(gym.make(env_id, **kwargs), lambda r: r),
            "shape": _shaped(env_id, 0.99),
        }
        n_actions = int(envs["raw"].action_space.n)
        actions = np.random.default_rng(seed).integers(0, n_actions, steps).tolist()
        for env in envs.values():
            env.reset(seed=seed)
        times: dict[str, list[float]] = {name: [] for name in envs}
        names = list(envs)
        for b in range(steps // block):
            chunk = actions[b * block : (b + 1) * block]
            for name in names[b % 3 :] + names[: b % 3]:
                env = envs[name]
                step, reset = env.step, env.reset
                t0 = time.perf_counter_ns()
                for a in chunk:
                    _, _, terminated, truncated, _ = step(a)
                    if terminated or truncated:
                        reset()
                times[name].append((time.perf_counter_ns() - t0) / block / 1000.0)
    med = {name: statistics.median(t) for name, t in times.items()}
    # Overheads from block-by-block differences: the three blocks of a round ran moments apart,
    # so a busy machine slows all three alike and the difference keeps only the wrapper's cost.
    shape_over = statistics.median(s - r for s, r in zip(times["shape"], times["raw"], strict=True))
    transform_over = statistics.median(t - r for t, r in zip(times["transform"], times["raw"], strict=True))
    return WrapperTiming(env_id, steps, block, med["raw"], med["transform"], med["shape"], shape_over, transform_over)


__all__ = ["WRAPPER_BENCH_ENVS", "WrapperTiming", "engine_rate", "generic_rate", "measure_full_set", "wrapper_overhead"]
