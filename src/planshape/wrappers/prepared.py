"""Shaping prepared once: read, plan and build the potential in one place, wrap many envs.

:func:`prepare_shaping` does everything that reads PDDL or runs a planner and returns a
:class:`PreparedShaping`, a picklable object whose :meth:`~PreparedShaping.wrap` only wraps:
each env gets its own fresh copy of the potential (potentials have memory, e.g. Fig. 1's
``Max`` table, so two envs must never share one). Make it in the parent process and hand it
to vector-env workers (gymnasium's ``AsyncVectorEnv``, stable-baselines3's ``SubprocVecEnv``,
by fork or spawn): no worker parses or plans. :func:`~planshape.wrappers.shape_env` is
``prepare_shaping(...).wrap(env)``.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym

from planshape.abstraction import Abstraction, AbstractionFn, as_abstraction
from planshape.errors import ConfigurationError
from planshape.planning.backends import solve
from planshape.planning.plan import Plan, make_plan
from planshape.planning.readers import ProblemSpec, load_task
from planshape.planning.revision import Revision, replan
from planshape.planning.task import Task
from planshape.potentials.base import Potential, WeightedSum
from planshape.potentials.episode import DEFAULT_CACHE_SIZE, EpisodePotential, ProblemLike
from planshape.potentials.registry import build_potential, check_offset, get_potential_spec, with_offset
from planshape.potentials.registry import potential_options as options_of
from planshape.wrappers.revising import attach_revision, check_revision_request, has_potential_objects
from planshape.wrappers.shape_reward import ShapeReward, check_gamma

#: What ``problem`` may be: a file, PDDL text, a spec, or a function of the episode's start.
ProblemArg = str | Path | ProblemSpec | Mapping[str, Any] | Callable[[Any, Mapping[str, Any]], ProblemLike] | None


class PreparedShaping:
    """Everything :class:`ShapeReward` needs, made once; :meth:`wrap` gives each env its own potential.

    Picklable when the abstraction's function (and a problem function) are module-level
    functions, so it can be sent to vector-env workers; :meth:`wrap` neither reads PDDL nor
    plans (for a potential that follows the episode, problems not planned ahead are planned
    where they are first met, see :class:`~planshape.potentials.EpisodePotential`).

    Args:
        potential: the potential every wrapped env gets a fresh copy of.
        abstraction: maps ``(observation, info)`` to atoms.
        gamma: the learner's discount, in (0, 1].
        task: the task atoms are checked against (``None`` for a potential that follows the
            episode: it checks them against each episode's task itself).
        plan: the plan the potential was built from (``None`` when there is none).
        zero_terminal: Φ = 0 at terminal states (see :class:`ShapeReward`).
        ignore_unknown_atoms: drop atoms the task does not know instead of raising.
        plans_made: planner runs made while preparing (for inspection).
        planner: the planner backend knowledge revision replans with (:func:`prepare_shaping`'s).
        timeout: its time-out in seconds.

    Attributes:
        potential: the potential each env gets a copy of (never stepped itself).
        abstraction, gamma, task, plan, zero_terminal, ignore_unknown_atoms, plans_made, planner, timeout:
            as given.
        wrapped: how many envs this object (this copy of it, in a worker) has wrapped.
    """

    def __init__(
        self,
        potential: Potential,
        *,
        abstraction: Abstraction | AbstractionFn,
        gamma: float,
        task: Task | None = None,
        plan: Plan | None = None,
        zero_terminal: bool = True,
        ignore_unknown_atoms: bool = False,
        plans_made: int = 0,
        planner: str = "fast-downward-opt",
        timeout: float | None = 60.0,
    ) -> None:
        if not isinstance(potential, Potential):
            raise ConfigurationError(f"potential must be a planshape Potential, got {potential!r}")
        # The wrapper's own rule, so that prepare_shaping accepts exactly the gammas ShapeReward does.
        self.gamma = check_gamma(gamma)
        self.potential = potential
        self.abstraction = as_abstraction(abstraction)
        self.task = task
        self.plan = plan
        self.zero_terminal = bool(zero_terminal)
        self.ignore_unknown_atoms = bool(ignore_unknown_atoms)
        self.plans_made = int(plans_made)
        self.planner = planner
        self.timeout = timeout
        self.wrapped = 0
        # The plan revision starts from when the potential was built without one (e.g. "goal-count"):
        # planned at the first wrap(revise=...) and kept, so that the other envs do not plan it again.
        self._revision_plan: Plan | None = None
        #: how the potential was built (a :class:`PotentialRecipe`), for rebuilding it for a revised task;
        #: ``None`` when it was not built by :func:`prepare_shaping` from a fixed task.
        self.recipe: PotentialRecipe | None = None

    @property
    def follows_episode(self) -> bool:
        """Whether the potential chooses its problem per episode (an :class:`EpisodePotential`)."""
        return isinstance(self.potential, EpisodePotential)

    def new_potential(self) -> Potential:
        """A fresh copy of the potential, with its own memory (plans and tasks are shared).

        A potential that follows the episode starts its episode counters (hits, misses,
        plans made) at 0, so they count that env's episodes only.
        """
        pot = copy.deepcopy(self.potential)
        if isinstance(pot, EpisodePotential):
            pot.hits = pot.misses = pot.plans_made = 0
        return pot

    def wrap(self, env: gym.Env, *, revise: bool | Revision | None = None, switch: str = "episode",
             revision_log: str | Path | None = None) -> ShapeReward:
        """Shape ``env`` with its own copy of the potential; nothing is read or planned.

        With ``revise`` (knowledge revision while learning, docs/knowledge-revision.md) the env also
        gets its own :class:`~planshape.wrappers.revising.KnowledgeReviser`, replanning with the
        ``planner`` and ``timeout`` :func:`prepare_shaping` was given. Each env revises from its own
        experience only: the transitions one env sees never reach another env's reviser (evidence is
        not pooled across envs), so envs of a vector env may revise at different episodes, or not at
        all, and each may end with a different task and plan. A revision replans, in the process the
        env steps in (a vector-env worker).

        Args:
            env: a gymnasium env.
            revise: ``None`` (off, the default), ``True`` (``Revision()``'s defaults) or a
                :class:`~planshape.planning.revision.Revision`, as :func:`planshape.shape_env` takes it.
            switch: with ``revise``, ``"episode"`` or ``"step"`` (see :func:`planshape.shape_env`).
            revision_log: with ``revise``, the file this env's events are written to (JSON lines). The
                path is this call's: give each env its own (e.g. ``f"revisions-{i}.jsonl"``), since envs
                given one path would overwrite each other's log.

        Raises:
            ConfigurationError: ``env`` is not a gymnasium env; a bad ``revise``, ``switch`` or
                ``revision_log``; or ``revise`` for shaping that cannot be revised (a problem function,
                or a Potential object as the potential). Checked before the env is wrapped.
            PlanningError: with ``revise``, a potential built without a plan (e.g. ``"goal-count"``)
                needs one to revise from; the first such ``wrap`` plans it (once per process, see
                :meth:`revision_plan`), and that run failed.
        """
        params = self._check_revision(revise, switch, revision_log)
        wrapper = self._wrap(env, self.new_potential())
        if params is not None:
            source = _RevisionSource(self.task, self.recipe, self.revision_plan())
            attach_revision(wrapper, source, params, switch=switch, revision_log=revision_log,
                            planner=self.planner, timeout=self.timeout)
        return wrapper

    def revision_plan(self) -> Plan:
        """The plan knowledge revision starts from: :attr:`plan`, or one planned now (once) when there is none.

        A potential that needs no plan (``"goal-count"``) is built without one; revision needs one, so the
        first ``wrap(revise=...)`` plans the task with :attr:`planner` and keeps the plan. Call this before
        sending the object to vector-env workers so that no worker plans it.

        Raises:
            ConfigurationError: the object has no fixed task to plan (a potential that follows the episode).
            PlanningError: the planner failed.
        """
        if self.plan is not None:
            return self.plan
        if self.task is None:
            raise ConfigurationError("revision needs one fixed task; this shaping follows the episode's problem")
        if self._revision_plan is None:
            self._revision_plan = replan(self.task, self.planner, self.timeout)
        return self._revision_plan

    def _check_revision(self, revise: Any, switch: Any, revision_log: Any) -> Revision | None:
        # shape_env's own check, given what this object was prepared from, so that wrap() refuses
        # exactly what shape_env(..., revise=...) refuses.
        problem = self.potential.problem_fn if isinstance(self.potential, EpisodePotential) else None
        # Without a recipe (an object made by hand, not by prepare_shaping) the potential cannot be rebuilt:
        # it is refused as the Potential object it is.
        potential = self.recipe.potential if self.recipe is not None else self.potential
        return check_revision_request(revise, switch, revision_log, problem, potential)

    def _wrap(self, env: gym.Env, potential: Potential) -> ShapeReward:
        # shape_env hands its one-shot object's own potential here (so a Potential object
        # given to shape_env is env.potential); every other caller goes through wrap().
        if not isinstance(env, gym.Env):
            raise ConfigurationError(f"env must be a gymnasium.Env, got {type(env).__name__}")
        self.wrapped += 1
        return ShapeReward(env, potential, **self.wrapper_kwargs())

    def wrapper_kwargs(self) -> dict[str, Any]:
        """The arguments of :class:`ShapeReward` besides the env and the potential."""
        episode = self.follows_episode
        return {
            "gamma": self.gamma,
            "abstraction": self.abstraction,
            "task": None if episode else self.task,
            "plan": None if episode else self.plan,
            "zero_terminal": self.zero_terminal,
            "ignore_unknown_atoms": self.ignore_unknown_atoms,
            # The episode potential checks the atoms against each episode's own task.
            "check_atoms": not episode,
        }

    __call__ = wrap  # so it can be passed where a wrapper is expected, e.g. gym.make_vec(wrappers=[prepared])

    def __repr__(self) -> str:
        return f"PreparedShaping({self.potential!r}, gamma={self.gamma:g}, plans_made={self.plans_made})"


def prepare_shaping(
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
) -> PreparedShaping:
    """Read the knowledge, plan, build the potential: the part of shaping done once.

    The knowledge comes in one of these forms:

    * ``domain`` and ``problem``, each a file or PDDL text (see :func:`planshape.load_task`),
      ``problem`` also a :class:`~planshape.planning.readers.ProblemSpec`;
    * ``domain`` a loaded :class:`~planshape.planning.task.Task` and no ``problem``;
    * ``domain`` a file or text and ``problem`` a *function* ``problem(observation, info)``
      of the episode's first observation, returning that episode's problem (a file, text,
      ``ProblemSpec`` or dict): the potential is then an
      :class:`~planshape.potentials.EpisodePotential`, which plans each distinct problem once.

    A plan can be given instead of planning: ``plan=`` a :class:`~planshape.planning.plan.Plan`
    (replayed on the task here, so a plan of another task is an error) or ``plan_file=``.

    Args:
        domain: the domain (file or text), or a Task.
        problem: the problem (file, text, spec), a problem function, or ``None`` with a Task.
        abstraction: maps ``(observation, info)`` to the true atoms of the abstract state.
        gamma: the learner's discount (required: shaping keeps optimal policies only for it).
        potential: a registered name, a Potential object (fixed problems only), or a weighted
            combination (``{"plan": 1.0, "goal-count": 0.5}``).
        planner: the planner backend for plan potentials.
        plan: a plan of the task, used instead of planning.
        plan_file: an IPC plan file, used instead of planning.
        scale: ω, a number or ``"auto"`` (needs ``max_return``).
        max_return: the task's maximum return, for ``scale="auto"``.
        timeout: planner time-out in seconds.
        reader: the PDDL reader, ``"up"`` or ``"tarski"``.
        zero_terminal: Φ = 0 at terminal states (see :class:`ShapeReward`).
        ignore_unknown_atoms: drop atoms the task does not know instead of raising.
        cache_size: with a problem function, how many distinct problems to keep.
        precompute: with a problem function, problems to plan now (in this process).
        **potential_options: passed to the potential (see :func:`planshape.shape_env`).

    Returns:
        The :class:`PreparedShaping`; ``.wrap(env)`` shapes an env.

    Raises:
        ConfigurationError: a bad or contradictory argument (shown with its value).
        PDDLError: bad PDDL (with file, line and column; ``<problem text>`` for text).
        PlanningError: the planner failed (see :func:`planshape.solve`).
    """
    check_gamma(gamma)
    abstraction = as_abstraction(abstraction)
    # The level c moves the whole potential once: a weight or a combination must not multiply it.
    offset = check_offset(potential_options.pop("offset", 0.0))
    if plan is not None and plan_file is not None:
        raise ConfigurationError("pass plan= or plan_file=, not both")
    if plan is not None and not isinstance(plan, Plan):
        raise ConfigurationError(f"plan must be a planshape Plan (from planshape.solve), got {plan!r:.80}")
    if problem is not None and callable(problem) and not isinstance(problem, Mapping):
        return _prepare_episode(domain, problem, abstraction=abstraction, gamma=gamma, potential=potential,
                                planner=planner, plan=plan, plan_file=plan_file, scale=scale, max_return=max_return,
                                timeout=timeout, reader=reader, zero_terminal=zero_terminal,
                                ignore_unknown_atoms=ignore_unknown_atoms, cache_size=cache_size,
                                precompute=precompute, options=dict(potential_options, offset=offset))
    if precompute is not None:
        raise ConfigurationError("precompute= is for a problem function (problems that follow the episode); "
                                 f"problem here is {type(problem).__name__}")
    task = load_task(domain, problem, reader=reader)
    predicates = abstraction.predicates if abstraction.predicates is not None else task.fluent_predicates
    plans: list[Plan] = []
    made = 0

    def get_plan() -> Plan:
        nonlocal made
        if not plans:
            if plan is not None:
                # Replayed here: a plan made for another task fails now, with the step that breaks.
                plans.append(make_plan(task, plan.actions, backend=plan.backend, status=plan.status,
                                       wall_time=plan.wall_time))
            elif plan_file is not None:
                plans.append(solve(task, "file", plan_file=plan_file))
            else:
                plans.append(solve(task, planner, timeout=timeout))
                made += 1
        return plans[0]

    _check_combination(_names_in(potential), potential_options)
    recipe = PotentialRecipe(potential, dict(potential_options), scale, max_return, predicates, offset)
    pot = recipe.build(task, get_plan)
    if plan is not None or plan_file is not None:
        get_plan()  # a given plan is checked against the task (and kept for inspection) even when Φ needs none
    prepared = PreparedShaping(pot, abstraction=abstraction, gamma=gamma, task=task,
                               plan=plans[0] if plans else None, zero_terminal=zero_terminal,
                               ignore_unknown_atoms=ignore_unknown_atoms, plans_made=made, planner=planner,
                               timeout=timeout)
    prepared.recipe = recipe
    return prepared


@dataclass(eq=False)
class _RevisionSource:
    """What :func:`~planshape.wrappers.revising.attach_revision` reads of a prepared shaping.

    The task, the recipe and the plan revision starts from (:meth:`PreparedShaping.revision_plan`,
    which may differ from the ``plan`` the env is shaped with: ``None`` for a potential that needs none).
    """

    task: Task | None
    recipe: PotentialRecipe | None
    plan: Plan


@dataclass(eq=False)
class PotentialRecipe:
    """How :func:`prepare_shaping` built a potential from a task and its plan, kept to build it again.

    Knowledge revision (``shape_env(..., revise=...)``) rebuilds the potential for a revised task
    and its new plan with the same potential name (or combination), options, scale and offset.

    Attributes:
        potential: the potential's name, a weighted combination of names, or a Potential object
            (which cannot be rebuilt: :meth:`build` returns it as it is).
        options: the potential's options (without ``offset``).
        scale: as :func:`prepare_shaping` takes it.
        max_return: as :func:`prepare_shaping` takes it.
        predicates: the observed predicates the potential reads.
        offset: the level c added to the whole potential.
    """

    potential: Any
    options: dict[str, Any]
    scale: float | str
    max_return: float | None
    predicates: Iterable[str] | None
    offset: float

    @property
    def rebuildable(self) -> bool:
        """Whether the potential is made from names (a Potential object given as such cannot be rebuilt)."""
        names = _names_in(self.potential)
        return bool(names) and not isinstance(self.potential, Potential) and not has_potential_objects(self.potential)

    def build(self, task: Task, plan: Plan | Callable[[], Plan] | None) -> Potential:
        """The potential for ``task`` and ``plan`` (a Plan, or a function giving one when it is needed)."""
        names = _names_in(self.potential)

        def build_one(name: str) -> Potential:
            spec = get_potential_spec(name)
            the_plan = (plan() if callable(plan) else plan) if spec.needs_plan else None
            options = self.options
            if len(names) > 1:
                options = {k: v for k, v in options.items() if k in spec.options}
            return build_potential(name, task, the_plan, scale=self.scale, max_return=self.max_return,
                                   predicates=self.predicates, **options)

        return with_offset(potential_from_spec(self.potential, build_one), self.offset)


def _prepare_episode(
    domain: Any, problem_fn: Callable, *, abstraction: Abstraction, gamma: float, potential: Any, planner: str,
    plan: Any, plan_file: Any, scale: Any, max_return: Any, timeout: Any, reader: str, zero_terminal: bool,
    ignore_unknown_atoms: bool, cache_size: int, precompute: Iterable[ProblemLike] | None, options: dict,
) -> PreparedShaping:
    if isinstance(domain, Task):
        raise ConfigurationError(
            f"with a problem function, domain must be the PDDL domain (a file or its text) that each episode's "
            f"problem is read with, not a loaded Task ({domain!r})"
        )
    if plan is not None or plan_file is not None:
        raise ConfigurationError("plan=/plan_file= give one plan; with a problem function each episode is planned "
                                 "(drop plan=/plan_file=, or pass a fixed problem)")
    if isinstance(potential, Potential):
        raise ConfigurationError(
            f"with a problem function the potential is built per problem, so it must be a name or "
            f"{{name: weight}}, not a Potential object ({potential!r})"
        )
    if isinstance(potential, list | tuple):
        potential = {name: w for w, name in potential} if all(
            isinstance(p, tuple | list) and len(p) == 2 for p in potential) else potential
    pot = EpisodePotential(problem_fn, domain, potential=potential, planner=planner, timeout=timeout, reader=reader,
                           scale=scale, max_return=max_return, predicates=abstraction.predicates,
                           cache_size=cache_size, ignore_unknown_atoms=ignore_unknown_atoms, **options)
    if precompute is not None:
        pot.precompute(precompute)
    return PreparedShaping(pot, abstraction=abstraction, gamma=gamma, zero_terminal=zero_terminal,
                           ignore_unknown_atoms=ignore_unknown_atoms, plans_made=pot.plans_made, planner=planner,
                           timeout=timeout)


def _check_combination(names: set[str], options: Mapping[str, Any]) -> None:
    if len(names) > 1:
        # One set of options for a combination: each potential gets those it takes, and an option
        # none of them takes is an error (a misspelt option must never be dropped silently).
        taken = set().union(*(options_of(n) for n in names))
        unused = sorted(set(options) - taken)
        if unused:
            raise ConfigurationError(
                f"no potential of the combination ({', '.join(sorted(names))}) takes option(s) "
                f"{', '.join(map(repr, unused))}; their options are: {', '.join(sorted(taken)) or 'none'}"
            )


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


__all__ = ["PotentialRecipe", "PreparedShaping", "prepare_shaping", "potential_from_spec"]
