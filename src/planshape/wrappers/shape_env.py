"""``shape_env``: from a gymnasium env and two PDDL files to a shaped env, in one call."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import gymnasium as gym

from planshape.abstraction import Abstraction, AbstractionFn, as_abstraction
from planshape.errors import ConfigurationError
from planshape.planning.backends import solve
from planshape.planning.readers import load_task
from planshape.potentials.base import Potential, WeightedSum
from planshape.potentials.registry import build_potential, get_potential_spec
from planshape.potentials.registry import potential_options as options_of
from planshape.wrappers.shape_reward import ShapeReward


def shape_env(
    env: gym.Env,
    domain: str | Path,
    problem: str | Path,
    *,
    abstraction: Abstraction | AbstractionFn,
    gamma: float,
    potential: str | Potential | dict | list = "plan",
    planner: str = "fast-downward-opt",
    plan_file: str | Path | None = None,
    scale: float | str = 1.0,
    max_return: float | None = None,
    timeout: float | None = 60.0,
    reader: str = "up",
    zero_terminal: bool = True,
    ignore_unknown_atoms: bool = False,
    **potential_options: Any,
) -> ShapeReward:
    """Shape ``env`` with a potential built from PDDL knowledge.

    Reads the task, solves it (when the potential needs a plan), builds the potential and
    wraps the env in :class:`ShapeReward`.

    Args:
        env: any gymnasium environment.
        domain: the PDDL domain file.
        problem: the PDDL problem file.
        abstraction: maps ``(observation, info)`` to the true atoms of the abstract state.
        gamma: the learner's discount (required: shaping keeps optimal policies only for it).
        potential: a name from :data:`planshape.potentials.POTENTIALS` (``"plan"``,
            ``"plan-strict"``, ``"mdp"``, ``"mdp-path"``, ``"goal-count"``, ``"composed"``), a
            Potential object, or a weighted combination (``{"plan": 1.0, "goal-count": 0.5}``).
        planner: the planner backend for plan potentials.
        plan_file: an IPC plan file to use instead of planning.
        scale: ω, a number or ``"auto"`` (needs ``max_return``).
        max_return: the task's maximum return, for ``scale="auto"``.
        timeout: planner time-out in seconds.
        reader: the PDDL reader, ``"up"`` or ``"tarski"``.
        zero_terminal: Φ = 0 at terminal states (see :class:`ShapeReward`).
        ignore_unknown_atoms: drop atoms the task does not know instead of raising.
        **potential_options: passed to the potential, e.g. ``count_predicates=["taken"]``; an
            option the potential does not take is a ConfigurationError. A combination gives each
            of its potentials the options it takes, and refuses an option none of them takes.

    Returns:
        The wrapped env; ``env.potential``, ``env.task`` and ``env.plan`` are there to inspect.
    """
    if not isinstance(env, gym.Env):
        raise ConfigurationError(f"env must be a gymnasium.Env, got {type(env).__name__}")
    abstraction = as_abstraction(abstraction)
    task = load_task(domain, problem, reader=reader)
    predicates = abstraction.predicates if abstraction.predicates is not None else task.fluent_predicates
    plan_cache: list = []

    def get_plan():
        if not plan_cache:
            if plan_file is not None:
                plan_cache.append(solve(task, "file", plan_file=plan_file))
            else:
                plan_cache.append(solve(task, planner, timeout=timeout))
        return plan_cache[0]

    names = _names_in(potential)
    if len(names) > 1:
        # One set of options for a combination: each potential gets those it takes, and an option
        # none of them takes is an error (a misspelt option must never be dropped silently).
        taken = set().union(*(options_of(n) for n in names))
        unused = sorted(set(potential_options) - taken)
        if unused:
            raise ConfigurationError(
                f"no potential of the combination ({', '.join(sorted(names))}) takes option(s) "
                f"{', '.join(map(repr, unused))}; their options are: {', '.join(sorted(taken)) or 'none'}"
            )

    def build(name: str) -> Potential:
        spec = get_potential_spec(name)
        plan = get_plan() if spec.needs_plan else None
        options = potential_options
        if len(names) > 1:
            options = {k: v for k, v in options.items() if k in spec.options}
        return build_potential(name, task, plan, scale=scale, max_return=max_return, predicates=predicates,
                               **options)

    pot = potential_from_spec(potential, build)
    return ShapeReward(env, pot, gamma, abstraction=abstraction, task=task, plan=plan_cache[0] if plan_cache else None,
                       zero_terminal=zero_terminal, ignore_unknown_atoms=ignore_unknown_atoms)


def _names_in(spec: Any) -> set[str]:
    """The registered names a potential spec refers to (a name, or names inside a combination)."""
    if isinstance(spec, str):
        return {spec}
    if isinstance(spec, dict):
        return {k for k in spec if isinstance(k, str)}
    if isinstance(spec, list | tuple):
        return {p[1] for p in spec if isinstance(p, tuple | list) and len(p) == 2 and isinstance(p[1], str)}
    return set()


def potential_from_spec(spec: Any, build: Callable[[str], Potential]) -> Potential:
    """A potential from a name, a Potential, or a weighted combination of those.

    Weighted combinations are ``{name_or_potential: weight, ...}`` or
    ``[(weight, name_or_potential), ...]``; ``build(name)`` turns names into potentials.
    """
    if isinstance(spec, Potential):
        return spec
    if isinstance(spec, str):
        return build(spec)
    if isinstance(spec, dict):
        pairs: Iterable = [(w, k) for k, w in spec.items()]
    elif isinstance(spec, list | tuple):
        pairs = spec
    else:
        raise ConfigurationError(
            f"potential must be a name, a Potential, or a weighted combination, got {spec!r}"
        )
    terms = []
    for pair in pairs:
        if not (isinstance(pair, tuple | list) and len(pair) == 2 and isinstance(pair[0], int | float)):
            raise ConfigurationError(f"a weighted combination takes (weight, potential) pairs, got {pair!r}")
        w, p = pair
        terms.append((float(w), p if isinstance(p, Potential) else build(p)))
    return WeightedSum(terms)
