"""A potential that follows the episode: one problem, one plan and one potential per start case.

Environments such as gymnasium's Taxi-v4 draw a new start case at every reset (passenger,
destination, taxi cell). One problem file describes one of them; shaping every episode with
its plan pulls the agent towards the wrong places. :class:`EpisodePotential` asks a *problem
function* for the episode's problem at every reset (the hook
:meth:`Potential.begin_episode <planshape.potentials.Potential.begin_episode>`, which
:class:`~planshape.wrappers.ShapeReward` calls before ``reset()`` and Φ(z0)), plans it once,
and keeps the plan and its potential in a bounded cache, so each distinct start case is
planned once and keeps its own Fig. 1 memory.

The problem function takes the episode's first ``(observation, info)`` and returns the
problem as PDDL text, a path of a problem file, a
:class:`~planshape.planning.readers.ProblemSpec` (objects, initial atoms, goal) or a dict with
the fields of one.
"""

from __future__ import annotations

import copy
import dataclasses
import warnings
from collections import OrderedDict
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from planshape.atoms import parse_atom, restrict
from planshape.errors import AbstractionError, ConfigurationError
from planshape.planning.backends import get_backend, solve
from planshape.planning.names import closest
from planshape.planning.plan import Plan
from planshape.planning.readers import READERS, ProblemSpec, is_pddl_text, load_task
from planshape.planning.task import Task
from planshape.potentials.base import Potential, WeightedSum
from planshape.potentials.plan import OFF_PLAN
from planshape.potentials.registry import _check_options, build_potential, check_offset, get_potential_spec, with_offset

#: How many distinct problems an :class:`EpisodePotential` keeps by default (the least recently
#: used is dropped beyond it, with its plan and Fig. 1 memory). Taxi-v4 has 300 start cases.
DEFAULT_CACHE_SIZE = 512

#: What a problem function may return.
ProblemLike = str | Path | ProblemSpec | Mapping[str, Any]
ProblemFn = Callable[[Any, Mapping[str, Any]], ProblemLike]


@dataclass
class EpisodeEntry:
    """What an :class:`EpisodePotential` keeps for one distinct problem.

    Attributes:
        task: the ground task of the problem.
        plan: its plan (``None`` for potentials that need none).
        potential: its potential, with its own memory (Fig. 1's ``Max``) across the episodes
            that share the problem.
    """

    task: Task
    plan: Plan | None
    potential: Potential


class PlanStore:
    """The tasks and plans of distinct problems, shared by the copies of an :class:`EpisodePotential`.

    Copies made with ``copy.deepcopy`` (one per env of a vector env in one process) share one
    store, so a problem met by any of them is planned once; a pickled copy (a worker's) takes
    a snapshot. Least recently used problems are dropped beyond ``size``.

    Attributes:
        size: the most problems kept.
        plans_made: planner runs made into this store.
        problems_read: tasks read from PDDL into this store.
        evictions: problems dropped because the store was full.
    """

    def __init__(self, size: int) -> None:
        self.size = size
        self.plans_made = 0
        self.problems_read = 0
        self.evictions = 0
        self._items: OrderedDict[tuple, tuple[Task, Plan | None]] = OrderedDict()

    def __len__(self) -> int:
        return len(self._items)

    def __contains__(self, key: tuple) -> bool:
        return key in self._items

    def get(self, key: tuple) -> tuple[Task, Plan | None] | None:
        """The task and plan of a problem key, or ``None`` (a hit makes it the most recent)."""
        item = self._items.get(key)
        if item is not None:
            self._items.move_to_end(key)
        return item

    def put(self, key: tuple, task: Task, plan: Plan | None) -> None:
        """Keep a problem's task and plan, dropping the least recently used beyond ``size``."""
        self._items[key] = (task, plan)
        self._items.move_to_end(key)
        while len(self._items) > self.size:
            self._items.popitem(last=False)
            self.evictions += 1

    def stripped(self, memo: dict[int, Task]) -> PlanStore:
        """A copy whose tasks hold no unified-planning problem (for pickling; ``memo`` shares the copies)."""
        new = PlanStore(self.size)
        new.plans_made, new.problems_read, new.evictions = self.plans_made, self.problems_read, self.evictions
        for key, (task, plan) in self._items.items():
            new._items[key] = (_strip(task, memo), plan)
        return new

    def __deepcopy__(self, memo: dict) -> PlanStore:
        return self  # shared on purpose: copies of a potential plan each problem once


def _strip(task: Task, memo: dict[int, Task]) -> Task:
    if task.up_problem is None:
        return task
    if id(task) not in memo:
        memo[id(task)] = dataclasses.replace(task, up_problem=None)
    return memo[id(task)]


def _problem_key(problem: Any) -> tuple:
    """A hashable key of a problem, equal for equal problems (spec fields, text, or resolved path)."""
    if isinstance(problem, Mapping):
        problem = ProblemSpec.from_dict(problem)
    if isinstance(problem, ProblemSpec):
        return ("spec", problem)
    if isinstance(problem, str) and is_pddl_text(problem):
        return ("text", problem)
    if isinstance(problem, str | Path):
        from planshape.resources import resolve

        return ("path", str(Path(resolve(problem)).resolve()))
    raise ConfigurationError(
        "the problem function must return PDDL text, a problem file path, a ProblemSpec or a dict with "
        f"objects/init/goal; it returned {type(problem).__name__} {problem!r:.80}"
    )


def _as_problem(key: tuple) -> Any:
    kind, value = key
    return value


class EpisodePotential(Potential):
    """Φ from the plan of the episode's own problem, chosen at every reset.

    At :meth:`begin_episode` the problem function gives the episode's problem; a problem this
    potential has seen before is a cache *hit* (its plan and potential are reused, Fig. 1's
    memory included), a new one a *miss*: its task and plan come from the :class:`PlanStore`,
    or are read and planned now (once; only when the potential needs a plan), and its potential
    is built with the registry (:func:`~planshape.potentials.build_potential`). Both caches keep
    ``cache_size`` problems and drop the least recently used beyond that (a dropped problem
    loses its memory and is planned again if it comes back).

    Problems can be planned ahead with :meth:`precompute` (e.g. in the parent before
    vector-env workers start); with ``allow_planning=False`` a problem that was not planned
    ahead is an error instead of a planner run. The object pickles (its problem function must
    be a module-level function). ``copy.deepcopy`` copies the potentials (their memory) and
    shares the tasks, the plans and the store, so copies in one process plan each problem once.

    Atoms: the abstract states are checked against the episode's task (predicate, arity and
    objects), since a misspelt atom would silently leave the plan. There is no single task
    for :class:`~planshape.wrappers.ShapeReward` to check them against, so wrap with
    ``check_atoms=False`` (``shape_env`` and ``prepare_shaping`` do).

    Args:
        problem_fn: ``problem_fn(observation, info)`` returning the episode's problem.
        domain: the PDDL domain (a file or its text).
        potential: a registered name (``"plan"``, ``"goal-count"``, ...) or a weighted
            combination of names (``{"plan": 1.0, "goal-count": 0.5}``).
        planner: the planner backend (see :func:`planshape.planners`).
        timeout: planner time-out per problem, in seconds.
        reader: the PDDL reader, ``"up"`` or ``"tarski"``.
        scale: ω, a number or ``"auto"`` (needs ``max_return``; then ω is per problem).
        max_return: the task's maximum return, for ``scale="auto"``.
        predicates: the predicates the abstraction reports (``None``: each task's fluent predicates).
        cache_size: how many distinct problems to keep (default :data:`DEFAULT_CACHE_SIZE`).
        allow_planning: ``False`` refuses a problem that is not in the cache (nothing is read
            or planned after :meth:`precompute`).
        ignore_unknown_atoms: drop atoms the episode's task does not know (one warning)
            instead of raising.
        **options: the potential's own options (e.g. ``count_predicates``); a combination gives
            each potential those it takes.

    Attributes:
        hits: episodes whose problem this potential had met before.
        misses: episodes whose problem it had not (planned now, or taken from the store).
        plans_made: planner runs this potential made (misses new to the store, and
            :meth:`precompute`); 0 for potentials that need no plan.
        store: the :class:`PlanStore` of tasks and plans, shared with deep copies.
        current: the :class:`EpisodeEntry` of the current episode (``None`` before the first).

    Raises:
        ConfigurationError: a bad argument (shown with its value), an unknown potential or option.
        UnknownPlannerError: no planner of that name.
    """

    is_static = False
    follows_plan = True
    name = "episode"

    def __init__(
        self,
        problem_fn: ProblemFn,
        domain: str | Path,
        *,
        potential: str | Mapping[str, float] = "plan",
        planner: str = "fast-downward-opt",
        timeout: float | None = 60.0,
        reader: str = "up",
        scale: float | str = 1.0,
        max_return: float | None = None,
        predicates: Iterable[str] | None = None,
        cache_size: int = DEFAULT_CACHE_SIZE,
        allow_planning: bool = True,
        ignore_unknown_atoms: bool = False,
        **options: Any,
    ) -> None:
        if not callable(problem_fn):
            raise ConfigurationError(
                f"problem_fn must be a function (observation, info) -> problem, got {problem_fn!r}"
            )
        if isinstance(domain, Task) or not isinstance(domain, str | Path):
            raise ConfigurationError(
                "domain must be a PDDL domain file or its text (each episode's problem is read with it), "
                f"got {domain!r:.80}"
            )
        if reader not in READERS:
            raise ConfigurationError(f"reader must be one of {READERS}, got {reader!r}")
        if isinstance(cache_size, bool) or not isinstance(cache_size, int) or cache_size < 1:
            raise ConfigurationError(f"cache_size must be a positive integer, got {cache_size!r}")
        if timeout is not None and (isinstance(timeout, bool) or not isinstance(timeout, int | float) or timeout <= 0):
            raise ConfigurationError(f"timeout must be a positive number of seconds or None, got {timeout!r}")
        if scale != "auto" and (isinstance(scale, bool) or not isinstance(scale, int | float)):
            raise ConfigurationError(f"scale must be a number or 'auto', got {scale!r}")
        if scale == "auto" and max_return is None:
            raise ConfigurationError("scale='auto' needs max_return= (the task's maximum return)")
        self.weights = _weights(potential)
        # The level c moves each episode's whole potential once (not once per term or times a weight).
        self.offset = check_offset(options.pop("offset", 0.0))
        specs = [get_potential_spec(n) for n in self.weights]
        if len(specs) == 1:
            _check_options(specs[0], options)
        else:
            taken = set().union(*(s.options for s in specs))
            unused = sorted(set(options) - taken)
            if unused:
                raise ConfigurationError(
                    f"no potential of the combination ({', '.join(sorted(self.weights))}) takes option(s) "
                    f"{', '.join(map(repr, unused))}; their options are: {', '.join(sorted(taken)) or 'none'}"
                )
        self.needs_plan = any(s.needs_plan for s in specs)
        if self.needs_plan:
            get_backend(planner)  # an unknown planner fails now, not at the first reset
        self.problem_fn = problem_fn
        self.domain = domain if isinstance(domain, str) and is_pddl_text(domain) else str(domain)
        self.planner = planner
        self.timeout = timeout
        self.reader = reader
        self.scale = scale
        self.max_return = max_return
        self.predicates = None if predicates is None else frozenset(p.lower() for p in predicates)
        self.options = dict(options)
        self.cache_size = cache_size
        self.allow_planning = bool(allow_planning)
        self.ignore_unknown_atoms = bool(ignore_unknown_atoms)
        self.hits = 0
        self.misses = 0
        self.plans_made = 0
        self.current: EpisodeEntry | None = None
        self.store = PlanStore(cache_size)
        self._entries: OrderedDict[tuple, EpisodeEntry] = OrderedDict()
        self._checked: dict[frozenset[str], frozenset[str]] = {}
        self._warned = False

    # ------------------------------------------------------------------ the cache

    def _plan(self, key: tuple) -> tuple[Task, Plan | None]:
        """The task and plan of a problem: from the store, or read and planned now (and stored)."""
        item = self.store.get(key)
        if item is not None:
            return item
        if not self.allow_planning:
            raise ConfigurationError(
                f"the episode's problem ({_describe(key)}) was not planned ahead and allow_planning=False; "
                "add it to precompute(...) (or prepare_shaping(precompute=...)), or allow planning"
            )
        task = load_task(self.domain, _as_problem(key), reader=self.reader)
        self.store.problems_read += 1
        plan = None
        if self.needs_plan:
            plan = solve(task, self.planner, timeout=self.timeout)
            self.store.plans_made += 1
            self.plans_made += 1
        self.store.put(key, task, plan)
        return task, plan

    def _build(self, task: Task, plan: Plan | None) -> Potential:
        preds = self.predicates if self.predicates is not None else task.fluent_predicates
        terms = []
        for name, weight in self.weights.items():
            spec = get_potential_spec(name)
            options = self.options if len(self.weights) == 1 else {
                k: v for k, v in self.options.items() if k in spec.options}
            terms.append((weight, build_potential(name, task, plan if spec.needs_plan else None, scale=self.scale,
                                                  max_return=self.max_return, predicates=preds, **options)))
        pot = terms[0][1] if len(terms) == 1 and terms[0][0] == 1.0 else WeightedSum(terms)
        return with_offset(pot, self.offset)

    def _entry(self, problem: Any) -> EpisodeEntry:
        key = _problem_key(problem)
        entry = self._entries.get(key)
        if entry is not None:
            self.hits += 1
            self._entries.move_to_end(key)
            return entry
        self.misses += 1
        task, plan = self._plan(key)
        entry = EpisodeEntry(task=task, plan=plan, potential=self._build(task, plan))
        self._entries[key] = entry
        while len(self._entries) > self.cache_size:
            self._entries.popitem(last=False)
        return entry

    def precompute(self, problems: Iterable[ProblemLike]) -> int:
        """Read and plan problems ahead (e.g. in the parent, before vector-env workers start).

        Problems already planned are skipped. The episode counters (hits, misses) are left
        alone; ``plans_made`` counts the planner runs.

        Returns:
            The number of problems newly planned.

        Raises:
            ConfigurationError: more distinct problems than ``cache_size`` (the first would be
                dropped again); raise ``cache_size``.
        """
        keys = list(dict.fromkeys(_problem_key(p) for p in problems))
        new = [k for k in keys if k not in self.store]
        if len(self.store) + len(new) > self.cache_size:
            raise ConfigurationError(
                f"precompute: {len(self.store) + len(new)} distinct problems would be cached but cache_size is "
                f"{self.cache_size}; pass a larger cache_size"
            )
        allow, self.allow_planning = self.allow_planning, True
        try:
            for key in new:
                self._plan(key)
        finally:
            self.allow_planning = allow
        return len(new)

    @property
    def cached_problems(self) -> int:
        """How many distinct problems are planned (in the store this potential shares with its copies)."""
        return len(self.store)

    def counters(self) -> dict[str, int]:
        """The episode counters of this potential, and those of the store it shares."""
        return {"hits": self.hits, "misses": self.misses, "plans_made": self.plans_made,
                "store_plans_made": self.store.plans_made, "store_problems_read": self.store.problems_read,
                "store_evictions": self.store.evictions, "cached": len(self.store)}

    # ------------------------------------------------------------------ the Potential interface

    def begin_episode(self, observation: Any, info: Mapping[str, Any]) -> None:
        """Choose the episode's problem, plan and potential (from the cache, or planned now)."""
        self.current = self._entry(self.problem_fn(observation, info))
        self._checked = {}
        self.current.potential.begin_episode(observation, info)

    def _require_current(self) -> EpisodeEntry:
        if self.current is None:
            raise ConfigurationError(
                "EpisodePotential has no episode yet: call begin_episode(observation, info) first "
                "(ShapeReward does it at every reset)"
            )
        return self.current

    def reset(self) -> None:
        """Start the episode in the current problem's potential (Fig. 1's ``last`` = 0)."""
        self._require_current().potential.reset()

    def reset_memory(self) -> None:
        """Forget the memory of every cached problem's potential (the plans are kept)."""
        for entry in self._entries.values():
            entry.potential.reset_memory()

    def start_state(self) -> frozenset[str] | None:
        """The first state of the current episode's plan, on the potential's predicates (``None`` before one)."""
        if self.current is None:
            return None
        start = self.current.potential.start_state()
        if start is None and self.current.plan is not None:
            start = restrict(self.current.plan.states[0], self._predicates_of(self.current))
        return start

    def _predicates_of(self, entry: EpisodeEntry) -> frozenset[str]:
        return self.predicates if self.predicates is not None else entry.task.fluent_predicates

    def __call__(self, z: frozenset[str]) -> float:
        """Φ of ``z`` under the current episode's potential (atoms checked against its task)."""
        entry = self._require_current()
        checked = self._checked.get(z)
        if checked is None:
            checked = self._check(entry, z)
            self._checked[z] = checked
        return entry.potential(checked)

    def _check(self, entry: EpisodeEntry, z: frozenset[str]) -> frozenset[str]:
        task = entry.task
        bad = []
        for atom in z:
            pred, args = parse_atom(atom)
            if self.predicates is not None and pred not in self.predicates:
                bad.append((atom, f"predicate {pred!r} is not one the abstraction declared"))
            elif pred not in task.predicates:
                bad.append((atom, f"no predicate {pred!r} ({closest(pred, task.predicates)})"))
            elif len(args) != task.predicates[pred]:
                bad.append((atom, f"{pred!r} takes {task.predicates[pred]} argument(s), got {len(args)}"))
            else:
                missing = [a for a in args if a not in task.objects]
                if missing:
                    bad.append((atom, f"no object {missing[0]!r} ({closest(missing[0], task.objects)})"))
        if not bad:
            return z
        atom, why = sorted(bad)[0]
        if not self.ignore_unknown_atoms:
            raise AbstractionError(
                f"the abstraction reported {atom!r}, which the episode's task {task.name} does not know: {why}. "
                "Fix the abstraction or the problem function, or pass ignore_unknown_atoms=True to drop such atoms"
            )
        if not self._warned:
            self._warned = True
            warnings.warn(f"ignoring atoms the episode's task does not know, e.g. {atom!r} ({why}); "
                          "this warning is shown once", stacklevel=3)
        return z - {a for a, _ in bad}

    def info(self) -> dict:
        """The current potential's facts (``plan_step``) and the cache's counters, prefixed ``episode_``."""
        facts = self.current.potential.info() if self.current is not None else {"plan_step": OFF_PLAN}
        facts.update({
            "episode_problem": self.current.task.name if self.current is not None else None,
            "episode_cache_hits": self.hits,
            "episode_cache_misses": self.misses,
            "episode_plans_made": self.plans_made,
        })
        return facts

    # ------------------------------------------------------------------ copies and pickles

    def __deepcopy__(self, memo: dict) -> EpisodePotential:
        # The potentials have memory and are copied; tasks and plans never change and are
        # shared, and so is the store (a problem met by any copy is planned once).
        new = object.__new__(type(self))
        memo[id(self)] = new
        for entry in self._entries.values():
            memo[id(entry.task)] = entry.task
            if entry.plan is not None:
                memo[id(entry.plan)] = entry.plan
        if self.current is not None:
            memo[id(self.current.task)] = self.current.task
            if self.current.plan is not None:
                memo[id(self.current.plan)] = self.current.plan
        new.__dict__.update(copy.deepcopy(self.__dict__, memo))
        return new

    def __getstate__(self) -> dict:
        # Pickled for vector-env workers: the tasks travel without their unified-planning
        # problem (the planners' input, rebuilt from the files if a worker ever plans one).
        memo: dict[int, Task] = {}
        state = dict(self.__dict__)
        state["store"] = self.store.stripped(memo)
        entries = OrderedDict((k, EpisodeEntry(_strip(e.task, memo), e.plan, e.potential))
                              for k, e in self._entries.items())
        state["_entries"] = entries
        if self.current is not None:
            same = [k for k, e in self._entries.items() if e is self.current]
            state["current"] = entries[same[0]] if same else EpisodeEntry(
                _strip(self.current.task, memo), self.current.plan, self.current.potential)
        return state

    def __repr__(self) -> str:
        names = "+".join(self.weights)
        return (f"EpisodePotential({names}, planner={self.planner}, {len(self.store)} problems planned, "
                f"hits={self.hits}, misses={self.misses})")


def _weights(potential: Any) -> dict[str, float]:
    """``{name: weight}`` of a potential given by name or as a combination of names."""
    if isinstance(potential, str):
        return {potential: 1.0}
    if isinstance(potential, Mapping) and potential and all(
            isinstance(k, str) and isinstance(w, int | float) and not isinstance(w, bool)
            for k, w in potential.items()):
        return {k: float(w) for k, w in potential.items()}
    raise ConfigurationError(
        "a potential that follows the episode is given by name ('plan') or as {name: weight, ...} "
        f"(a Potential object cannot change with the episode), got {potential!r}"
    )


def _describe(key: tuple) -> str:
    kind, value = key
    if kind == "spec":
        return f"ProblemSpec {value.name!r}, goal {sorted(value.goal)}"
    if kind == "text":
        return f"PDDL text {' '.join(value.split())[:60]!r}..."
    return f"file {value}"


__all__ = ["DEFAULT_CACHE_SIZE", "EpisodeEntry", "EpisodePotential", "PlanStore", "ProblemFn", "ProblemLike"]
