"""``shape_env``: from a gymnasium env and PDDL knowledge to a shaped env, in one call."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

import gymnasium as gym

from planshape.abstraction import Abstraction, AbstractionFn
from planshape.errors import ConfigurationError
from planshape.planning.plan import Plan
from planshape.planning.task import Task
from planshape.potentials.base import Potential
from planshape.potentials.episode import DEFAULT_CACHE_SIZE, ProblemLike
from planshape.wrappers.prepared import ProblemArg, potential_from_spec, prepare_shaping
from planshape.wrappers.shape_reward import ShapeReward


def shape_env(
    env: gym.Env,
    domain: str | Path | Task,
    problem: ProblemArg = None,
    *,
    abstraction: Abstraction | AbstractionFn,
    gamma: float,
    potential: str | Potential | dict | list = "plan",
    planner: str = "fast-downward-opt",
    plan: Plan | None = None,
    plan_file: str | Path | None = None,
    scale: float | str = 1.0,
    max_return: float | None = None,
    timeout: float | None = 60.0,
    reader: str = "up",
    zero_terminal: bool = True,
    ignore_unknown_atoms: bool = False,
    cache_size: int = DEFAULT_CACHE_SIZE,
    precompute: Iterable[ProblemLike] | None = None,
    **potential_options: Any,
) -> ShapeReward:
    """Shape ``env`` with a potential built from PDDL knowledge.

    Reads the task, solves it (when the potential needs a plan), builds the potential and
    wraps the env in :class:`ShapeReward`: ``prepare_shaping(...).wrap(env)``, except that
    the potential is not copied (a Potential object given here is ``env.potential``; see
    :func:`~planshape.wrappers.prepared.prepare_shaping`, which also documents every
    argument). For several envs (vector envs), call ``prepare_shaping`` once and ``wrap``
    each env, so the PDDL is read and planned once.

    The knowledge: ``domain`` and ``problem`` as files or PDDL text (``problem`` also a
    :class:`~planshape.planning.readers.ProblemSpec`); or ``domain`` a loaded
    :class:`~planshape.planning.task.Task` and no problem; or ``problem`` a function
    ``problem(observation, info)`` of the episode's first observation, for environments
    that draw a new start case at each reset (each distinct problem is planned once, see
    :class:`~planshape.potentials.EpisodePotential`). ``plan=`` (a Plan, replayed on the task)
    or ``plan_file=`` replace planning.

    Args:
        env: any gymnasium environment.
        domain: the PDDL domain (file or text), or a Task.
        problem: the PDDL problem (file, text, ProblemSpec), a problem function, or ``None``.
        abstraction: maps ``(observation, info)`` to the true atoms of the abstract state.
        gamma: the learner's discount (required: shaping keeps optimal policies only for it).
        potential: a name from :data:`planshape.potentials.POTENTIALS` (``"plan"``,
            ``"plan-strict"``, ``"mdp"``, ``"mdp-path"``, ``"goal-count"``, ``"composed"``), a
            Potential object, or a weighted combination (``{"plan": 1.0, "goal-count": 0.5}``).
        planner: the planner backend for plan potentials.
        plan: a Plan of the task to use instead of planning.
        plan_file: an IPC plan file to use instead of planning.
        scale: ω, a number or ``"auto"`` (needs ``max_return``).
        max_return: the task's maximum return, for ``scale="auto"``.
        timeout: planner time-out in seconds.
        reader: the PDDL reader, ``"up"`` or ``"tarski"``.
        zero_terminal: Φ = 0 at terminal states (see :class:`ShapeReward`).
        ignore_unknown_atoms: drop atoms the task does not know instead of raising.
        cache_size: with a problem function, how many distinct problems to keep.
        precompute: with a problem function, problems to plan before the first reset.
        **potential_options: passed to the potential, e.g. ``count_predicates=["taken"]``; an
            option the potential does not take is a ConfigurationError. A combination gives each
            of its potentials the options it takes, and refuses an option none of them takes.

    Returns:
        The wrapped env; ``env.potential``, ``env.task`` and ``env.plan`` are there to inspect
        (for a problem function, ``env.potential.current`` holds the episode's task and plan).
    """
    if not isinstance(env, gym.Env):
        raise ConfigurationError(f"env must be a gymnasium.Env, got {type(env).__name__}")
    prepared = prepare_shaping(
        domain, problem, abstraction=abstraction, gamma=gamma, potential=potential, planner=planner, plan=plan,
        plan_file=plan_file, scale=scale, max_return=max_return, timeout=timeout, reader=reader,
        zero_terminal=zero_terminal, ignore_unknown_atoms=ignore_unknown_atoms, cache_size=cache_size,
        precompute=precompute, **potential_options,
    )
    # The prepared object is used for this env only, so its potential needs no copy: a
    # Potential object passed here is the env's potential.
    return prepared._wrap(env, prepared.potential)


__all__ = ["potential_from_spec", "shape_env"]
