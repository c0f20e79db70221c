"""``check_abstraction``: run a shaped env for a while and report what the abstraction and Φ did.

In the spirit of gymnasium's ``check_env``: before training on a shaped env, run it with
random (seeded) or given actions and look at what the abstraction reported. The silent
failures of plan-based shaping all show up in the report: an abstraction whose states never
match a plan state, a start state that is not the plan's z0, fluent atoms of the task that are
never reported, and a Φ that never changes (so the shaping is 0 everywhere).
"""

from __future__ import annotations

import copy
import warnings
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym

from planshape.atoms import restrict
from planshape.errors import ConfigurationError, PlanshapeError
from planshape.wrappers.shape_reward import INFO_KEY, ShapeReward, find_shape_reward

#: How many examples of a kind the report prints.
_SHOWN = 5


def _atoms(z: frozenset[str]) -> str:
    return "{" + ", ".join(sorted(z)) + "}"


def _some(items: Sequence[str], total: int | None = None) -> str:
    total = len(items) if total is None else total
    shown = ", ".join(items[:_SHOWN])
    return shown + (f", ... ({total - _SHOWN} more)" if total > _SHOWN else "")


@dataclass
class AbstractionReport:
    """What :func:`check_abstraction` saw.

    Attributes:
        steps: the steps run.
        episodes: the resets (the first included).
        states: each abstract state seen (at resets and steps), with how often it was seen.
        plan_steps: the plan step of each plan state seen (empty when the potential reports no
            ``plan_step``, see ``reports_plan_step``).
        reports_plan_step: whether the potential reports ``plan_step`` (plan potentials do).
        start_state: the start state the potential expects at the last reset (``None``: none).
        start_matched: for each reset, whether its abstract state was the potential's start
            state (``None`` entries when the potential expects no start).
        start_mismatches: the distinct abstract states at resets that did not match.
        never_reported: fluent atoms of the task, on the predicates the abstraction reports,
            that no state seen held (``None`` without a task).
        unreported_predicates: fluent predicates of the task the abstraction does not report
            (states are compared without them; ``None`` without a task).
        phi_min, phi_max: the range of Φ over the states seen.
        problems: what makes the shaping wrong or zero; the check passed when there is none.
        warnings: what may be harmless but deserves a look (including the warnings the run raised).
    """

    steps: int = 0
    episodes: int = 0
    states: Counter = field(default_factory=Counter)
    plan_steps: dict[frozenset[str], int] = field(default_factory=dict)
    reports_plan_step: bool = False
    start_state: frozenset[str] | None = None
    start_matched: list[bool | None] = field(default_factory=list)
    start_mismatches: list[frozenset[str]] = field(default_factory=list)
    never_reported: frozenset[str] | None = None
    unreported_predicates: frozenset[str] | None = None
    phi_min: float = float("inf")
    phi_max: float = float("-inf")
    problems: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Whether no problem was found."""
        return not self.problems

    @property
    def plan_states(self) -> int:
        """How many distinct states seen were plan states."""
        return len(self.plan_steps)

    def __str__(self) -> str:
        lines = [f"check_abstraction: {self.steps} steps, {self.episodes} episodes: "
                 + ("no problems found" if self.ok else f"{len(self.problems)} problem(s)")]
        examples = [_atoms(z) for z, _ in self.states.most_common()]
        lines.append(f"  abstract states seen: {len(self.states)}" + (f" (most seen first: {_some(examples)})"
                                                                      if examples else ""))
        if self.reports_plan_step:
            reached = sorted(set(self.plan_steps.values()))
            lines.append(f"  plan states among them: {self.plan_states}"
                         + (f" (plan steps {_some([str(s) for s in reached])})" if reached else ""))
        if self.start_state is not None:
            matched = sum(1 for m in self.start_matched if m)
            lines.append(f"  start state {_atoms(self.start_state)} matched at {matched} of "
                         f"{len(self.start_matched)} resets")
        if self.never_reported is not None:
            lines.append(f"  fluent atoms never reported: {len(self.never_reported)}"
                         + (f" ({_some(sorted(self.never_reported))})" if self.never_reported else ""))
        if self.unreported_predicates:
            lines.append(f"  fluent predicates the abstraction does not report (not compared): "
                         f"{', '.join(sorted(self.unreported_predicates))}")
        if self.states:
            lines.append(f"  Φ from {self.phi_min:g} to {self.phi_max:g}")
        for title, items in (("problems", self.problems), ("warnings", self.warnings)):
            if items:
                lines.append(f"  {title}:")
                lines.extend(f"    - {item}" for item in items)
        return "\n".join(lines)


ActionSource = Sequence[Any] | Callable[[Any], Any] | None


def check_abstraction(
    env: gym.Env,
    steps: int | None = None,
    actions: ActionSource = None,
    seed: int | None = 0,
    *,
    copy_env: bool = True,
) -> AbstractionReport:
    """Run a shaped env and report what its abstraction reported and what Φ did.

    Run it once before training: every way plan-based shaping silently gives Φ ≡ 0 shows up
    in the report's ``problems``.

    Args:
        env: an env with a :class:`~planshape.wrappers.ShapeReward` in its wrapper chain (what
            :func:`~planshape.shape_env` returns, possibly wrapped further).
        steps: the steps to run (default 1000, or as many as ``actions`` holds).
        actions: ``None`` for random actions (from a copy of the action space seeded with
            ``seed``), a sequence of actions taken in order, or a policy ``actions(observation)``.
        seed: seeds the first reset and the random actions.
        copy_env: run on ``copy.deepcopy(env)`` (the default), so the env and its potential's
            memory (Fig. 1's ``Max``) are as they were; ``False`` runs on ``env`` itself and then
            calls ``potential.reset_memory()`` (the env is left mid-episode: reset it).

    Returns:
        An :class:`AbstractionReport`; ``print`` it, or test ``report.ok``.

    Raises:
        ConfigurationError: no ShapeReward in ``env``, a bad argument, or an env that cannot be
            copied (then pass ``copy_env=False``).
    """
    if find_shape_reward(env) is None:
        raise ConfigurationError(
            f"check_abstraction needs an env with a ShapeReward in its wrapper chain (what shape_env returns), "
            f"got {env!r}"
        )
    if not isinstance(copy_env, bool):
        raise ConfigurationError(f"copy_env must be True or False, got {copy_env!r}")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)):
        raise ConfigurationError(f"seed must be an int or None, got {seed!r}")
    policy, steps = _action_source(actions, steps)
    if copy_env:
        try:
            target = copy.deepcopy(env)
        except Exception as exc:  # any env may refuse to be copied; say what to do instead
            raise ConfigurationError(
                f"check_abstraction cannot copy the env ({type(exc).__name__}: {exc}); pass copy_env=False to run "
                "on the env itself (its potential's memory is reset afterwards)"
            ) from exc
    else:
        target = env
    shaper = find_shape_reward(target)
    assert shaper is not None  # a copy has its own ShapeReward
    if policy is None:
        space = copy.deepcopy(target.action_space)
        space.seed(seed)
        policy = lambda observation: space.sample()  # noqa: E731
    report = AbstractionReport()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            _run(target, shaper, policy, steps, seed, report)
    finally:
        if not copy_env:
            shaper.potential.reset_memory()
    report.warnings.extend(dict.fromkeys(str(w.message) for w in caught))
    _conclude(shaper, report)
    return report


def _action_source(actions: ActionSource, steps: int | None) -> tuple[Callable[[Any], Any] | None, int]:
    if steps is not None and (isinstance(steps, bool) or not isinstance(steps, int) or steps < 1):
        raise ConfigurationError(f"steps must be a positive int, got {steps!r}")
    if actions is None:
        return None, 1000 if steps is None else steps
    if callable(actions):
        return actions, 1000 if steps is None else steps
    if isinstance(actions, str) or not isinstance(actions, Sequence):
        raise ConfigurationError(
            f"actions must be None (random), a sequence of actions or a policy actions(observation), got {actions!r}"
        )
    if not actions:
        raise ConfigurationError("actions is empty; give at least one action, or None for random actions")
    if steps is None:
        steps = len(actions)
    if steps > len(actions):
        raise ConfigurationError(
            f"steps={steps} but actions holds only {len(actions)}; give more actions or fewer steps"
        )
    it = iter(actions)
    return (lambda observation: next(it)), steps


def _record(report: AbstractionReport, info: dict) -> None:
    facts = info[INFO_KEY]
    z, phi = facts["abstract_state"], float(facts["potential"])
    report.states[z] += 1
    report.phi_min = min(report.phi_min, phi)
    report.phi_max = max(report.phi_max, phi)
    if "plan_step" in facts:
        report.reports_plan_step = True
        if facts["plan_step"] is not None and facts["plan_step"] >= 0:
            report.plan_steps[z] = int(facts["plan_step"])


def _reset(target: gym.Env, shaper: ShapeReward, seed: int | None, report: AbstractionReport) -> Any:
    observation, info = target.reset(seed=seed)
    report.episodes += 1
    _record(report, info)
    report.start_matched.append(shaper.start_matched)
    report.start_state = shaper.potential.start_state()
    if shaper.start_matched is False:
        z = info[INFO_KEY]["abstract_state"]
        if z not in report.start_mismatches:
            report.start_mismatches.append(z)
    return observation


def _run(target: gym.Env, shaper: ShapeReward, policy: Callable[[Any], Any], steps: int, seed: int | None,
         report: AbstractionReport) -> None:
    try:
        observation = _reset(target, shaper, seed, report)
        for i in range(steps):
            observation, _, terminated, truncated, info = target.step(policy(observation))
            report.steps += 1
            _record(report, info)
            if (terminated or truncated) and i < steps - 1:
                observation = _reset(target, shaper, None, report)
    except PlanshapeError as exc:  # e.g. an atom the task does not know: the report says where it stopped
        report.problems.append(
            f"the run stopped after {report.steps} steps: {type(exc).__name__}: {exc}"
        )


def _conclude(shaper: ShapeReward, report: AbstractionReport) -> None:
    potential, task = shaper.potential, shaper.task
    preds = shaper.abstract_predicates
    seen_atoms = frozenset().union(*report.states) if report.states else frozenset()
    if task is not None:
        compared = task.fluent_predicates if preds is None else preds
        report.never_reported = restrict(task.fluents, compared) - seen_atoms
        report.unreported_predicates = task.fluent_predicates - compared
    if not report.states:
        return
    if report.phi_min == report.phi_max:
        report.problems.append(
            f"Φ was {report.phi_min:g} at every one of the {len(report.states)} abstract state(s) seen, so the shaping "
            "was γΦ − Φ, never a signal: check that the abstraction's states reach plan states (or run more steps)"
        )
    if report.reports_plan_step and potential.follows_plan:
        off_start = [z for z, s in report.plan_steps.items() if s > 0]
        if not report.plan_steps:
            report.problems.append(
                "no state seen was a plan state: compare the abstraction's atoms with the plan's states "
                "(planshape plan DOMAIN PROBLEM prints them)"
            )
        elif not off_start:
            report.warnings.append(
                "no plan state past the start was reached; run more steps, or give actions that follow the plan"
            )
    mismatched = sum(1 for m in report.start_matched if m is False)
    if mismatched and report.start_state is not None:
        seen = _some([_atoms(z) for z in report.start_mismatches])
        report.problems.append(
            f"the abstract state at reset was not the plan's start state {_atoms(report.start_state)} at "
            f"{mismatched} of {len(report.start_matched)} resets (seen: {seen}): check the abstraction's atoms "
            "against the problem's :init"
        )
    if report.never_reported:
        report.warnings.append(
            f"{len(report.never_reported)} fluent atom(s) of the task were never reported "
            f"({_some(sorted(report.never_reported))}): the run may not have got there, or the abstraction never "
            "reports them (then states that need them never match the plan)"
        )


__all__ = ["AbstractionReport", "check_abstraction"]
