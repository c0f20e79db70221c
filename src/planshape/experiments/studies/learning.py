"""What learning with a potential gives on the flag maze: train with the compiled engine, summarise.

:func:`train_potential` tabulates a potential for the engine and trains ``runs``
independent learners on a pair's world; :func:`learning_summary` turns the per-episode
arrays into final performance with 95 % intervals (:mod:`planshape.experiments.stats`,
the same definitions as the reproduction) and the episodes until the smoothed return
first reaches 90 % of its final value. ``compare --env`` and the cost-aware study use it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from planshape.envs import ABSTRACT_PREDICATES, MAX_RETURN, PAIRS, get_pair, load_map
from planshape.errors import PlanshapeError
from planshape.experiments.compiled.engine import Learner, run_engine
from planshape.experiments.compiled.tabulate import tabulate, world_of
from planshape.experiments.stats import final_mean, final_window, mean_ci
from planshape.planning.plan import Plan
from planshape.planning.task import Task
from planshape.potentials import Potential, build_potential


def learning_summary(
    env_return: np.ndarray, flags: np.ndarray, smooth: int | None = None, steps: np.ndarray | None = None
) -> dict[str, Any]:
    """Summarise runs x episodes arrays of return and flags.

    Args:
        env_return: ``[runs, episodes]`` environment returns.
        flags: ``[runs, episodes]`` flags at episode end.
        smooth: moving-average window for the time-to-90% (default ``max(1, episodes // 100)``).
        steps: optional ``[runs, episodes]`` episode lengths; adds ``steps_mean`` / ``steps_ci95``
            (the route length the learner settles on, where a cost-aware plan pays off).

    Returns:
        ``return_mean``, ``return_ci95``, ``flags_mean``, ``flags_ci95`` (over runs, of each
        run's mean over the final window :func:`~planshape.experiments.stats.final_window`),
        ``window``, ``episodes_to_90`` (first episode, 1-based, where the run-averaged
        smoothed return reaches 90% of its final value; ``None`` if never or if the final
        value is not positive), ``runs``, ``episodes``.
    """
    env_return = np.atleast_2d(np.asarray(env_return, dtype=np.float64))
    flags = np.atleast_2d(np.asarray(flags, dtype=np.float64))
    runs, episodes = env_return.shape
    w = final_window(episodes)
    ret_mean, ret_ci = mean_ci(final_mean(env_return, w))
    flag_mean, flag_ci = mean_ci(final_mean(flags, w))
    k = smooth or max(1, episodes // 100)
    curve = env_return.mean(axis=0)
    smoothed = np.convolve(curve, np.ones(k) / k, mode="valid")
    final = final_mean(curve, w)
    to90 = None
    if final > 0:
        hit = np.nonzero(smoothed >= 0.9 * final)[0]
        if hit.size:
            to90 = int(hit[0]) + k  # the window ending at this episode (1-based)
    extra: dict[str, Any] = {}
    if steps is not None:
        steps = np.atleast_2d(np.asarray(steps, dtype=np.float64))
        extra["steps_mean"], extra["steps_ci95"] = mean_ci(final_mean(steps, w))
    return extra | {
        "return_mean": ret_mean,
        "return_ci95": ret_ci,
        "flags_mean": flag_mean,
        "flags_ci95": flag_ci,
        "window": w,
        "episodes_to_90": to90,
        "runs": runs,
        "episodes": episodes,
    }


def resolve_env(pair_or_id: str) -> str:
    """The pair name of a pair name or a registered gymnasium id (e.g. ``planshape/FlagMaze-v0``)."""
    for p in PAIRS.values():
        if pair_or_id == p.env_id:
            return p.name
    return get_pair(pair_or_id).name


def train_potential(
    pair_or_map: str,
    potential: Potential | None,
    *,
    learner: str = "sarsa",
    runs: int = 10,
    episodes: int = 2000,
    seed: int = 0,
    gamma: float | None = None,
) -> dict[str, Any]:
    """Train on a pair's world (or a built-in map name) with a potential; the :func:`learning_summary`.

    Args:
        pair_or_map: a pair name, a registered env id, or a built-in map name.
        potential: the shaping potential (tabulated for the engine); ``None`` for no shaping.
        learner: ``"sarsa"`` or ``"dyna-q"`` (``"dyna_q"`` too).
        runs: independent runs (seeds ``seed, seed + 1, ...``).
        episodes: episodes per run.
        seed: the first run's seed.
        gamma: the discount (learner and shaping); default the learner's.
    """
    try:
        map_name = get_pair(resolve_env(pair_or_map)).map_name
    except PlanshapeError:
        map_name = pair_or_map
    kind = learner.replace("-", "_")
    spec = Learner(kind=kind) if gamma is None else Learner(kind=kind, gamma=gamma)
    world = world_of(map_name)
    shaping = tabulate(potential, load_map(map_name), spec.gamma)
    rets, flags, steps = [], [], []
    for r in range(runs):
        res = run_engine(world, shaping, spec, episodes, np.random.default_rng(seed + r))
        rets.append(res.env_return)
        flags.append(res.flags)
        steps.append(res.steps)
    return learning_summary(np.array(rets), np.array(flags), steps=np.array(steps))


def plan_potential(task: Task, plan: Plan, max_return: float = MAX_RETURN) -> Potential:
    """The shaping potential of a plan for training: Fig. 1, scale ``auto`` (``max_return / |plan|``)."""
    return build_potential("plan", task, plan, scale="auto", max_return=max_return, predicates=ABSTRACT_PREDICATES)


def cost_aware_learning(pair_name: str = "correct", learner: str = "sarsa", *, runs: int = 10, episodes: int = 2000,
                        seed: int = 0, planner: str = "fast-downward-opt") -> dict[str, Any]:
    """Learn on the pair's world with plan shaping from the cost-aware trajectory.

    Returns the :func:`learning_summary` dict (final mean return and flags with 95% intervals,
    episodes to 90%), plus ``"flags_order"`` and ``"cost"``.
    """
    from planshape.envs.flag_costs import cost_aware_plan

    cap = cost_aware_plan(pair_name, planner)
    result = train_potential(pair_name, cap.potential, learner=learner, runs=runs, episodes=episodes, seed=seed)
    result.update({"pair": pair_name, "flags_order": " ".join(cap.flags), "cost": cap.cost, "learner": learner})
    return result


__all__ = ["cost_aware_learning", "learning_summary", "plan_potential", "resolve_env", "train_potential"]
