"""Potentials by name, and the "auto" scale.

=============  ===============================================================  ============
name           Φ                                                                auto scale ω
=============  ===============================================================  ============
``plan``       Fig. 1 over the plan's trajectory                                R / |plan|
``plan-strict`` the same, non-plan states get 0 (Section III-A's variant)       R / |plan|
``mdp``        ω·(d(z0) − d(z)) from the abstract MDP (Section III-B)           R / d(z0)
``mdp-path``   Fig. 1 over the abstract MDP's best path (the paper's proposal)  R / |path|
``goal-count`` ω·(goal atoms true), e.g. the paper's flags(s)                   R / #atoms
``composed``   plan + goal-count (Section V), one ω for both                    R / (|plan| + #atoms)
``mdp-return`` abstract MDP with the task's own reward (ends in ``end_atoms``)   R / max V
=============  ===============================================================  ============

R is the task's maximum return (for the flag maze 600: six flags of 100), the convention of
the paper's successors: with it, following the plan to the end is worth as much shaping
as the task's best return.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

from planshape.errors import ConfigurationError
from planshape.planning.names import closest
from planshape.planning.plan import Plan
from planshape.planning.task import Task
from planshape.potentials.base import Potential, WeightedSum
from planshape.potentials.goal_count import GoalCountPotential
from planshape.potentials.mdp import DEFAULT_STATE_LIMIT, MDPPathPotential, MDPPotential, MDPReturnPotential
from planshape.potentials.plan import PlanPotential


@dataclass(frozen=True)
class PotentialSpec:
    """A registered potential: whether it needs a plan, and how to build it."""

    name: str
    needs_plan: bool
    description: str
    build: Callable[..., Potential]


def _plan_values(plan: Plan, step_values: Iterable[float] | None) -> float:
    return float(list(step_values)[-1]) if step_values is not None else float(plan.length)


def _build_plan(task, plan, *, scale, max_return, predicates, strict=False, step_values=None, **_):
    top = _plan_values(plan, step_values)
    s = _auto(scale, max_return, top, "plan")
    return PlanPotential(plan.states, scale=s, strict=strict, predicates=predicates, step_values=step_values)


def _build_plan_strict(task, plan, **kw):
    return _build_plan(task, plan, strict=True, **kw)


def _build_mdp(task, plan, *, scale, max_return, predicates, max_states=DEFAULT_STATE_LIMIT, space=None, **_):
    pot = MDPPotential(task, scale=1.0, predicates=predicates, max_states=max_states, space=space)
    pot.scale = _auto(scale, max_return, pot.d0, "mdp")
    return pot


def _build_mdp_path(task, plan, *, scale, max_return, predicates, max_states=DEFAULT_STATE_LIMIT, space=None, **_):
    pot = MDPPathPotential(task, predicates=predicates, max_states=max_states, space=space)
    pot.scale = _auto(scale, max_return, float(pot.max_step), "mdp-path")
    return pot


def _build_mdp_return(task, plan, *, scale, max_return, predicates, end_atoms=None, count_predicates=None,
                      reward_per_atom=1.0, mdp_gamma=0.99, max_states=DEFAULT_STATE_LIMIT, space=None, **_):
    if end_atoms is None:
        raise ConfigurationError("potential 'mdp-return' needs end_atoms= (where the episode may end)")
    pot = MDPReturnPotential(task, end_atoms=end_atoms, count_predicates=count_predicates,
                             reward_per_atom=reward_per_atom, gamma=mdp_gamma, predicates=predicates,
                             max_states=max_states, space=space)
    pot.scale = _auto(scale, max_return, pot.v_max, "mdp-return")
    return pot


def _build_goal_count(task, plan, *, scale, max_return, predicates, count_predicates=None, **_):
    pot = GoalCountPotential(task, count_predicates=count_predicates, predicates=predicates)
    pot.scale = _auto(scale, max_return, float(pot.n_atoms), "goal-count")
    return pot


def _build_composed(task, plan, *, scale, max_return, predicates, count_predicates=None, step_values=None, **_):
    goals = GoalCountPotential(task, count_predicates=count_predicates, predicates=predicates)
    s = _auto(scale, max_return, _plan_values(plan, step_values) + goals.n_atoms, "composed")
    goals.scale = s
    plan_pot = PlanPotential(plan.states, scale=s, predicates=predicates, step_values=step_values)
    return WeightedSum([(1.0, plan_pot), (1.0, goals)])


def _auto(scale: float | str, max_return: float | None, top: float, name: str) -> float:
    if scale == "auto":
        if max_return is None:
            raise ConfigurationError(f"scale='auto' needs max_return= (the task's maximum return) for {name!r}")
        if top <= 0:
            raise ConfigurationError(f"scale='auto' for {name!r}: the potential's range is {top:g}, nothing to scale")
        return float(max_return) / top
    if isinstance(scale, bool) or not isinstance(scale, int | float):
        raise ConfigurationError(f"scale must be a number or 'auto', got {scale!r}")
    return float(scale)


POTENTIALS: dict[str, PotentialSpec] = {
    s.name: s
    for s in [
        PotentialSpec("plan", True, "Fig. 1 over the STRIPS plan's trajectory", _build_plan),
        PotentialSpec("plan-strict", True, "Fig. 1 with non-plan states at 0", _build_plan_strict),
        PotentialSpec("mdp", False, "abstract-MDP distance potential (Marthi 2007)", _build_mdp),
        PotentialSpec("mdp-path", False, "Fig. 1 over the abstract MDP's best path", _build_mdp_path),
        PotentialSpec("goal-count", False, "number of goal atoms achieved", _build_goal_count),
        PotentialSpec("composed", True, "plan + goal-count, one scale", _build_composed),
        PotentialSpec("mdp-return", False, "abstract MDP with the task's own end reward", _build_mdp_return),
    ]
}


def get_potential_spec(name: str) -> PotentialSpec:
    """The spec of a registered potential.

    Raises:
        ConfigurationError: unknown name (names the closest one).
    """
    try:
        return POTENTIALS[name]
    except KeyError:
        raise ConfigurationError(
            f"unknown potential {name!r} ({closest(name, POTENTIALS)}); known: {', '.join(POTENTIALS)}"
        ) from None


def build_potential(
    name: str,
    task: Task,
    plan: Plan | None = None,
    *,
    scale: float | str = 1.0,
    max_return: float | None = None,
    predicates: Iterable[str] | None = None,
    **options,
) -> Potential:
    """Build a registered potential.

    Args:
        name: a key of :data:`POTENTIALS`.
        task: the ground task.
        plan: the plan, for potentials that need one.
        scale: ω, a number or ``"auto"`` (then ``max_return`` is needed; see the table above).
        max_return: the task's maximum return, for ``scale="auto"``.
        predicates: the predicates the abstraction reports.
        **options: ``count_predicates`` (goal-count, composed, mdp-return), ``max_states`` (mdp, mdp-path),
            ``end_atoms``, ``reward_per_atom``, ``mdp_gamma`` (mdp-return),
            ``step_values`` (plan, composed), ``space`` (a precomputed :class:`AbstractSpace`).
    """
    spec = get_potential_spec(name)
    if spec.needs_plan and plan is None:
        raise ConfigurationError(f"potential {name!r} needs a plan; pass plan= (from planshape.solve)")
    preds = None if predicates is None else frozenset(p.lower() for p in predicates)
    return spec.build(task, plan, scale=scale, max_return=max_return, predicates=preds, **options)
