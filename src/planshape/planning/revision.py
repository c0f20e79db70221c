"""Knowledge revision: learn from observed abstract transitions which facts of the task are wrong.

When the PDDL knowledge is wrong (Grzes & Kudenko, Section VII-B), the agent's experience
shows it: it moves between abstract states in ways no action of the task allows (a door the
knowledge lacks, VII-B1), or it never makes a transition the plan relies on (a door that does
not exist, VII-B2). This module revises the *static* facts of the initial state (those no
action changes, such as ``next-to``) from such evidence and replans; it revises nothing else
(not the goal, not the schemas, not the fluent part of the initial state).

The pieces:

* :class:`TransitionLog` counts the abstract transitions ``(z, z')`` observed, per episode, and
  the time steps spent in each abstract state.
* :func:`explain` says which actions explain a transition: a ground action of the task, or a
  lifted schema whose instantiation would explain it if some static facts were added.
* :func:`refuted` finds the plan's transitions that were never observed although their start
  state was visited often enough, and proposes a static precondition to remove.
* :func:`revise` combines both under the budget of a :class:`Revision`, builds the revised task
  (:func:`revised_task`) and replans (:func:`replan`), returning a :class:`RevisionEvent`.
* :func:`write_problem` writes a (revised) task's problem as PDDL.

Abstract states are frozensets of canonical atoms (see :mod:`planshape.atoms`), restricted to
the *observed predicates*: by default the task's fluent predicates; an abstraction that reports
fewer (e.g. only ``robot-in`` and ``taken``) is described by passing its predicates, and then
preconditions on the other predicates are taken to hold (nothing is known about them) and
effects are compared on the observed predicates only.
"""

from __future__ import annotations

import itertools
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from planshape.atoms import AtomLike, canonical_set, make_atom, parse_atom, predicate_of, restrict
from planshape.errors import ConfigurationError, NoPlanFoundError, UnsolvableError
from planshape.fileio import write_text_atomic
from planshape.planning.plan import Plan
from planshape.planning.task import ActionSchema, AtomTemplate, GroundAction, LiftedTask, Task

State = frozenset[str]

#: Default budget of :func:`refuted`: time steps spent in a plan state before the plan's
#: expected transition out of it, never observed, counts as refuted.
DEFAULT_ATTEMPTS = 2000


# ----------------------------------------------------------------------------- the log


class TransitionLog:
    """Counts of observed abstract transitions and of the time steps spent in each abstract state.

    Every :meth:`record` is one time step: the agent was in ``z`` and the next abstract state
    was ``z_next`` (equal to ``z`` when the step did not change the abstract state). It adds one
    to the count of ``(z, z_next)`` in that episode and one to the visits of ``z`` (the time
    steps spent in ``z``, self-transitions included).

    Args:
        predicates: the observed predicates; states are restricted to them on recording
            (``None`` keeps every atom). :meth:`for_task` uses the task's fluent predicates.
    """

    def __init__(self, predicates: Iterable[str] | None = None) -> None:
        self.predicates: frozenset[str] | None = None if predicates is None else frozenset(predicates)
        self._episodes: dict[int, Counter[tuple[State, State]]] = {}
        self._total: Counter[tuple[State, State]] = Counter()
        self._visits: Counter[State] = Counter()
        self._first: dict[tuple[State, State], int] = {}

    @classmethod
    def for_task(cls, task: Task, predicates: Iterable[str] | None = None) -> TransitionLog:
        """A log keeping the task's fluent predicates (or the given ones)."""
        return cls(task.fluent_predicates if predicates is None else predicates)

    def state(self, atoms: Iterable[AtomLike]) -> State:
        """``atoms`` as the log keeps them: canonical, restricted to the observed predicates."""
        return restrict(canonical_set(atoms), self.predicates)

    def record(self, episode: int, z: Iterable[AtomLike], z_next: Iterable[AtomLike], count: int = 1) -> None:
        """Record ``count`` time step(s) in ``z`` followed by ``z_next``, in episode ``episode``."""
        if isinstance(episode, bool) or not isinstance(episode, int) or episode < 0:
            raise ConfigurationError(f"episode must be a non-negative int, got {episode!r}")
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise ConfigurationError(f"count must be a positive int, got {count!r}")
        key = (self.state(z), self.state(z_next))
        self._episodes.setdefault(episode, Counter())[key] += count
        self._total[key] += count
        self._visits[key[0]] += count
        self._first.setdefault(key, episode)

    def count(self, z: Iterable[AtomLike], z_next: Iterable[AtomLike], episode: int | None = None) -> int:
        """How often ``(z, z_next)`` was observed (in ``episode``, or in all)."""
        key = (self.state(z), self.state(z_next))
        counts = self._total if episode is None else self._episodes.get(episode, Counter())
        return counts[key]

    def visits(self, z: Iterable[AtomLike]) -> int:
        """Time steps spent in ``z`` (the transitions recorded out of it, self-transitions included)."""
        return self._visits[self.state(z)]

    def successors(self, z: Iterable[AtomLike]) -> dict[State, int]:
        """The other states observed right after ``z``, with their counts (``z`` itself left out)."""
        z = self.state(z)
        return {b: n for (a, b), n in self._total.items() if a == z and b != z}

    def transitions(self, *, changes_only: bool = True) -> dict[tuple[State, State], int]:
        """All observed transitions with their counts (only those that change the state, by default)."""
        return {k: n for k, n in self._total.items() if not changes_only or k[0] != k[1]}

    def first_episode(self, z: Iterable[AtomLike], z_next: Iterable[AtomLike]) -> int | None:
        """The first episode in which ``(z, z_next)`` was observed, or ``None``."""
        return self._first.get((self.state(z), self.state(z_next)))

    @property
    def episodes(self) -> list[int]:
        """The episodes with at least one record, in order."""
        return sorted(self._episodes)

    @property
    def last_episode(self) -> int | None:
        """The highest episode recorded, or ``None`` for an empty log."""
        return max(self._episodes) if self._episodes else None

    def __len__(self) -> int:
        return sum(self._total.values())

    def __repr__(self) -> str:
        changes = len(self.transitions())
        return f"TransitionLog({len(self)} steps, {changes} distinct changes, {len(self._episodes)} episodes)"


# ----------------------------------------------------------------------------- explanations


@dataclass(frozen=True)
class Explanation:
    """An action that maps an observed ``z`` to ``z_next``.

    Attributes:
        action: the ground action's canonical name, e.g. ``move(roome,roomb)``.
        schema: its schema.
        args: its arguments.
        missing: the static precondition atoms not in the task's initial state: empty when a
            ground action of the task explains the transition, else the facts to add.
        static: all its static precondition atoms.
    """

    action: str
    schema: str
    args: tuple[str, ...]
    missing: frozenset[str]
    static: frozenset[str] = frozenset()

    @property
    def known(self) -> bool:
        """Whether the task's knowledge already explains the transition (nothing is missing)."""
        return not self.missing


def _changed_predicates(lifted: LiftedTask) -> frozenset[str]:
    return frozenset(t[0] for a in lifted.actions for t in (*a.add, *a.delete))


def _observed(task: Task, predicates: Iterable[str] | None) -> frozenset[str]:
    return task.fluent_predicates if predicates is None else frozenset(predicates)


def _ground_explains(action: GroundAction, z: State, z_next: State, observed: frozenset[str]) -> bool:
    if not restrict(action.pre, observed) <= z or restrict(action.pre_neg, observed) & z:
        return False
    return restrict(action.apply(z), observed) == z_next


def explain(
    task: Task, z: Iterable[AtomLike], z_next: Iterable[AtomLike], *, predicates: Iterable[str] | None = None
) -> list[Explanation]:
    """The actions that explain an observed transition ``z -> z_next``.

    A transition is *explained* when a ground action of the task maps ``z`` to ``z_next``: its
    preconditions on the observed predicates hold in ``z`` (and its negative ones do not), and
    applying its effects to ``z`` gives ``z_next`` on the observed predicates. Those ground
    actions are returned (with nothing ``missing``) when there are any.

    Otherwise the lifted schemas are searched for instantiations over the task's objects that
    would explain it in the same sense: their preconditions on *fluent* predicates (predicates
    some schema changes) that are observed must hold in ``z``, their effects must give
    ``z_next``; their *static* preconditions (on predicates no schema changes) are instantiated
    and those not in the task's initial state are the facts that would have to be added
    (``missing``). Parameters are bound from the effects' atoms first (matched against
    ``z_next`` and ``z``), then from the observed fluent preconditions, and only the rest by
    type, so the search stays small on tasks like the flag maze. An instantiation whose static
    negative precondition holds initially is not proposed (removing facts to make an action
    possible is not an explanation this module guesses).

    A self-transition (``z == z_next``) changes nothing and is explained by no action: ``[]``.
    An empty list for a change means it is *unexplained*: no schema explains it, and nothing
    is guessed.

    Args:
        task: the task (its current knowledge).
        z: the abstract state before (atoms in any spelling :mod:`planshape.atoms` accepts).
        z_next: the abstract state after.
        predicates: the observed predicates (default: the task's fluent predicates).

    Returns:
        explanations sorted by action name: all ground ones when any exists, else the lifted ones,
        sorted by the number of missing facts, then name.
    """
    observed = _observed(task, predicates)
    z = restrict(canonical_set(z), observed)
    z_next = restrict(canonical_set(z_next), observed)
    if z == z_next:
        return []
    changed = _changed_predicates(task.lifted)
    static_of = {
        a.name: frozenset(x for x in a.pre if predicate_of(x) not in changed) for a in task.actions.values()
    }
    ground = [
        Explanation(a.name, a.schema, a.args, frozenset(), static_of[a.name])
        for a in task.actions.values()
        if _ground_explains(a, z, z_next, observed)
    ]
    if ground:
        return sorted(ground, key=lambda e: e.action)
    found: dict[str, Explanation] = {}
    for schema in task.lifted.actions:
        for binding in _bindings(task.lifted, schema, z, z_next, observed, changed):
            args = tuple(binding[p] for p, _ in schema.parameters)
            name = make_atom(schema.name, args)
            if name in found:
                continue
            exp = _check_binding(task, schema, binding, z, z_next, observed, changed)
            if exp is not None:
                found[name] = Explanation(name, schema.name, args, exp[0], exp[1])
    return sorted(found.values(), key=lambda e: (len(e.missing), e.action))


def _inst(template: AtomTemplate, binding: Mapping[str, str]) -> str:
    pred, terms = template
    return make_atom(pred, (binding.get(t, t) for t in terms))


def _match(
    template: AtomTemplate, atom: str, binding: dict[str, str], domains: Mapping[str, Sequence[str]]
) -> dict[str, str] | None:
    pred, terms = template
    p, args = parse_atom(atom)
    if p != pred or len(args) != len(terms):
        return None
    new = dict(binding)
    for term, value in zip(terms, args):
        if term.startswith("?"):
            if term in new:
                if new[term] != value:
                    return None
            elif value in domains.get(term, ()):
                new[term] = value
            else:
                return None
        elif term != value:
            return None
    return new


def _bindings(
    lifted: LiftedTask, schema: ActionSchema, z: State, z_next: State, observed: frozenset[str], changed: frozenset[str]
) -> Iterable[dict[str, str]]:
    """Candidate bindings: add effects matched in ``z_next``, observed deletes and fluent preconditions in ``z``."""
    domains = {p: lifted.objects_of(t) for p, t in schema.parameters}
    params = [p for p, _ in schema.parameters]
    # Every observed add effect holds in z_next, every observed fluent precondition in z; a schema with
    # neither binds from the observed deletes (atoms of z missing from z_next).
    steps: list[tuple[AtomTemplate, State]] = []
    adds = [t for t in schema.add if t[0] in observed]
    for t in adds:
        steps.append((t, z_next))
    pres = [t for t in schema.pre if t[0] in observed and t[0] in changed]
    steps.extend((t, z) for t in pres)
    if not adds and not pres:
        steps.extend((t, z - z_next) for t in schema.delete if t[0] in observed)

    def extend(binding: dict[str, str], k: int) -> Iterable[dict[str, str]]:
        if k == len(steps):
            free = [p for p in params if p not in binding]
            for values in itertools.product(*(domains[p] for p in free)):
                yield {**binding, **dict(zip(free, values))}
            return
        template, pool = steps[k]
        if all(not t.startswith("?") or t in binding for t in template[1]):
            if _inst(template, binding) in pool:
                yield from extend(binding, k + 1)
            return
        for atom in sorted(pool):
            new = _match(template, atom, binding, domains)
            if new is not None:
                yield from extend(new, k + 1)

    yield from extend({}, 0)


def _check_binding(
    task: Task,
    schema: ActionSchema,
    binding: Mapping[str, str],
    z: State,
    z_next: State,
    observed: frozenset[str],
    changed: frozenset[str],
) -> tuple[frozenset[str], frozenset[str]] | None:
    if any(binding.get(x, x) == binding.get(y, y) for x, y in schema.distinct):
        return None
    if any(binding.get(x, x) != binding.get(y, y) for x, y in schema.equal):
        return None
    pre = [_inst(t, binding) for t in schema.pre]
    if any(predicate_of(a) in observed and predicate_of(a) in changed and a not in z for a in pre):
        return None
    neg = [_inst(t, binding) for t in schema.pre_neg]
    if any(predicate_of(a) in observed and a in z for a in neg):
        return None
    if any(predicate_of(a) not in changed and a in task.init for a in neg):
        return None
    add = frozenset(_inst(t, binding) for t in schema.add)
    delete = frozenset(_inst(t, binding) for t in schema.delete) - add
    if restrict((z - delete) | add, observed) != z_next:
        return None
    static = frozenset(a for a in pre if predicate_of(a) not in changed)
    return static - task.init, static


# ----------------------------------------------------------------------------- refutation


@dataclass(frozen=True)
class Refutation:
    """A plan transition that the agent never made although it spent ``attempts`` steps in its start.

    Attributes:
        step: the 0-based index of the plan action.
        action: its canonical name.
        visits: time steps spent in the plan state before it.
        others: time steps that led from that state to other states (evidence that the agent moves).
        suspects: the action's static preconditions, each with its support: the number of observed
            transitions explained by ground actions that use it.
        proposal: the suspect proposed for removal (the least supported, never supported), or ``None``
            when every suspect is supported.
    """

    step: int
    action: str
    visits: int
    others: int
    suspects: tuple[tuple[str, int], ...]
    proposal: str | None


def support(task: Task, log: TransitionLog, *, predicates: Iterable[str] | None = None) -> Counter[str]:
    """How often each static fact was used by a ground action explaining an observed transition.

    For every observed change ``(z, z')``, its count is added to every static precondition of every
    ground action of ``task`` that explains it (see :func:`explain`). A fact with support is seen
    to hold in the world.
    """
    out: Counter[str] = Counter()
    for (a, b), n in log.transitions().items():
        for e in explain(task, a, b, predicates=_predicates(log, predicates)):
            if e.known:
                for fact in e.static:
                    out[fact] += n
    return out


def _predicates(log: TransitionLog, predicates: Iterable[str] | None) -> Iterable[str] | None:
    return log.predicates if predicates is None else predicates


def refuted(
    task: Task,
    log: TransitionLog,
    plan: Plan,
    *,
    attempts: int = DEFAULT_ATTEMPTS,
    predicates: Iterable[str] | None = None,
) -> list[Refutation]:
    """The plan's transitions that the experience refutes.

    For each plan action from plan state ``z_i`` whose expected successor ``z_{i+1}`` has never been
    observed after ``z_i``, although the agent spent at least ``attempts`` time steps in ``z_i``
    (default :data:`DEFAULT_ATTEMPTS`) and other successors of ``z_i`` were observed (so the agent
    was not stuck), the action's static preconditions are the suspects. The least supported suspect
    (see :func:`support`) is proposed for removal, but only if it has no support at all: a fact used
    by an action that explains an observed transition was seen to hold. Ties go to the first in name
    order. States are compared on the observed predicates (``predicates``, default the log's).

    Returns:
        one :class:`Refutation` per refuted plan action, in plan order (with ``proposal`` ``None``
        where every suspect is supported).
    """
    if isinstance(attempts, bool) or not isinstance(attempts, int) or attempts < 1:
        raise ConfigurationError(f"attempts must be a positive int, got {attempts!r}")
    observed = _observed(task, _predicates(log, predicates))
    changed = _changed_predicates(task.lifted)
    states = [restrict(s, observed) for s in plan.states]
    supported: Counter[str] | None = None
    out = []
    for i, name in enumerate(plan.actions):
        z, z_next = states[i], states[i + 1]
        if z == z_next or log.count(z, z_next) or log.visits(z) < attempts:
            continue
        others = sum(log.successors(z).values())
        if not others:
            continue
        if supported is None:
            supported = support(task, log, predicates=observed)
        action = task.actions[name]
        suspects = tuple(sorted(((a, supported[a]) for a in action.pre if predicate_of(a) not in changed),
                                key=lambda s: (s[1], s[0])))
        proposal = suspects[0][0] if suspects and suspects[0][1] == 0 else None
        out.append(Refutation(i, name, log.visits(z), others, suspects, proposal))
    return out


# ----------------------------------------------------------------------------- revised tasks


def _lisp(atom: str) -> str:
    pred, args = parse_atom(atom)
    return "(" + " ".join((pred, *args)) + ")"


def problem_text(task: Task) -> str:
    """The task's problem as PDDL text (objects, initial state with numeric values, goal, metric).

    The domain's constants are left out of ``:objects`` (the domain declares them).
    """
    from planshape.planning.names import check_domain

    lifted = task.lifted
    try:
        constants = check_domain(task.domain_path).constants
    except Exception:  # the domain was read once already; a check that fails here only loses the constants
        constants = set()
    by_type: dict[str, list[str]] = {}
    for obj, typ in sorted(lifted.objects.items()):
        if obj not in constants:
            by_type.setdefault(typ, []).append(obj)
    objects = "\n    ".join(" ".join(names) + f" - {typ}" for typ, names in sorted(by_type.items()))
    init = [_lisp(a) for a in sorted(lifted.init)]
    init += [f"(= ({' '.join((f, *args))}) {value:g})" for (f, args), value in sorted(lifted.numeric_init.items())]
    if lifted.uses_costs and ("total-cost", ()) not in lifted.numeric_init:
        init.append("(= (total-cost) 0)")
    goal = " ".join(_lisp(a) for a in sorted(lifted.goal))
    metric = "\n  (:metric minimize (total-cost))" if lifted.uses_costs else ""
    init_text = "\n    ".join(init)
    return (
        f"(define (problem {lifted.problem_name})\n  (:domain {lifted.domain_name})\n"
        f"  (:objects\n    {objects})\n  (:init\n    {init_text})\n  (:goal (and {goal})){metric})\n"
    )


def write_problem(task: Task, path: str | Path) -> Path:
    """Write the task's problem (e.g. a revised one) as PDDL to ``path``, atomically; ``path`` returned.

    ``load_task(domain, path)`` gives back a task with the same objects, initial state and goal.
    The path is required: nothing is written into the current folder unless it is asked for.

    Raises:
        ConfigurationError: no path is given.
        OutputPathError: ``path`` cannot be written (see :mod:`planshape.fileio`).
    """
    if path is None or (isinstance(path, str) and not path):
        raise ConfigurationError("write_problem needs a path to write to")
    return write_text_atomic(path, problem_text(task))


def revised_task(task: Task, add: Iterable[AtomLike] = (), remove: Iterable[AtomLike] = ()) -> Task:
    """The task with static facts added to and removed from its initial state, ground again.

    The problem is written out as PDDL (with :func:`problem_text`, to a private temporary folder)
    and read again with the task's reader and domain, so the result is a normal :class:`Task`
    (with its own unified-planning problem) that :func:`~planshape.planning.backends.solve` accepts.

    Raises:
        ConfigurationError: a fact to add or remove is on a predicate some action changes (only static
            facts are revised), uses an unknown predicate or object, or is both added and removed.
    """
    from planshape.planning.readers import load_task

    add_set, remove_set = canonical_set(list(add)), canonical_set(list(remove))
    changed = _changed_predicates(task.lifted)
    for atom in sorted(add_set | remove_set):
        pred, args = parse_atom(atom)
        if pred not in task.predicates or task.predicates[pred] != len(args):
            raise ConfigurationError(f"{atom}: task {task.name} has no predicate {pred}/{len(args)}")
        if pred in changed:
            raise ConfigurationError(f"{atom}: {pred} is changed by actions; only static facts are revised")
        unknown = [a for a in args if a not in task.objects]
        if unknown:
            raise ConfigurationError(f"{atom}: unknown object(s) {unknown} in task {task.name}")
    both = add_set & remove_set
    if both:
        raise ConfigurationError(f"facts both added and removed: {sorted(both)}")
    lifted = LiftedTask(
        domain_name=task.lifted.domain_name,
        problem_name=task.lifted.problem_name,
        type_parents=dict(task.lifted.type_parents),
        objects=dict(task.lifted.objects),
        predicates=dict(task.lifted.predicates),
        actions=list(task.lifted.actions),
        init=(task.lifted.init - remove_set) | add_set,
        goal=task.lifted.goal,
        numeric_init=dict(task.lifted.numeric_init),
        uses_costs=task.lifted.uses_costs,
    )
    shell = Task(lifted, task.reader, task.domain_path, task.problem_path, {}, lifted.init, lifted.goal,
                 frozenset(), frozenset())
    domain_text = Path(task.domain_path).read_text(encoding="utf-8")
    return load_task(domain_text, problem_text(shell), reader=task.reader)


def _plan_key(task: Task, planner: str) -> tuple:
    return (task.lifted.domain_name, tuple(a.name for a in task.lifted.actions), frozenset(task.objects.items()),
            task.init, task.goal, planner)


def replan(
    task: Task, planner: str = "bfs", timeout: float | None = 60.0, *, cache: dict | None = None
) -> Plan:
    """Solve ``task`` with :func:`~planshape.planning.backends.solve`, through a cache.

    The cache (a dict the caller keeps, e.g. for a whole run) is keyed on the domain, objects,
    initial state (the revised init), goal and planner; a revision that comes back to a known
    initial state reuses its plan. Unsolvable answers are cached too (raised again).

    Raises:
        UnsolvableError, NoPlanFoundError, PlanningError: as :func:`solve` does.
    """
    from planshape.planning.backends import solve

    key = _plan_key(task, planner)
    if cache is not None and key in cache:
        hit = cache[key]
        if isinstance(hit, Exception):
            raise hit
        return hit
    try:
        plan = solve(task, planner, timeout=timeout)
    except (UnsolvableError, NoPlanFoundError) as exc:
        if cache is not None and isinstance(exc, UnsolvableError):
            cache[key] = exc
        raise
    if cache is not None:
        cache[key] = plan
    return plan


# ----------------------------------------------------------------------------- revise


@dataclass(frozen=True)
class Revision:
    """Parameters of knowledge revision.

    Attributes:
        attempts: time steps in a plan state before its never-observed plan transition is refuted
            (see :func:`refuted`).
        add: whether facts are added from unexplained observed transitions.
        remove: whether facts of refuted plan transitions are removed (and restored when observed).
        max_revisions: at most this many revisions (K) in a run.
        min_episodes: at least this many episodes between two revisions.
        min_count: an unexplained transition must be observed this often before facts are added for it.
    """

    attempts: int = DEFAULT_ATTEMPTS
    add: bool = True
    remove: bool = True
    max_revisions: int = 10
    min_episodes: int = 1
    min_count: int = 1

    def __post_init__(self) -> None:
        for name in ("attempts", "max_revisions", "min_count"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigurationError(f"Revision.{name} must be a positive int, got {v!r}")
        v = self.min_episodes
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise ConfigurationError(f"Revision.min_episodes must be a non-negative int, got {v!r}")


@dataclass(frozen=True)
class RevisionEvent:
    """One revision of the knowledge.

    Attributes:
        episode: the episode it was made in.
        added: static facts added to the initial state.
        removed: static facts removed from it.
        restored: the added facts that an earlier revision had removed (a removal undone).
        evidence: for each added fact, the count of observed transitions needing it; for each removed
            fact, the time steps spent in the state whose plan transition never happened.
        task: the revised task.
        plan: the new plan for it, or ``None`` when the revised task is unsolvable (or no plan was found).
        kept_plan: the plan to keep using when ``plan`` is ``None``: the last solvable one.
        unexplained: observed changes no schema explains (reported, never guessed).
        ambiguous: observed changes explained by several different sets of facts (none added).
        message: a sentence saying what happened.
    """

    episode: int
    added: frozenset[str]
    removed: frozenset[str]
    restored: frozenset[str]
    evidence: Mapping[str, int]
    task: Task = field(repr=False)
    plan: Plan | None
    kept_plan: Plan | None = field(default=None, repr=False)
    unexplained: tuple[tuple[State, State], ...] = field(default=(), repr=False)
    ambiguous: tuple[tuple[State, State], ...] = field(default=(), repr=False)
    message: str = ""

    @property
    def solvable(self) -> bool:
        """Whether the revised task got a plan."""
        return self.plan is not None

    @property
    def current_plan(self) -> Plan | None:
        """The plan to shape with after this event: the new one, else the kept one."""
        return self.plan if self.plan is not None else self.kept_plan


def proposals(
    task: Task, log: TransitionLog, plan: Plan, params: Revision = Revision(), *,
    predicates: Iterable[str] | None = None, removed_before: Iterable[str] = (),
) -> dict[str, Any]:
    """What :func:`revise` would change, without building a task or replanning.

    Args:
        task: the current knowledge.
        log: the observed transitions.
        plan: the current plan (for :func:`refuted`).
        params: the :class:`Revision` parameters (``add``, ``remove``, ``attempts``, ``min_count``).
        predicates: the observed predicates (default: the log's).
        removed_before: facts removed by earlier revisions (restored when an observed change needs them).

    Returns:
        a dict with ``"add"`` and ``"remove"`` (fact -> evidence count, as in :class:`RevisionEvent`),
        ``"unexplained"`` and ``"ambiguous"`` (lists of observed changes ``(z, z')``).
    """
    observed = _predicates(log, predicates)
    removed_before = frozenset(removed_before)
    add: dict[str, int] = {}
    unexplained, ambiguous = [], []
    if params.add or params.remove:
        for (a, b), n in sorted(log.transitions().items(), key=lambda kv: (sorted(kv[0][0]), sorted(kv[0][1]))):
            if n < params.min_count:
                continue
            exps = explain(task, a, b, predicates=observed)
            if not exps:
                unexplained.append((a, b))
                continue
            if any(e.known for e in exps):
                continue
            fewest = len(exps[0].missing)
            options = {e.missing for e in exps if len(e.missing) == fewest}
            if len(options) > 1:
                ambiguous.append((a, b))
                continue
            facts = options.pop()
            # Facts removed before are restored when removal is on; new facts need add on.
            if not (params.add or facts <= removed_before) or not (params.remove or not facts & removed_before):
                continue
            for fact in facts:
                add[fact] = add.get(fact, 0) + n
    remove: dict[str, int] = {}
    if params.remove:
        for r in refuted(task, log, plan, attempts=params.attempts, predicates=observed):
            if r.proposal is not None and r.proposal not in add:
                remove[r.proposal] = max(remove.get(r.proposal, 0), r.visits)
    return {"add": add, "remove": remove, "unexplained": unexplained, "ambiguous": ambiguous}


def revise(
    task: Task,
    log: TransitionLog,
    plan: Plan,
    params: Revision = Revision(),
    *,
    history: Sequence[RevisionEvent] = (),
    episode: int | None = None,
    planner: str = "bfs",
    timeout: float | None = 60.0,
    cache: dict | None = None,
    predicates: Iterable[str] | None = None,
) -> RevisionEvent | None:
    """Revise the task's static facts from the log, and replan; ``None`` when nothing is revised.

    Facts are added for every observed change that the task does not explain but a schema does
    with one set of missing facts (:func:`explain`; seen at least ``params.min_count`` times); facts
    are removed as :func:`refuted` proposes for the plan ``plan``. A fact an earlier event of
    ``history`` removed is restored when an observed change needs it (the removal is undone).

    Nothing is revised after ``params.max_revisions`` events in ``history``, nor within
    ``params.min_episodes`` episodes of the last one. The revised task is solved with
    :func:`replan` (``planner``, ``timeout``, ``cache``); when it is unsolvable (or the planner
    finds no plan), the event's ``plan`` is ``None``, ``kept_plan`` is ``plan`` (the last solvable
    one) and its message says so.

    Args:
        task: the current knowledge (the task ``plan`` was made for).
        log: the observed transitions.
        plan: the current plan.
        params: the :class:`Revision` parameters.
        history: the earlier events of this run, oldest first.
        episode: the current episode (default: the log's last).
        planner: the planner to replan with (see :func:`replan`).
        timeout: its time-out in seconds.
        cache: a dict of plans by revised init (see :func:`replan`), or ``None``.
        predicates: the observed predicates (default: the log's).
    """
    if len(history) >= params.max_revisions:
        return None
    if episode is None:
        episode = log.last_episode if log.last_episode is not None else 0
    if history and episode - history[-1].episode < params.min_episodes:
        return None
    removed_before = frozenset().union(*(e.removed for e in history)) - frozenset().union(
        *(e.restored for e in history))
    found = proposals(task, log, plan, params, predicates=predicates, removed_before=removed_before)
    add, remove = found["add"], found["remove"]
    if not add and not remove:
        return None
    added, removed = frozenset(add), frozenset(remove)
    restored = added & removed_before
    new_task = revised_task(task, added, removed)
    evidence = {**add, **remove}
    parts = []
    if added:
        parts.append(f"added {', '.join(sorted(added))}" + (f" (restored {', '.join(sorted(restored))})"
                                                             if restored else ""))
    if removed:
        parts.append(f"removed {', '.join(sorted(removed))}")
    try:
        new_plan: Plan | None = replan(new_task, planner, timeout, cache=cache)
        message = f"episode {episode}: {'; '.join(parts)}; new plan of {len(new_plan)} step(s) by {planner}"
    except (UnsolvableError, NoPlanFoundError) as exc:
        new_plan = None
        message = (f"episode {episode}: {'; '.join(parts)}; the revised task has no plan ({type(exc).__name__}), "
                   f"so the last solvable plan ({len(plan)} step(s)) is kept")
    return RevisionEvent(
        episode=episode,
        added=added,
        removed=removed,
        restored=restored,
        evidence=evidence,
        task=new_task,
        plan=new_plan,
        kept_plan=plan,
        unexplained=tuple(found["unexplained"]),
        ambiguous=tuple(found["ambiguous"]),
        message=message,
    )


# ----------------------------------------------------------------------------- env hook


def observe_info(
    log: TransitionLog, episode: int, info_prev: Mapping[str, Any] | None, info: Mapping[str, Any]
) -> bool:
    """Feed one step of a shaped env to ``log``, from ``info["planshape"]["abstract_state"]``.

    ``info_prev`` is the info of the previous reset or step of the same episode (the one whose
    abstract state is ``z``), ``info`` the step's (with ``z'``); both as :class:`ShapeReward
    <planshape.wrappers.ShapeReward>` returns them. Returns whether a transition was recorded
    (``False`` when either info lacks an abstract state, e.g. ``info_prev`` is ``None``).
    """
    if info_prev is None:
        return False
    try:
        z = info_prev["planshape"]["abstract_state"]
        z_next = info["planshape"]["abstract_state"]
    except (KeyError, TypeError):
        return False
    log.record(episode, z, z_next)
    return True


__all__ = [
    "DEFAULT_ATTEMPTS",
    "Explanation",
    "Refutation",
    "Revision",
    "RevisionEvent",
    "TransitionLog",
    "explain",
    "observe_info",
    "problem_text",
    "proposals",
    "refuted",
    "replan",
    "revise",
    "revised_task",
    "support",
    "write_problem",
]
