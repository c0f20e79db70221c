"""Taxi-v4 with planshape's SARSA: no shaping, one fixed problem file, and a problem per episode.

Taxi-v4 draws the taxi's cell, the passenger's stand and the destination at every reset. A
single problem file (``pddl/taxi/problem.pddl``) gives one plan for all of them, which pulls
the agent to the wrong stands in most episodes; :func:`planshape.envs.taxi.taxi_problem` gives
each episode its own problem, planned once per start case
(:class:`~planshape.potentials.EpisodePotential`). :func:`run_taxi` trains SARSA in the three
conditions and returns the per-episode returns; :func:`episodes_to_threshold` reads off how
many episodes the smoothed return needs to reach a threshold (0 by default).

Nothing here writes files or parses arguments: the published study (``planshape study taxi``)
and the measurement in ``docs/episode-problems.md`` call these functions.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from planshape.agents import DEFAULT_ALPHA, Sarsa, train
from planshape.agents.common import EpsilonSchedule
from planshape.envs.taxi import (
    N_STATES,
    TAXI_PROBLEM_FILE,
    taxi_abstraction,
    taxi_domain_path,
    taxi_problem,
    taxi_problems,
)
from planshape.errors import ConfigurationError
from planshape.experiments.stats import first_reach
from planshape.resources import pddl_path
from planshape.wrappers.prepared import PreparedShaping, prepare_shaping

#: The conditions :func:`run_taxi` knows.
CONDITIONS = ("none", "fixed", "episode")
#: Episodes of the trailing mean that :func:`episodes_to_threshold` smooths with.
DEFAULT_WINDOW = 100
#: The constant exploration rate of :func:`run_taxi`.
DEFAULT_EPSILON = 0.1
#: The Taxi-v4 id (its TimeLimit truncates episodes at 200 steps).
TAXI_ID = "Taxi-v4"


@dataclass(frozen=True)
class TaxiResult:
    """The returns of :func:`run_taxi`.

    Attributes:
        conditions: the conditions run, in order.
        seeds: the seeds (one run per condition and seed).
        env_return: ``{condition: float64[n_seeds, episodes]}``, the environment's own return
            of each episode (without the shaping).
        steps: ``{condition: int64[n_seeds, episodes]}``, each episode's length.
        plans_made: ``{condition: int}``, planner runs for the condition (all seeds).
    """

    conditions: tuple[str, ...]
    seeds: tuple[int, ...]
    env_return: dict[str, np.ndarray]
    steps: dict[str, np.ndarray]
    plans_made: dict[str, int]

    def episodes_to_zero(self, window: int = DEFAULT_WINDOW) -> dict[str, np.ndarray]:
        """``{condition: int64[n_seeds]}``: episodes until the smoothed return reaches 0 (-1: never)."""
        return {c: episodes_to_threshold(r, 0.0, window=window) for c, r in self.env_return.items()}


def episodes_to_threshold(returns: np.ndarray, threshold: float = 0.0, *, window: int = DEFAULT_WINDOW) -> np.ndarray:
    """Episodes until the trailing mean of ``window`` returns first reaches ``threshold``.

    The mean after episode ``i`` (1-based) is over episodes ``max(1, i - window + 1) .. i``,
    counted only once ``window`` episodes exist; the answer is that ``i``, or -1 when the
    mean never reaches the threshold.

    Args:
        returns: ``[episodes]`` or ``[runs, episodes]``.
        threshold: the level to reach.
        window: the number of episodes averaged.

    Returns:
        ``int64[runs]`` (or a 0-d array for one run).
    """
    r = np.asarray(returns, dtype=np.float64)
    if window < 1 or r.shape[-1] < window:
        raise ConfigurationError(f"window must be in [1, {r.shape[-1]}] (the episodes run), got {window!r}")
    flat = r.reshape(-1, r.shape[-1])
    first = [first_reach(row, threshold, window) for row in flat]
    return np.array([-1 if e is None else e for e in first], dtype=np.int64).reshape(r.shape[:-1])


def prepare_taxi(
    condition: str,
    *,
    gamma: float,
    scale: float | str = "auto",
    planner: str = "bfs",
    reader: str = "tarski",
    precompute: bool = True,
) -> PreparedShaping | None:
    """The shaping of a condition, made once for all seeds (``None`` for ``"none"``).

    ``"fixed"`` plans the example problem file; ``"episode"`` plans every start case of
    Taxi-v4 ahead when ``precompute`` (300 problems, about 80 ms each with the default tarski
    reader and ``bfs``, both optimal here). With ``scale="auto"`` each plan's ω is
    20 / plan length: following a plan is worth the delivery reward.
    """
    if condition not in CONDITIONS:
        raise ConfigurationError(f"condition must be one of {CONDITIONS}, got {condition!r}")
    common = dict(abstraction=taxi_abstraction, gamma=gamma, planner=planner, reader=reader, scale=scale,
                  max_return=20.0 if scale == "auto" else None)
    if condition == "none":
        return None
    if condition == "fixed":
        return prepare_shaping(taxi_domain_path(), pddl_path(TAXI_PROBLEM_FILE), **common)
    return prepare_shaping(taxi_domain_path(), taxi_problem, precompute=taxi_problems() if precompute else None,
                           **common)


def run_taxi(
    conditions: Iterable[str] = CONDITIONS,
    seeds: Sequence[int] = (0, 1, 2, 3, 4),
    episodes: int = 3000,
    *,
    gamma: float = 0.99,
    alpha: float = DEFAULT_ALPHA,
    epsilon: float | EpsilonSchedule | None = DEFAULT_EPSILON,
    scale: float | str = "auto",
    planner: str = "bfs",
    reader: str = "tarski",
    precompute: bool = True,
) -> TaxiResult:
    """Train planshape's SARSA on Taxi-v4 in each condition and seed.

    Each run: ``gym.make("Taxi-v4")``, the env reset with ``seed`` at its first episode and
    the agent's generator seeded with ``seed``, ε-greedy exploration (a constant ε by default:
    the return measured includes the exploration's own mistakes, and a schedule that decays
    with the run length would tie the episodes-to-zero count to the budget). The shaping of
    a condition is prepared once and each run wraps its env with a fresh copy of the
    potential (:meth:`PreparedShaping.wrap`), so the per-episode condition plans each start
    case once for all seeds.

    The fixed condition starts most episodes away from its plan's first state; the wrapper's
    warning about it is expected there and silenced.

    Args:
        conditions: some of :data:`CONDITIONS`.
        seeds: one run per seed and condition.
        episodes: episodes per run.
        gamma: the discount of SARSA and of the shaping.
        alpha: SARSA's learning rate.
        epsilon: the exploration rate: a number (constant; default :data:`DEFAULT_EPSILON`),
            ``None`` for the paper's schedule (linear 0.3 to 0.01 over the run), or any
            schedule :func:`planshape.agents.train` takes.
        scale: ω of the plan potential (a number, or ``"auto"``: 20 / plan length).
        planner: the planner backend.
        reader: the PDDL reader.
        precompute: plan all 300 start cases before the first run of the per-episode
            condition (else each is planned when first met; the numbers are the same).

    Returns:
        A :class:`TaxiResult`.
    """
    conditions = tuple(conditions)
    bad = [c for c in conditions if c not in CONDITIONS]
    if bad or not conditions:
        raise ConfigurationError(f"conditions must be some of {CONDITIONS}, got {conditions!r}")
    seeds = tuple(int(s) for s in seeds)
    if not seeds:
        raise ConfigurationError("seeds must name at least one seed")
    schedule = np.full(episodes, float(epsilon)) if isinstance(epsilon, int | float) else epsilon
    env_return: dict[str, np.ndarray] = {}
    steps: dict[str, np.ndarray] = {}
    plans: dict[str, int] = {}
    for condition in conditions:
        prepared = prepare_taxi(condition, gamma=gamma, scale=scale, planner=planner, reader=reader,
                                precompute=precompute)
        env_return[condition] = np.zeros((len(seeds), episodes))
        steps[condition] = np.zeros((len(seeds), episodes), dtype=np.int64)
        for k, seed in enumerate(seeds):
            env = gym.make(TAXI_ID)
            if prepared is not None:
                env = prepared.wrap(env)
            agent = Sarsa(N_STATES, int(env.action_space.n), alpha=alpha, gamma=gamma, rng=seed)
            with warnings.catch_warnings():
                if condition == "fixed":
                    warnings.filterwarnings("ignore", message=r"the abstract state at reset")
                result = train(env, agent, episodes, seed=seed, epsilon_schedule=schedule)
            env_return[condition][k] = result.env_return
            steps[condition][k] = result.steps
        plans[condition] = 0 if prepared is None else _planner_runs(prepared)
    return TaxiResult(conditions=conditions, seeds=seeds, env_return=env_return, steps=steps, plans_made=plans)


def _planner_runs(prepared: PreparedShaping) -> int:
    pot = prepared.potential
    store = getattr(pot, "store", None)
    return store.plans_made if store is not None else prepared.plans_made


__all__ = [
    "CONDITIONS",
    "DEFAULT_EPSILON",
    "DEFAULT_WINDOW",
    "TAXI_ID",
    "TaxiResult",
    "episodes_to_threshold",
    "prepare_taxi",
    "run_taxi",
]
