"""Knowledge revision in the compiled engine (issue 14, part 3): runs made of calls, revised between them.

:func:`run_with_revision` runs a learner on a wrong-knowledge pair (:data:`planshape.envs.PAIRS`)
as a sequence of engine calls with the transition counter on
(:func:`~planshape.experiments.compiled.engine.run_engine` with ``counts=`` and ``stop_at=``).
A call ends after the episode in which new evidence arrives: a change ``z -> z'`` seen
``min_count`` times, ``attempts`` steps spent in some ``z``, or (with ``Revision(goals=True)``)
``min_count`` terminated episodes ending in some ``z``; these are exactly the moments at which
``shape_env(..., revise=...)``'s reviser marks evidence as pending, so both paths revise after the
same episodes (``tests/experiments/compiled/test_differential.py`` compares them bit for bit).
Between two calls the counts of the call are added to a
:class:`~planshape.planning.revision.TransitionLog` (abstract ids to atoms with
:func:`~planshape.experiments.compiled.tabulate.abstract_atoms`; the terminated episodes' last
states with their env returns, for goal revision, with :func:`log_ends`) and
:func:`planshape.planning.revision.revise` says whether the knowledge's static facts (and its
goal) change. On a new plan the potential is tabulated again and Fig. 1's ``Max`` memory restarts
(all zeros); Q, Dyna-Q's model and the generator carry on. A revision takes effect from the next
episode (the boundary); nothing changes inside an episode. ``chunk=N`` instead looks only every
``N`` episodes (fewer looks, later revisions).

The calls continue one epsilon schedule over the whole run (slices of it), so without revision
(``revision=None``) the run is bit-identical to one :func:`run_engine` call of ``episodes`` episodes.

Two choices to know about. Q is carried over as it is when the potential changes (no correction by
the change of Φ): for static potentials a correction Q += Φ_old − Φ_new would make the shaped
learner behave exactly as before the switch (Wiewiora 2003: shaping by Φ is starting Q at Φ), so the
new plan would change nothing; without it, what the learner learned under the wrong shaping stays and the switch acts
like a fresh start of Q by Φ_new − Φ_old (on impossible-transition, SARSA recovers when the door is
removed within tens of episodes, less often when it is removed after hundreds). A revision whose
task has no plan is recorded (``applied=False``, it counts towards ``max_revisions``) but the
knowledge, plan and shaping stay as they were.

The log's per-episode breakdown is per call: a call's counts are recorded under its last episode
(``TransitionLog.first_episode`` is then the last episode of the call in which a transition was
first seen; :func:`~planshape.planning.revision.revise` reads only totals). The terminal states are
recorded under their own episodes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planshape.agents.common import epsilon_array
from planshape.envs import ABSTRACT_PREDICATES, MAX_RETURN, get_pair, load_map
from planshape.errors import ConfigurationError
from planshape.experiments.compiled.engine import EngineResult, EngineState, Learner, Shaping, World, run_engine
from planshape.experiments.compiled.tabulate import abstract_atoms, tabulate
from planshape.planning import load_task, solve
from planshape.planning.plan import Plan
from planshape.planning.revision import Revision, RevisionEvent, TransitionLog, revise
from planshape.planning.task import Task
from planshape.resources import pddl_path

#: The default revision parameters (:class:`~planshape.planning.revision.Revision`'s defaults).
DEFAULT_REVISION = Revision()


def log_from_counts(
    transitions: np.ndarray,
    z_steps: np.ndarray,
    atoms: list[frozenset[str]],
    episode: int,
    log: TransitionLog | None = None,
    predicates: tuple[str, ...] = ABSTRACT_PREDICATES,
) -> TransitionLog:
    """Record the engine's counts in a :class:`TransitionLog`, under ``episode``.

    Args:
        transitions: ``int64[n_z, n_z]`` counts of changes ``z -> z'`` (``EngineResult.transitions``).
        z_steps: ``int64[n_z]`` time steps spent in each ``z`` (``EngineResult.z_steps``).
        atoms: the atom set of every abstract id (:func:`abstract_atoms`).
        episode: the episode to record them under.
        log: a log to add to (``None``: a new one over ``predicates``).
        predicates: the observed predicates of a new log.

    Returns:
        the log: for every ``z``, ``transitions[z, z']`` records of ``(z, z')`` and the remaining
        ``z_steps[z] - transitions[z].sum()`` records of ``(z, z)``, so that its counts and visits
        are the engine's.
    """
    n = len(atoms)
    if transitions.shape != (n, n) or z_steps.shape != (n,):
        raise ConfigurationError(f"counts of shape {transitions.shape} and {z_steps.shape} do not fit {n} ids")
    log = TransitionLog(predicates) if log is None else log
    out = transitions.sum(axis=1)
    stay = z_steps - out
    if (stay < 0).any() or np.diagonal(transitions).any():
        raise ConfigurationError("inconsistent counts: more changes out of a state than steps in it")
    for z, z2 in zip(*np.nonzero(transitions)):
        log.record(int(episode), atoms[z], atoms[z2], int(transitions[z, z2]))
    for z in np.flatnonzero(stay):
        log.record(int(episode), atoms[z], atoms[z], int(stay[z]))
    return log


def log_ends(
    end_z: np.ndarray,
    env_return: np.ndarray,
    truncated: np.ndarray,
    atoms: list[frozenset[str]],
    first_episode: int,
    log: TransitionLog,
) -> TransitionLog:
    """Record the terminated episodes' last abstract states with their env returns in ``log``.

    Episode ``i`` of the arrays is episode ``first_episode + i`` of the run. Truncated episodes are
    left out: where the cap found the agent says nothing about what the environment rewards at
    the end (see :meth:`TransitionLog.record_end`).

    Args:
        end_z: ``int64[E]`` abstract ids of the episodes' last states (``EngineResult.end_z``).
        env_return: ``float64[E]`` their env returns (``EngineResult.env_return``).
        truncated: ``bool[E]`` (``EngineResult.truncated``).
        atoms: the atom set of every abstract id (:func:`abstract_atoms`).
        first_episode: the run's index of the arrays' first episode.
        log: the log to add to.

    Returns:
        ``log``.
    """
    n = end_z.shape[0] if end_z.ndim == 1 else -1
    if env_return.shape != (n,) or truncated.shape != (n,):
        raise ConfigurationError(f"end_z, env_return and truncated of shapes {end_z.shape}, {env_return.shape} and "
                                 f"{truncated.shape} are not one value per episode each")
    if n and (end_z.min() < 0 or end_z.max() >= len(atoms)):
        raise ConfigurationError(f"end_z holds ids outside 0..{len(atoms) - 1}: {end_z.min()}..{end_z.max()}")
    # One record per (state, return) with its count and first episode: the map's rewards are few.
    groups: dict[tuple[int, float], list[int]] = {}
    for i in np.flatnonzero(~truncated):
        key = (int(end_z[i]), float(env_return[i]))
        group = groups.get(key)
        if group is None:
            groups[key] = [1, int(i)]
        else:
            group[0] += 1
    for (z, ret), (count, first) in groups.items():
        log.record_end(int(first_episode) + first, atoms[z], ret, count)
    return log


def pair_knowledge(pair: str, planner: str = "bfs", timeout: float | None = 60.0) -> tuple[Task, Plan]:
    """A pair's knowledge task and its plan: the pair's plan file, else ``planner``'s plan."""
    p = get_pair(pair)
    task = load_task(pddl_path(p.domain), pddl_path(p.problem))
    if p.plan_file is not None:
        return task, solve(task, "file", plan_file=pddl_path(p.plan_file))
    return task, solve(task, planner, timeout=timeout)


def plan_shaping(
    task: Task,
    plan: Plan,
    world_or_map: Any,
    *,
    potential: str = "plan",
    gamma: float,
    scale: float | str = 1.0,
    max_return: float = MAX_RETURN,
    zero_terminal: bool = False,
) -> Shaping:
    """The engine tables of a registered potential over ``task`` and ``plan`` (as the reproduction builds them)."""
    from planshape.potentials import build_potential, potential_options

    options = {k: v for k, v in {"count_predicates": ("taken",)}.items() if k in potential_options(potential)}
    pot = build_potential(potential, task, plan, scale=scale, max_return=max_return,
                          predicates=ABSTRACT_PREDICATES, **options)
    return tabulate(pot, world_or_map, gamma, zero_terminal)


@dataclass(frozen=True)
class RevisionRecord:
    """A revision of a run, as :func:`run_with_revision` applied it.

    Attributes:
        episode: the first episode that ran with the revised knowledge (a chunk boundary).
        event: the :class:`~planshape.planning.revision.RevisionEvent` (``event.episode`` is the last
            episode observed before it).
        applied: whether the shaping changed (the revised task had a plan); otherwise the knowledge
            and plan stay as they were.
    """

    episode: int
    event: RevisionEvent = field(repr=False)
    applied: bool

    @property
    def added(self) -> frozenset[str]:
        """Static facts added."""
        return self.event.added

    @property
    def removed(self) -> frozenset[str]:
        """Static facts removed."""
        return self.event.removed

    @property
    def goals_added(self) -> frozenset[str]:
        """Goal atoms added (goal revision, ``Revision(goals=True)``)."""
        return self.event.goals_added

    @property
    def plan_length(self) -> int | None:
        """Length of the new plan (``None`` when the revised task had none)."""
        return None if self.event.plan is None else len(self.event.plan)


@dataclass(frozen=True)
class RevisionRun:
    """A run made by :func:`run_with_revision`.

    Attributes:
        result: the per-episode arrays of all chunks, concatenated, as an
            :class:`~planshape.experiments.compiled.engine.EngineResult` (its ``transitions`` and
            ``z_steps`` are the whole run's counts, ``end_z`` every episode's last abstract id;
            ``state`` the final learner state).
        events: the revisions applied or tried, in order.
        task: the knowledge at the end.
        plan: the plan at the end.
        log: the transition log at the end.
        final_log: with ``final_window``, the transitions of the last ``final_window`` episodes
            (recorded under the last episode); else ``None``.
    """

    result: EngineResult
    events: list[RevisionRecord]
    task: Task = field(repr=False)
    plan: Plan = field(repr=False)
    log: TransitionLog = field(repr=False)
    final_log: TransitionLog | None = field(default=None, repr=False)


def run_with_revision(
    pair: str,
    learner: Learner,
    episodes: int,
    rng: np.random.Generator | int,
    *,
    chunk: int | None = None,
    revision: Revision | None = DEFAULT_REVISION,
    planner: str = "bfs",
    potential: str = "plan",
    scale: float | str = 1.0,
    max_return: float = MAX_RETURN,
    zero_terminal: bool = False,
    max_episode_steps: int | None = None,
    timeout: float | None = 60.0,
    cache: dict | None = None,
    knowledge: tuple[Task, Plan] | None = None,
    final_window: int | None = None,
) -> RevisionRun:
    """Run ``learner`` on ``pair`` for ``episodes`` episodes, revising the knowledge at episode boundaries.

    With ``chunk=None`` (the default) the boundaries are the generic path's: the engine runs until
    the episode in which new evidence arrives (a change ``z -> z'`` seen ``revision.min_count``
    times, or ``revision.attempts`` steps in some ``z``), and the knowledge is revised after it,
    exactly as ``shape_env(..., revise=revision)`` does per episode (the differential test compares
    the two). With ``chunk=N`` the knowledge is revised only every ``N`` episodes (fewer checks, later
    revisions).

    Args:
        pair: a pair of :data:`planshape.envs.PAIRS` (its world and its knowledge).
        learner: the engine learner (its ``gamma`` is also the shaping's, as in the reproduction).
        episodes: episodes of the whole run.
        rng: a generator (it advances) or a seed.
        chunk: ``None`` (revise after any episode with new evidence) or episodes between two checks.
        revision: the :class:`~planshape.planning.revision.Revision` parameters, or ``None`` for no
            revision (one run, bit-identical to one engine call).
        planner: the planner of the initial plan (when the pair has no plan file) and of every replan.
        potential: the registered potential over the plan (``"plan"``: Fig. 1).
        scale: the potential's scale ω (1 in the headline configs: plan steps).
        max_return: the range ``scale="auto"`` scales to.
        zero_terminal: Φ of a terminal state is 0 in F (``False``, the headline configs' raw terminal Φ).
        max_episode_steps: the world's step cap (default: the map's).
        timeout: the planner's time-out.
        cache: plans by revised init, shared by the caller across runs (see
            :func:`~planshape.planning.revision.replan`); ``None``: one per run.
        knowledge: ``(task, plan)`` to start from instead of :func:`pair_knowledge`.
        final_window: record the last this-many episodes' transitions in ``RevisionRun.final_log``
            too (what the learnt behaviour does, e.g. whether its route uses an added door); the run
            is the same with or without.

    Returns:
        a :class:`RevisionRun`.
    """
    if final_window is not None and (isinstance(final_window, bool) or not isinstance(final_window, int)
                                     or not 1 <= final_window <= episodes):
        raise ConfigurationError(f"final_window must be None or an int in [1, {episodes}], got {final_window!r}")
    for name, v in (("episodes", episodes), ("chunk", 1 if chunk is None else chunk)):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1:
            raise ConfigurationError(f"{name} must be a positive int, got {v!r}")
    if revision is not None and not isinstance(revision, Revision):
        raise ConfigurationError(f"revision must be a Revision or None, got {revision!r:.80}")
    p = get_pair(pair)
    flag_map = load_map(p.map_name)
    world = World.from_env(flag_map, max_episode_steps=max_episode_steps)
    atoms = abstract_atoms(tuple(a.lower() for a in flag_map.area_names), tuple(f.lower() for f in flag_map.flag_names))
    task, plan = pair_knowledge(pair, planner, timeout) if knowledge is None else knowledge
    cache = {} if cache is None else cache

    def tables(t: Task, pl: Plan) -> Shaping:
        return plan_shaping(t, pl, flag_map, potential=potential, gamma=learner.gamma, scale=scale,
                            max_return=max_return, zero_terminal=zero_terminal)

    shaping = tables(task, plan)
    rng = np.random.default_rng(rng) if not isinstance(rng, np.random.Generator) else rng
    epsilons = epsilon_array(int(episodes), learner.eps_start, learner.eps_end)
    state = EngineState.fresh(world, with_model=learner.kind == "dyna_q", q_init=learner.q_init)
    log = TransitionLog(ABSTRACT_PREDICATES)
    n_z = world.n_abstract
    trans = np.zeros((n_z, n_z), dtype=np.int64)
    z_steps = np.zeros(n_z, dtype=np.int64)
    ends = np.zeros(n_z, dtype=np.int64)
    parts: list[EngineResult] = []
    events: list[RevisionRecord] = []
    history: list[RevisionEvent] = []
    # KnowledgeReviser's rule: revise at a boundary only when evidence arrived since the last look
    # (or a new plan came, whose states may have used up their budget already); a boundary within
    # min_episodes of the last revision keeps the evidence waiting.
    pending = False
    start = 0
    # The final window starts at a call boundary (bit-identical: a call ends after any episode), so
    # its counts are the difference of the counts there and at the end.
    final_start = None if final_window is None else int(episodes) - final_window
    at_final: tuple[np.ndarray, np.ndarray] | None = None
    while start < episodes:
        if start == final_start:
            at_final = (trans.copy(), z_steps.copy())
        if revision is not None and pending and start > 0 and (chunk is None or start % chunk == 0):
            due = revision.due(history, start - 1)
            if due == "spent":
                pending = False
            elif due == "now":
                pending = False
                event = revise(task, log, plan, revision, history=history, episode=start - 1, planner=planner,
                               timeout=timeout, cache=cache, predicates=ABSTRACT_PREDICATES)
                if event is not None:
                    history.append(event)
                    applied = event.plan is not None
                    events.append(RevisionRecord(start, event, applied))
                    if applied:
                        task, plan = event.task, event.plan
                        shaping = tables(task, plan)
                        state.max_table[:] = 0.0  # Fig. 1's memory restarts with the new plan
                        pending = True
        n = int(episodes) - start
        stop = None
        if revision is not None and len(history) < revision.max_revisions:
            if chunk is not None:
                n = min(n, int(chunk) - start % int(chunk))
            else:
                stop = (revision.min_count, revision.attempts, revision.min_count if revision.goals else 0)
                if pending:  # the next boundary at which the waiting evidence may be used
                    n = min(n, max(1, revision.earliest(history) + 1 - start))
        if final_start is not None and start < final_start:
            n = min(n, final_start - start)
        before = (trans.copy(), z_steps.copy(), ends.copy()) if revision is not None else None
        res = run_engine(world, shaping, learner, epsilons[start:start + n], rng, state=state,
                         counts=(trans, z_steps, ends), stop_at=stop)
        state = res.state
        parts.append(res)
        end = start + len(res.steps)
        if before is not None:
            d_trans, d_steps = trans - before[0], z_steps - before[1]
            log_from_counts(d_trans, d_steps, atoms, end - 1, log)
            log_ends(res.end_z, res.env_return, res.truncated, atoms, start, log)
            m, k = revision.min_count, revision.attempts
            crossed = ((before[0] < m) & (trans >= m)).any() or ((before[1] < k) & (z_steps >= k)).any()
            if revision.goals:
                crossed = crossed or ((before[2] < m) & (ends >= m)).any()
            pending = pending or bool(crossed)
        start = end
    result = EngineResult(
        env_return=np.concatenate([r.env_return for r in parts]),
        shaped_return=np.concatenate([r.shaped_return for r in parts]),
        flags=np.concatenate([r.flags for r in parts]),
        steps=np.concatenate([r.steps for r in parts]),
        truncated=np.concatenate([r.truncated for r in parts]),
        state=state,
        transitions=trans,
        z_steps=z_steps,
        end_z=np.concatenate([r.end_z for r in parts]),
        end_counts=ends,
    )
    final_log = None
    if at_final is not None:
        final_log = log_from_counts(trans - at_final[0], z_steps - at_final[1], atoms, int(episodes) - 1)
    return RevisionRun(result, events, task, plan, log, final_log)


__all__ = [
    "DEFAULT_REVISION",
    "RevisionRecord",
    "RevisionRun",
    "log_ends",
    "log_from_counts",
    "pair_knowledge",
    "plan_shaping",
    "run_with_revision",
]
