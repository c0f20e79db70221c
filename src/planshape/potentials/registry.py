"""Potentials by name, their options, and the "auto" scale.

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
``mdp-vi``     ω·V(z), Eq. 4 read literally: ``vi_reward``·``vi_gamma``^d(z)     R / max V
=============  ===============================================================  ============

R is the task's maximum return (for the flag maze 600: six flags of 100), the convention of
the paper's successors: with it, following the plan to the end is worth as much shaping
as the task's best return. For ``mdp-vi`` max V is ``vi_reward`` (the goal's value), or
``vi_reward`` − V(z0) with ``relative=True``; ``scale=1`` (the default) uses V as it is,
which is the paper's "used directly".

Every potential also takes ``offset=c`` (:func:`build_potential`): Φ' = Φ + c everywhere,
c in reward units, added after the scale (an :class:`~planshape.potentials.base.OffsetPotential`).

Each builder declares the options it takes as keyword-only parameters after the three that
every builder takes (``scale``, ``max_return``, ``predicates``); ``offset`` is applied by
:func:`build_potential` itself, for every potential. :func:`build_potential`
refuses any other option, naming the closest valid one, so a misspelt or misplaced option
never goes unnoticed. :func:`potential_options` lists a potential's options, for callers
that hold one set of options for several potentials.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from numbers import Real
from typing import Any

from planshape.errors import ConfigurationError
from planshape.planning.names import closest
from planshape.planning.plan import Plan
from planshape.planning.task import Task
from planshape.potentials.base import OffsetPotential, Potential, WeightedSum
from planshape.potentials.goal_count import GoalCountPotential
from planshape.potentials.mdp import (
    DEFAULT_STATE_LIMIT,
    AbstractSpace,
    MDPPathPotential,
    MDPPotential,
    MDPReturnPotential,
    MDPVIPotential,
)
from planshape.potentials.plan import PlanPotential

#: The keyword arguments every builder takes; they are not options.
_COMMON = ("scale", "max_return", "predicates")
#: Options every potential accepts, applied by :func:`build_potential` rather than by the builders.
GENERIC_OPTIONS = frozenset({"offset"})

Builder = Callable[..., Potential]


def _declared_options(build: Builder) -> frozenset[str]:
    """The options a builder declares: its keyword-only parameters beyond :data:`_COMMON`."""
    params = inspect.signature(build).parameters.values()
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params):
        raise TypeError(f"builder {build.__name__} must declare its options, not take **kwargs")
    return frozenset(p.name for p in params if p.kind is inspect.Parameter.KEYWORD_ONLY and p.name not in _COMMON)


@dataclass(frozen=True)
class PotentialSpec:
    """A registered potential: whether it needs a plan, how to build it, and its options.

    Attributes:
        name: the registry key.
        needs_plan: whether :func:`build_potential` needs ``plan=``.
        description: one line for listings.
        build: ``build(task, plan, *, scale, max_return, predicates, **its options) -> Potential``.
        options: the option names ``build`` declares (read from its signature).
    """

    name: str
    needs_plan: bool
    description: str
    build: Builder
    options: frozenset[str] = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "options", _declared_options(self.build))


def _plan_values(plan: Plan, step_values: Sequence[float] | None) -> float:
    return float(list(step_values)[-1]) if step_values is not None else float(plan.length)


def _require_plan(plan: Plan | None, name: str) -> Plan:
    if plan is None:
        raise ConfigurationError(f"potential {name!r} needs a plan; pass plan= (from planshape.solve)")
    return plan


def _plan_potential(
    plan: Plan,
    *,
    scale: float | str,
    max_return: float | None,
    predicates: frozenset[str] | None,
    strict: bool,
    step_values: Sequence[float] | None,
    name: str,
) -> PlanPotential:
    s = _auto(scale, max_return, _plan_values(plan, step_values), name)
    return PlanPotential(plan.states, scale=s, strict=strict, predicates=predicates, step_values=step_values)


def _build_plan(
    task: Task,
    plan: Plan | None,
    *,
    scale: float | str,
    max_return: float | None,
    predicates: frozenset[str] | None,
    step_values: Sequence[float] | None = None,
) -> PlanPotential:
    """``plan``: Fig. 1 over the plan's trajectory.

    Options:
        step_values: the value of each trajectory state, ``len(plan) + 1`` numbers (default
            the step indices 0, 1, ..., n); the auto scale divides by the last one.
    """
    return _plan_potential(_require_plan(plan, "plan"), scale=scale, max_return=max_return, predicates=predicates,
                           strict=False, step_values=step_values, name="plan")


def _build_plan_strict(
    task: Task,
    plan: Plan | None,
    *,
    scale: float | str,
    max_return: float | None,
    predicates: frozenset[str] | None,
    step_values: Sequence[float] | None = None,
) -> PlanPotential:
    """``plan-strict``: Fig. 1 over the plan's trajectory, non-plan states at 0.

    Options:
        step_values: as for ``plan``.
    """
    return _plan_potential(_require_plan(plan, "plan-strict"), scale=scale, max_return=max_return,
                           predicates=predicates, strict=True, step_values=step_values, name="plan-strict")


def _build_mdp(
    task: Task,
    plan: Plan | None,
    *,
    scale: float | str,
    max_return: float | None,
    predicates: frozenset[str] | None,
    max_states: int = DEFAULT_STATE_LIMIT,
    space: AbstractSpace | None = None,
) -> MDPPotential:
    """``mdp``: ω·(d(z0) − d(z)) from the abstract MDP (the plan is not used).

    Options:
        max_states: refuse (:class:`~planshape.errors.StateLimitError`) to enumerate more
            abstract states than this.
        space: a precomputed :class:`~planshape.potentials.mdp.AbstractSpace` of ``task``
            (then nothing is enumerated).
    """
    pot = MDPPotential(task, scale=1.0, predicates=predicates, max_states=max_states, space=space)
    pot.scale = _auto(scale, max_return, pot.d0, "mdp")
    return pot


def _build_mdp_path(
    task: Task,
    plan: Plan | None,
    *,
    scale: float | str,
    max_return: float | None,
    predicates: frozenset[str] | None,
    max_states: int = DEFAULT_STATE_LIMIT,
    space: AbstractSpace | None = None,
) -> MDPPathPotential:
    """``mdp-path``: Fig. 1 over the abstract MDP's best path (the plan is not used).

    Options:
        max_states: as for ``mdp``.
        space: as for ``mdp``.
    """
    pot = MDPPathPotential(task, predicates=predicates, max_states=max_states, space=space)
    pot.scale = _auto(scale, max_return, float(pot.max_step), "mdp-path")
    return pot


def _build_mdp_return(
    task: Task,
    plan: Plan | None,
    *,
    scale: float | str,
    max_return: float | None,
    predicates: frozenset[str] | None,
    end_atoms: Iterable[str] | None = None,
    count_predicates: Iterable[str] | None = None,
    reward_per_atom: float = 1.0,
    mdp_gamma: float = 0.99,
    max_states: int = DEFAULT_STATE_LIMIT,
    space: AbstractSpace | None = None,
) -> MDPReturnPotential:
    """``mdp-return``: ω·V(z) of the abstract MDP with the task's own end reward (the plan is not used).

    Options:
        end_atoms: required; the atoms that must hold where the episode may end.
        count_predicates: the predicates of the goal atoms paid at the end (default: every goal atom).
        reward_per_atom: the end reward per counted goal atom that holds.
        mdp_gamma: the abstract MDP's discount.
        max_states: as for ``mdp``.
        space: as for ``mdp``.
    """
    if end_atoms is None:
        raise ConfigurationError("potential 'mdp-return' needs end_atoms= (where the episode may end)")
    pot = MDPReturnPotential(task, end_atoms=end_atoms, count_predicates=count_predicates,
                             reward_per_atom=reward_per_atom, gamma=mdp_gamma, predicates=predicates,
                             max_states=max_states, space=space)
    pot.scale = _auto(scale, max_return, pot.v_max, "mdp-return")
    return pot


def _build_mdp_vi(
    task: Task,
    plan: Plan | None,
    *,
    scale: float | str,
    max_return: float | None,
    predicates: frozenset[str] | None,
    vi_reward: float = 100.0,
    vi_gamma: float = 0.99,
    relative: bool = False,
    max_states: int = DEFAULT_STATE_LIMIT,
    space: AbstractSpace | None = None,
) -> MDPVIPotential:
    """``mdp-vi``: ω·V(z), the abstract MDP's value function used directly (the plan is not used).

    Options:
        vi_reward: R, the reward on entering the abstract goal (finite, > 0; default 100).
        vi_gamma: γ_vi, the abstract MDP's discount, in (0, 1) (default 0.99, so R(1 − γ_vi) = 1).
        relative: Φ(z) = ω·(V(z) − V(z0)), so that the start is 0 (default ``False``).
        max_states: as for ``mdp``.
        space: as for ``mdp``.
    """
    pot = MDPVIPotential(task, vi_reward=vi_reward, vi_gamma=vi_gamma, relative=relative, predicates=predicates,
                         max_states=max_states, space=space)
    pot.scale = _auto(scale, max_return, pot.top, "mdp-vi")
    return pot


def _build_goal_count(
    task: Task,
    plan: Plan | None,
    *,
    scale: float | str,
    max_return: float | None,
    predicates: frozenset[str] | None,
    count_predicates: Iterable[str] | None = None,
) -> GoalCountPotential:
    """``goal-count``: ω times the number of counted goal atoms true (the plan is not used).

    Options:
        count_predicates: count only the goal atoms of these predicates (default: every goal
            atom); ``["taken"]`` on the flag task is the paper's flags(s).
    """
    pot = GoalCountPotential(task, count_predicates=count_predicates, predicates=predicates)
    pot.scale = _auto(scale, max_return, float(pot.n_atoms), "goal-count")
    return pot


def _build_composed(
    task: Task,
    plan: Plan | None,
    *,
    scale: float | str,
    max_return: float | None,
    predicates: frozenset[str] | None,
    count_predicates: Iterable[str] | None = None,
    step_values: Sequence[float] | None = None,
) -> WeightedSum:
    """``composed``: ``plan`` + ``goal-count`` with one ω for both.

    Options:
        count_predicates: as for ``goal-count``.
        step_values: as for ``plan``.
    """
    plan = _require_plan(plan, "composed")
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
        PotentialSpec("mdp-vi", False, "abstract MDP's value function, R on entering the goal", _build_mdp_vi),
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


def potential_options(name: str) -> frozenset[str]:
    """The options :func:`build_potential` accepts for a registered potential.

    Beyond ``scale``, ``max_return``, ``predicates`` and ``offset`` (:data:`GENERIC_OPTIONS`),
    which every potential takes. A caller holding one set of options for several potentials
    keeps, for each, those named here (and passes ``offset`` once, to the whole: see
    :func:`build_potential`).

    Raises:
        ConfigurationError: unknown name (names the closest one).
    """
    return get_potential_spec(name).options


def _check_options(spec: PotentialSpec, given: Iterable[str]) -> None:
    """Refuse the options ``spec`` does not declare, naming the closest valid one."""
    bad = sorted(set(given) - spec.options - GENERIC_OPTIONS)
    if not bad:
        return
    valid = sorted(spec.options)
    problems = []
    misplaced = False
    for option in bad:
        hint = closest(option, valid) if valid else ""
        near = f" ({hint})" if hint.startswith("did you mean") else ""
        owners = [n for n, s in POTENTIALS.items() if option in s.options]
        if owners:
            misplaced = True
            problems.append(f"does not take option {option!r}, an option of {', '.join(owners)}{near}")
        else:
            problems.append(f"has no option {option!r}{near}")
    listing = ", ".join(valid) if valid else "none"
    advice = (" (to give one set of options to several potentials, keep for each those of potential_options(name))"
              if misplaced else "")
    raise ConfigurationError(
        f"potential {spec.name!r} {', and '.join(problems)}; its options are: {listing} "
        f"(besides scale, max_return, predicates and offset){advice}"
    )


def build_potential(
    name: str,
    task: Task,
    plan: Plan | None = None,
    *,
    scale: float | str = 1.0,
    max_return: float | None = None,
    predicates: Iterable[str] | None = None,
    offset: float = 0.0,
    **options: Any,
) -> Potential:
    """Build a registered potential.

    Args:
        name: a key of :data:`POTENTIALS`.
        task: the ground task.
        plan: the plan, for potentials that need one.
        scale: ω, a number or ``"auto"`` (then ``max_return`` is needed; see the table above).
        max_return: the task's maximum return, for ``scale="auto"``.
        predicates: the predicates the abstraction reports.
        offset: c, a level added to Φ everywhere, in reward units (after the scale): the
            result is an :class:`~planshape.potentials.base.OffsetPotential` Φ + c (the
            potential itself when c is 0). F then changes by −(1 − γ)c on every non-terminal
            step, and by −c into a terminal state whose Φ is taken as 0. With Q initialised to
            0 the level changes learning (it acts as an initial Q; see "A potential's level
            matters" in docs/shaping-a-new-environment.md).
        **options: the potential's own options (:func:`potential_options` lists them):
            ``step_values`` (plan, plan-strict, composed), ``count_predicates`` (goal-count,
            composed, mdp-return), ``max_states`` and ``space`` (mdp, mdp-path, mdp-return,
            mdp-vi), ``end_atoms``, ``reward_per_atom`` and ``mdp_gamma`` (mdp-return),
            ``vi_reward``, ``vi_gamma`` and ``relative`` (mdp-vi).

    Raises:
        ConfigurationError: an unknown potential, a missing plan, an offset that is not a
            finite number, or an option the potential does not take (naming the closest valid
            option and listing them all).
    """
    spec = get_potential_spec(name)
    _check_options(spec, options)
    if spec.needs_plan and plan is None:
        raise ConfigurationError(f"potential {name!r} needs a plan; pass plan= (from planshape.solve)")
    check_offset(offset)
    preds = None if predicates is None else frozenset(p.lower() for p in predicates)
    pot = spec.build(task, plan, scale=scale, max_return=max_return, predicates=preds, **options)
    return with_offset(pot, offset)


def check_offset(offset: Any) -> float:
    """``offset`` as a float, or a ConfigurationError showing the value."""
    if isinstance(offset, bool) or not isinstance(offset, Real) or not math.isfinite(float(offset)):
        raise ConfigurationError(f"offset must be a finite number (a level in reward units), got {offset!r}")
    return float(offset)


def with_offset(potential: Potential, offset: float) -> Potential:
    """Φ + c for a whole potential (a combination is moved once, not term by term); Φ itself for c = 0."""
    c = check_offset(offset)
    return OffsetPotential(potential, c) if c != 0 else potential
