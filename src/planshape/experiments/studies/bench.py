"""Throughput of the compiled engine vs the generic gymnasium path, and a wall-time estimate.

Both paths run the same experiment: plan shaping (Fig. 5 plan) on the correct world. The
generic path is ``FlagMazeEnv`` + :class:`~planshape.wrappers.ShapeReward` + the Python
learners of :mod:`planshape.agents`.
"""

from __future__ import annotations

import time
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


__all__ = ["engine_rate", "generic_rate", "measure_full_set"]
