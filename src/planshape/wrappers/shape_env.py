"""``shape_env``: from a gymnasium env and PDDL knowledge to a shaped env, in one call."""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import gymnasium as gym

from planshape.abstraction import Abstraction, AbstractionFn, abstraction_from_spec, abstraction_spec
from planshape.errors import ConfigurationError
from planshape.planning.plan import Plan
from planshape.planning.revision import Revision
from planshape.planning.task import Task
from planshape.potentials.base import Potential
from planshape.potentials.episode import DEFAULT_CACHE_SIZE, ProblemLike
from planshape.wrappers.prepared import ProblemArg, potential_from_spec, prepare_shaping
from planshape.wrappers.revising import attach_revision, check_revision_request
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
    revise: bool | Revision | None = None,
    switch: str = "episode",
    revision_log: str | Path | None = None,
    **potential_options: Any,
) -> ShapeReward:
    """Shape ``env`` with a potential built from PDDL knowledge.

    Reads the task, solves it (when the potential needs a plan), builds the potential and
    wraps the env in :class:`ShapeReward`: ``prepare_shaping(...).wrap(env)``, except that
    the potential is not copied (a Potential object given here is ``env.potential``; see
    :func:`~planshape.wrappers.prepared.prepare_shaping`, which also documents every
    argument). For several envs (vector envs), call ``prepare_shaping`` once and ``wrap``
    each env, so the PDDL is read and planned once; ``wrap(env, revise=...)`` gives each env a
    reviser of its own (see :meth:`~planshape.wrappers.prepared.PreparedShaping.wrap`).

    The knowledge: ``domain`` and ``problem`` as files or PDDL text (``problem`` also a
    :class:`~planshape.planning.readers.ProblemSpec`); or ``domain`` a loaded
    :class:`~planshape.planning.task.Task` and no problem; or ``problem`` a function
    ``problem(observation, info)`` of the episode's first observation, for environments
    that draw a new start case at each reset (each distinct problem is planned once, see
    :class:`~planshape.potentials.EpisodePotential`). ``plan=`` (a Plan, replayed on the task)
    or ``plan_file=`` replace planning.

    Φ's level matters (planshape's explanation, measured in the reproduction): with Q at 0, shaping
    by Φ acts like starting Q at Φ (Wiewiora 2003), so a high level makes every untried route look
    worth that much. Use potentials that are 0 at the start, shift one with ``offset=`` (Φ + c), or
    initialise Q consistently ("A potential's level matters" in docs/shaping-a-new-environment.md).

    Args:
        env: any gymnasium environment.
        domain: the PDDL domain (file or text), or a Task.
        problem: the PDDL problem (file, text, ProblemSpec), a problem function, or ``None``.
        abstraction: maps ``(observation, info)`` to the true atoms of the abstract state.
        gamma: the learner's discount (required: shaping keeps optimal policies only for it).
        potential: a name from :data:`planshape.potentials.POTENTIALS` (``"plan"``,
            ``"plan-strict"``, ``"mdp"``, ``"mdp-path"``, ``"mdp-vi"``, ``"goal-count"``, ``"composed"``), a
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
        revise: knowledge revision while learning (docs/knowledge-revision.md): ``None`` (off, the
            default), ``True`` (``Revision()``'s defaults) or a
            :class:`~planshape.planning.revision.Revision`. The env then records every step's abstract
            transition, and at each episode boundary revises the task's static facts from the evidence
            (with ``Revision(goals=True)`` also its goal, from the env returns of terminated episodes;
            under the budget ``attempts``, at most ``max_revisions`` times, ``min_episodes`` apart),
            replans with ``planner`` and shapes with the revised plan's potential (same name, options,
            scale and offset). ``info["planshape"]["revision"]`` is the latest event (a dict) or
            ``None``; ``env.revisions`` holds all; ``env.revision_log(path)`` and
            ``env.write_revised_problem(path)`` write them. When a revised task has no plan, the last
            plan's potential is kept, with one warning.
        switch: with ``revise``, when a new potential takes over: ``"episode"`` (at the next reset) or
            ``"step"`` (at the step the evidence arrives; F there is γΦ_new(s') − Φ_old(s), dynamic
            potential-based shaping, Devlin & Kudenko 2012).
        revision_log: with ``revise``, a file the events are written to (JSON lines, atomically) after each.
        **potential_options: passed to the potential, e.g. ``count_predicates=["taken"]``; an
            option the potential does not take is a ConfigurationError. A combination gives each
            of its potentials the options it takes, and refuses an option none of them takes.

    Returns:
        The wrapped env; ``env.potential``, ``env.task`` and ``env.plan`` are there to inspect
        (for a problem function, ``env.potential.current`` holds the episode's task and plan).
    """
    if not isinstance(env, gym.Env):
        raise ConfigurationError(f"env must be a gymnasium.Env, got {type(env).__name__}")
    revise = check_revision_request(revise, switch, revision_log, problem, potential)
    revision = {"revise_arg": revise, "switch": switch, "revision_log": revision_log, "planner": planner,
                "timeout": timeout}
    if plan is None and precompute is None and not isinstance(domain, Task) and not callable(problem):
        record = _json_record(
            domain=domain, problem=problem, abstraction=abstraction, gamma=gamma, potential=potential,
            planner=planner, plan_file=plan_file, scale=scale, max_return=max_return, timeout=timeout, reader=reader,
            zero_terminal=zero_terminal, ignore_unknown_atoms=ignore_unknown_atoms, cache_size=cache_size,
            **potential_options,
        )
        if record is not None and revise is not None:
            # Revision defaults (revise=True) have a JSON form; a Revision(...) object makes a plain ShapeReward.
            record = None if revise != Revision() else dict(
                record, revise=True, switch=switch, revision_log=None if revision_log is None else str(revision_log))
        if record is not None:
            return ShapeRewardFromPDDL(env, **record)
    prepared = prepare_shaping(
        domain, problem, abstraction=abstraction, gamma=gamma, potential=potential, planner=planner, plan=plan,
        plan_file=plan_file, scale=scale, max_return=max_return, timeout=timeout, reader=reader,
        zero_terminal=zero_terminal, ignore_unknown_atoms=ignore_unknown_atoms, cache_size=cache_size,
        precompute=precompute, **potential_options,
    )
    # The prepared object is used for this env only, so its potential needs no copy: a
    # Potential object passed here is the env's potential.
    wrapper = prepared._wrap(env, prepared.potential)
    if revise is not None:
        attach_revision(wrapper, prepared, **revision)
    return wrapper


def _json_record(**call: Any) -> dict[str, Any] | None:
    """``call`` with paths as strings and the abstraction in its JSON form, or ``None`` if it has none."""
    record = {k: str(v) if isinstance(v, Path) else v for k, v in call.items()}
    if isinstance(record["abstraction"], str | dict):
        spec = record["abstraction"]
    else:
        spec = abstraction_spec(record["abstraction"])
    if spec is None:
        return None
    record["abstraction"] = spec
    try:
        json.dumps(record, allow_nan=False)
    except (TypeError, ValueError):  # an object (a Potential, a Path inside a list ...): no JSON form
        return None
    return record


class ShapeRewardFromPDDL(ShapeReward):
    """A :class:`ShapeReward` that records the names and paths it was made from, not objects.

    :func:`shape_env` returns one when every argument has a JSON form: files or PDDL text,
    potential names (or ``{name: weight}``), numbers and strings, and an abstraction given as
    ``"module:name"``, made by :func:`~planshape.abstraction.from_info`, or bound to a
    module-level name (such as ``planshape.envs.flag_maze_abstraction``). Then
    ``env.spec.to_json()`` works, and ``gym.make(env.spec)`` re-makes the shaped env by
    reading and planning again (with a planner whose plans vary between processes, such as
    pyperplan or symk-opt, the re-made env may follow another plan of the same length).
    Otherwise (a Potential, Task or Plan object, a problem function, a lambda abstraction)
    :func:`shape_env` returns a plain :class:`ShapeReward`, whose spec holds those objects and
    cannot be written as JSON.

    Args:
        env: the environment.
        domain: the PDDL domain (file or text).
        problem: the PDDL problem (file or text).
        abstraction: ``"module:name"``, ``{"from_info": {predicate: info_key}}``, or an abstraction.
        gamma: the learner's discount.
        **call: the other arguments of :func:`shape_env`.
    """

    def __init__(self, env: gym.Env, domain: str, problem: str | None = None, *,
                 abstraction: str | dict | Abstraction | AbstractionFn, gamma: float, **call: Any) -> None:
        shaping = {k: v for k, v in call.items() if k not in ("revise", "switch", "revision_log")}
        prepared = prepare_shaping(domain, problem, abstraction=abstraction_from_spec(abstraction), gamma=gamma,
                                   **shaping)
        ShapeReward.__init__(self, env, prepared.potential, **prepared.wrapper_kwargs())
        if call.get("revise") is not None:
            attach_revision(self, prepared, check_revision_request(call["revise"], call.get("switch", "episode"),
                                                                 call.get("revision_log"), problem, None),
                            switch=call.get("switch", "episode"), revision_log=call.get("revision_log"),
                            planner=call.get("planner", "fast-downward-opt"), timeout=call.get("timeout", 60.0))
        # What gymnasium puts in env.spec: the call, not the objects it made.
        self._saved_kwargs = {"domain": domain, "problem": problem, "abstraction": abstraction,
                              "gamma": prepared.gamma, **call}

    @classmethod
    def class_name(cls) -> str:
        """``"ShapeReward"``: it is one, and reprs and spec names say so (the spec's entry point is this class)."""
        return "ShapeReward"


__all__ = ["ShapeRewardFromPDDL", "potential_from_spec", "shape_env"]
