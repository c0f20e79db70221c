"""Knowledge revision while learning: the part of ``shape_env(..., revise=...)`` that lives in the wrapper.

A :class:`KnowledgeReviser` belongs to one :class:`~planshape.wrappers.ShapeReward`. It records
every step's abstract transition into a :class:`~planshape.planning.revision.TransitionLog` (on the
abstraction's predicates) and every terminated episode's last abstract state with its env return
(the evidence of goal revision), calls :func:`~planshape.planning.revision.revise` at episode boundaries
(and, with ``switch="step"``, at the step where new evidence arrives), and when an event brings a new
plan it rebuilds the potential for the revised task with the same recipe (name, options, scale,
offset) and hands it to the wrapper. See docs/knowledge-revision.md.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

from planshape.errors import ConfigurationError
from planshape.fileio import write_text_atomic
from planshape.planning.plan import Plan
from planshape.planning.revision import Revision, RevisionEvent, TransitionLog, replan, revise, write_problem
from planshape.planning.task import Task
from planshape.potentials.base import Potential

if TYPE_CHECKING:
    from planshape.wrappers.shape_reward import ShapeReward

#: The values of ``switch=``: when a new plan's potential takes over.
SWITCHES = ("episode", "step")


def check_revise(revise: Any) -> Revision | None:
    """``revise=`` as a :class:`Revision` (``True``: the defaults) or ``None`` (``None``/``False``: off).

    Raises:
        ConfigurationError: anything else, shown with its value.
    """
    if revise is None or revise is False:
        return None
    if revise is True:
        return Revision()
    if isinstance(revise, Revision):
        return revise
    raise ConfigurationError(
        f"revise must be None, True or a planshape.planning.revision.Revision(...), got {type(revise).__name__}: "
        f"{revise!r:.80}"
    )


def check_switch(switch: Any) -> str:
    """``switch=`` when it is ``"episode"`` or ``"step"``.

    Raises:
        ConfigurationError: anything else, shown with its value.
    """
    if not isinstance(switch, str) or switch not in SWITCHES:
        raise ConfigurationError(f"switch must be one of {SWITCHES}, got {switch!r}")
    return switch


def event_record(event: RevisionEvent) -> dict[str, Any]:
    """A :class:`RevisionEvent` as a small JSON-able dict.

    Keys: ``episode``, ``added``, ``removed``, ``restored`` (sorted lists of static facts),
    ``goals_added`` (the sorted goal atoms added; empty unless ``Revision(goals=True)``),
    ``plan_length`` (the length of the plan shaped with from then on: the new plan's, or the kept
    one's when the revised task has no plan; an int either way, so that vector envs can stack it),
    ``kept_plan`` (whether the revised task had no plan and the last solvable plan is kept) and
    ``message``.
    """
    return {
        "episode": event.episode,
        "added": sorted(event.added),
        "removed": sorted(event.removed),
        "restored": sorted(event.restored),
        "goals_added": sorted(event.goals_added),
        "plan_length": len(event.current_plan) if event.current_plan is not None else -1,
        "kept_plan": event.plan is None,
        "message": event.message,
    }


class KnowledgeReviser:
    """The revision state of one shaped env: the log, the events, the current knowledge and plan.

    Args:
        params: the :class:`Revision` parameters (budget ``attempts``, K ``max_revisions``,
            ``min_episodes``, ...).
        task: the knowledge the shaping starts from.
        plan: its plan.
        recipe: how the potential is built, a :class:`~planshape.wrappers.prepared.PotentialRecipe` (its
            ``build(task, plan)`` is called for each revised task and plan; typed ``Any`` here because
            prepared.py imports this module).
        planner: the planner backend to replan with; ``timeout`` its time-out.
        predicates: the observed predicates (the abstraction's, else the task's fluent ones).
        switch: ``"episode"`` (a new potential from the next episode on) or ``"step"`` (from the step
            where the evidence arrives).
        log_path: a file to write the events to as JSON lines after each event (``None``: none).

    Attributes:
        log: the :class:`TransitionLog` of every step (and of every terminated episode's end).
        events: the :class:`RevisionEvent` s, oldest first.
        task, plan: the current knowledge and the plan shaped with (the last solvable ones).
        episode: the current episode (0 from the first reset; -1 before it).
        cache: the replanning cache (plans by revised initial state).
    """

    def __init__(self, params: Revision, task: Task, plan: Plan, recipe: Any, *, planner: str,
                 timeout: float | None, predicates: Any, switch: str = "episode",
                 log_path: str | Path | None = None) -> None:
        self.params = params
        self.task = task
        self.plan = plan
        self.recipe = recipe
        self.planner = planner
        self.timeout = timeout
        self.switch = check_switch(switch)
        self.log_path = log_path
        self.log = TransitionLog(predicates)
        self.events: list[RevisionEvent] = []
        self.latest: dict[str, Any] | None = None
        self.episode = -1
        self.cache: dict = {}
        self._z: frozenset[str] | None = None
        self._return = 0.0  # the env return of the episode so far (for the log's terminal states)
        self._pending = False
        self._warned = False

    # -- hooks called by ShapeReward

    def boundary(self, wrapper: ShapeReward) -> None:
        """At a reset: revise from the episodes so far (if there is new evidence), then count the new episode."""
        if self.episode >= 0:
            self._maybe_revise(wrapper, self.episode)
        self.episode += 1
        self._z = None
        self._return = 0.0

    def start(self, z: frozenset[str]) -> None:
        """The episode's first abstract state."""
        self._z = z
        self._return = 0.0

    def observe(self, wrapper: ShapeReward, z_next: frozenset[str], env_reward: float = 0.0,
                terminated: bool = False) -> None:
        """One step to ``z_next`` with the env's (unshaped) reward ``env_reward``; ``terminated`` as the env said.

        Records ``(z, z')``, and when the step terminated the episode, ``z'`` with the episode's env
        return as a terminal state (:meth:`TransitionLog.record_end`; a truncated episode is not
        one). Notes new evidence; with ``switch="step"``, revises now if there is some.
        """
        z, log = self._z, self.log
        self._z = z_next
        if z is None:
            return
        count, visits = log.record(self.episode, z, z_next)
        self._return += env_reward
        # New evidence: a change seen min_count times (facts to add), or a state's budget of steps reached
        # (a plan transition out of it may be refuted). Nothing else can change revise's answer.
        if (z != z_next and count == self.params.min_count) or visits == self.params.attempts:
            self._pending = True
        # A nan return (the wrapper warns about it) is no evidence about the goal.
        if terminated and self._return == self._return:
            ended = log.record_end(self.episode, z_next, self._return)
            # Goal evidence: a terminal state reaching min_count makes new pairs (goal_proposals); more
            # episodes in states already counted can only take proposals away.
            if self.params.goals and ended.count == self.params.min_count:
                self._pending = True
        if self._pending and self.switch == "step":
            self._maybe_revise(wrapper, self.episode)

    @property
    def record(self) -> dict[str, Any] | None:
        """The latest event as ``info["planshape"]["revision"]`` reports it (a copy), or ``None``."""
        return None if self.latest is None else dict(self.latest)

    # -- revising

    def _maybe_revise(self, wrapper: ShapeReward, episode: int) -> None:
        if not self._pending:
            return
        due = self.params.due(self.events, episode)
        if due == "spent":
            self._pending = False
            return
        if due == "wait":
            return  # the evidence waits for the next allowed boundary
        self._pending = False
        event = revise(self.task, self.log, self.plan, self.params, history=self.events, episode=episode,
                       planner=self.planner, timeout=self.timeout, cache=self.cache, predicates=self.log.predicates)
        if event is None:
            return
        self.events.append(event)
        self.latest = event_record(event)
        if event.plan is not None:
            self.task, self.plan = event.task, event.plan
            potential = self.recipe.build(self.task, self.plan)
            # A new potential with its own, empty Fig. 1 memory: Max(z) holds step values of the old
            # plan, whose step indices mean nothing in the new plan.
            potential.reset()
            wrapper.potential, wrapper.task, wrapper.plan = potential, self.task, self.plan
            # The new plan's states may already have used up their budget: look again at the next chance.
            self._pending = True
        elif not self._warned:
            self._warned = True
            warnings.warn(f"{event.message}; this warning is shown once per wrapper", UserWarning, stacklevel=4)
        if self.log_path is not None:
            self.write_log(self.log_path)

    # -- output

    def write_log(self, path: str | Path) -> Path:
        """Write the events as JSON lines (one :func:`event_record` per line), atomically."""
        if path is None or (isinstance(path, str) and not path):
            raise ConfigurationError("the revision log needs a path to write to")
        text = "".join(json.dumps(event_record(e), sort_keys=True) + "\n" for e in self.events)
        return write_text_atomic(path, text)

    def write_problem(self, path: str | Path) -> Path:
        """Write the current (revised) problem as PDDL, atomically."""
        return write_problem(self.task, path)


def check_revision_options(revise: Any, switch: Any, revision_log: Any) -> Revision | None:
    """``revise=``, ``switch=`` and ``revision_log=`` checked together; ``revise`` as a Revision, or None (off).

    Raises:
        ConfigurationError: a bad value, or ``switch=``/``revision_log=`` given without ``revise=``.
    """
    params = check_revise(revise)
    switch = check_switch(switch)
    if revision_log is not None and not isinstance(revision_log, str | Path):
        raise ConfigurationError(f"revision_log must be a path (str or Path) or None, got {revision_log!r:.80}")
    if params is None and (switch != "episode" or revision_log is not None):
        raise ConfigurationError(f"switch={switch!r} and revision_log={revision_log!r} are options of revise=; "
                                 "pass revise=True (or a Revision) to revise the knowledge")
    return params


def has_potential_objects(spec: Any) -> bool:
    """Whether a weighted combination (``{potential: weight}`` or ``[(weight, potential)]``) holds a Potential object.

    Such a combination cannot be rebuilt for a revised task. Malformed pairs are skipped here (they are
    :func:`~planshape.wrappers.prepared.potential_from_spec`'s to refuse, with its message).
    """
    if not isinstance(spec, dict | list | tuple):
        return False
    pairs = spec.keys() if isinstance(spec, dict) else (
        p[1] for p in spec if isinstance(p, tuple | list) and len(p) == 2)
    return any(isinstance(p, Potential) for p in pairs)


def check_revision_request(revise: Any, switch: Any, revision_log: Any, problem: Any,
                           potential: Any) -> Revision | None:
    """The revision arguments checked before anything is read or planned; ``revise`` as a Revision or None.

    Used by :func:`~planshape.wrappers.shape_env`, ``ShapeRewardFromPDDL`` and ``PreparedShaping.wrap``.

    Raises:
        ConfigurationError: a bad ``revise``, ``switch`` or ``revision_log``; a problem function (each
            episode has its own knowledge); a Potential object, alone or in a combination (it cannot be
            rebuilt for a revised task).
    """
    params = check_revision_options(revise, switch, revision_log)
    if params is None:
        return None
    if problem is not None and callable(problem) and not isinstance(problem, dict):
        raise ConfigurationError("revise= needs one fixed task; with a problem function each episode has its own "
                                 f"knowledge, which is not revised (problem={problem!r:.60})")
    if isinstance(potential, Potential) or has_potential_objects(potential):
        raise ConfigurationError("revise= rebuilds the potential for each revised task, so potential must be a name "
                                 f"or {{name: weight}} of names, not a Potential object ({potential!r:.60})")
    return params


def attach_revision(wrapper: ShapeReward, prepared: Any, revise_arg: Any, *, switch: str = "episode",
                    revision_log: str | Path | None = None, planner: str = "fast-downward-opt",
                    timeout: float | None = 60.0) -> ShapeReward:
    """Give ``wrapper`` a :class:`KnowledgeReviser` made from ``prepared`` (a PreparedShaping); ``wrapper`` returned.

    Raises:
        ConfigurationError: revision is asked for a potential it cannot rebuild (a Potential object,
            a problem function), or a bad ``switch``/``revision_log``.
    """
    params = check_revision_options(revise_arg, switch, revision_log)
    if params is None:
        return wrapper
    switch = check_switch(switch)
    recipe = getattr(prepared, "recipe", None)
    if prepared.task is None or recipe is None:
        raise ConfigurationError("revise= needs one fixed task (a domain and problem, or a Task); with a problem "
                                 "function each episode has its own knowledge, which is not revised")
    if not recipe.rebuildable:
        raise ConfigurationError(f"revise= rebuilds the potential for each revised task, so potential must be a name "
                                 f"or {{name: weight}} of names, not a Potential object ({recipe.potential!r:.80})")
    plan = prepared.plan if prepared.plan is not None else replan(prepared.task, planner, timeout)
    wrapper.revision = KnowledgeReviser(params, prepared.task, plan, recipe, planner=planner, timeout=timeout,
                                        predicates=recipe.predicates, switch=switch, log_path=revision_log)
    if wrapper.plan is None:
        wrapper.plan = plan
    return wrapper


__all__ = [
    "KnowledgeReviser",
    "SWITCHES",
    "attach_revision",
    "check_revision_request",
    "has_potential_objects",
    "check_revise",
    "check_revision_options",
    "check_switch",
    "event_record",
]
