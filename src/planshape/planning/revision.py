"""Knowledge revision: learn from observed abstract transitions which facts of the task are wrong.

When the PDDL knowledge is wrong (Grzes & Kudenko, Section VII-B), the agent's experience
shows it: it moves between abstract states in ways no action of the task allows (a door the
knowledge lacks, VII-B1), or it never makes a transition the plan relies on (a door that does
not exist, VII-B2). This module revises the *static* facts of the initial state (those no
action changes, such as ``next-to``) from such evidence and replans. Optionally (``Revision(goals=True)``,
off by default) it also adds goal atoms that the environment's reward asks for (the missing goal,
VII-B3; see :func:`goal_proposals`). It revises nothing else (not the schemas, not the fluent part
of the initial state, never removes a goal atom).

The pieces:

* :class:`TransitionLog` counts the abstract transitions ``(z, z')`` observed, per episode, and
  the time steps spent in each abstract state; and, for goal revision, the abstract states
  episodes terminated in, with their env returns (:meth:`TransitionLog.record_end`).
* :func:`explain` says which actions explain a transition: a ground action of the task, or a
  lifted schema whose instantiation would explain it if some static facts were added.
* :func:`refuted` finds the plan's transitions that were never observed although their start
  state was visited often enough, and proposes a static precondition to remove.
* :func:`goal_proposals` finds atoms that, true at termination, always come with a higher env
  return, to add to the goal.
* :func:`revise` combines them under the budget of a :class:`Revision`, builds the revised task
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
import numbers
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


@dataclass(frozen=True)
class EndStats:
    """The episodes that terminated in one abstract state (see :meth:`TransitionLog.record_end`).

    Attributes:
        count: how many episodes terminated in it.
        min_return: the lowest env return (the episode's total, unshaped) among them.
        max_return: the highest.
        first_episode: the first episode recorded as ending in it.
    """

    count: int
    min_return: float
    max_return: float
    first_episode: int


class TransitionLog:
    """Counts of observed abstract transitions and of the time steps spent in each abstract state.

    Every :meth:`record` is one time step: the agent was in ``z`` and the next abstract state
    was ``z_next`` (equal to ``z`` when the step did not change the abstract state). It adds one
    to the count of ``(z, z_next)`` in that episode and one to the visits of ``z`` (the time
    steps spent in ``z``, self-transitions included).

    Separately, :meth:`record_end` records the abstract states that episodes *terminated* in, with
    their env returns (the evidence of :func:`goal_proposals`); they are not time steps and change
    no count, visit or episode list above.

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
        self._ends: dict[State, EndStats] = {}

    @classmethod
    def for_task(cls, task: Task, predicates: Iterable[str] | None = None) -> TransitionLog:
        """A log keeping the task's fluent predicates (or the given ones)."""
        return cls(task.fluent_predicates if predicates is None else predicates)

    def state(self, atoms: Iterable[AtomLike]) -> State:
        """``atoms`` as the log keeps them: canonical, restricted to the observed predicates."""
        return restrict(canonical_set(atoms), self.predicates)

    def record(
        self, episode: int, z: Iterable[AtomLike], z_next: Iterable[AtomLike], count: int = 1
    ) -> tuple[int, int]:
        """Record ``count`` time step(s) in ``z`` followed by ``z_next``, in episode ``episode``.

        Returns:
            ``(count of (z, z_next), visits of z)`` after recording: what :meth:`count` and
            :meth:`visits` would say, without restricting the states again (a per-step caller's cost).
        """
        if isinstance(episode, bool) or not isinstance(episode, int) or episode < 0:
            raise ConfigurationError(f"episode must be a non-negative int, got {episode!r}")
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise ConfigurationError(f"count must be a positive int, got {count!r}")
        key = (self.state(z), self.state(z_next))
        self._episodes.setdefault(episode, Counter())[key] += count
        self._total[key] += count
        self._visits[key[0]] += count
        self._first.setdefault(key, episode)
        return self._total[key], self._visits[key[0]]

    def record_end(self, episode: int, z: Iterable[AtomLike], env_return: float, count: int = 1) -> EndStats:
        """Record ``count`` episode(s) that terminated in ``z`` with the env return ``env_return`` each.

        Only episodes that *terminated* belong here: a truncated (cut) episode's last state says
        nothing about what the environment rewards at its end. ``z`` is restricted to the observed
        predicates, as in :meth:`record`; ``env_return`` is the episode's total unshaped return.
        Returns the state's :class:`EndStats` after recording.
        """
        if isinstance(episode, bool) or not isinstance(episode, int) or episode < 0:
            raise ConfigurationError(f"episode must be a non-negative int, got {episode!r}")
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise ConfigurationError(f"count must be a positive int, got {count!r}")
        if isinstance(env_return, bool) or not isinstance(env_return, numbers.Real) or env_return != env_return:
            raise ConfigurationError(f"env_return must be a real number (not nan), got {env_return!r}")
        key, ret = self.state(z), float(env_return)
        old = self._ends.get(key)
        if old is None:
            stats = EndStats(count, ret, ret, episode)
        else:
            stats = EndStats(old.count + count, min(old.min_return, ret), max(old.max_return, ret),
                             min(old.first_episode, episode))
        self._ends[key] = stats
        return stats

    def ends(self) -> dict[State, EndStats]:
        """The abstract states episodes terminated in (see :meth:`record_end`), with their :class:`EndStats`."""
        return dict(self._ends)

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
        ends = sum(e.count for e in self._ends.values())
        return (f"TransitionLog({len(self)} steps, {changes} distinct changes, {len(self._episodes)} episodes, "
                f"{ends} terminal ends)")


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


# ----------------------------------------------------------------------------- goals


def _goal_predicates(task: Task, observed: frozenset[str] | None, given: Iterable[str] | None) -> frozenset[str]:
    if given is None:
        preds = frozenset(predicate_of(a) for a in task.goal)
        return preds if observed is None else preds & observed
    unknown = sorted(set(given) - set(task.predicates))
    if unknown:
        raise ConfigurationError(f"goal_predicates {unknown} are not predicates of task {task.name} "
                                 f"(its predicates: {sorted(task.predicates)})")
    return frozenset(given)


def _of_task(task: Task, atom: str) -> bool:
    pred, args = parse_atom(atom)
    return task.predicates.get(pred) == len(args) and all(a in task.objects for a in args)


def goal_proposals(
    task: Task, log: TransitionLog, params: Revision | None = None, *,
    predicates: Iterable[str] | None = None, exclude: Iterable[str] = (),
) -> dict[str, int]:
    """Atoms the environment's reward says the goal lacks: each with its evidence (episodes).

    The evidence is the log's terminal states (:meth:`TransitionLog.record_end`: episodes that
    terminated, with their env returns). A *candidate* is an atom of a goal predicate
    (``params.goal_predicates``; by default the predicates of the task's goal atoms that are
    observed) that occurs in some terminal state, is not in ``task.goal`` nor in ``exclude`` (goal
    atoms added before), and is an atom of the task (its predicate and objects). For a candidate
    ``a``, a *pair* is two terminal states ``(z | {a}, z)`` with ``a`` not in ``z``, each observed at
    least ``params.min_count`` times. ``a`` is proposed when it has at least one pair and, for
    *every* pair, the lowest return of the episodes ending in ``z | {a}`` is strictly higher than
    the highest return of those ending in ``z``.

    Pairs, because they hold every other observed atom equal: a return that is higher with ``a``
    than without, all else the same, is the reward asking for ``a``, not for some other atom that
    happens to come with it. Requiring every pair (and min above max) makes one contrary
    observation enough to keep ``a`` out. The pair also keeps proposals consistent with the goal's
    other atoms in one respect: both states of a pair were reached at termination, so a candidate
    that cannot hold together with the rest of a terminal state (say a second ``robot-in``) has no
    pair. Nothing is proposed from truncated episodes (never recorded), nor is a goal atom ever
    proposed for removal.

    Args:
        task: the current knowledge.
        log: the log with the terminal states.
        params: the :class:`Revision` (``goal_predicates``, ``min_count``; default ``Revision()``).
            ``params.goals`` is not looked at: this function is the proposal itself.
        predicates: the observed predicates (default: the log's); terminal states are restricted
            to them.
        exclude: atoms never to propose (e.g. goal atoms added by earlier revisions).

    Returns:
        ``{atom: evidence}``: the episodes that ended in the states of its pairs, summed (each
        terminal state is in at most one pair of a given atom).

    Raises:
        ConfigurationError: a goal predicate that is not a predicate of the task.
    """
    params = Revision() if params is None else params
    observed = _predicates(log, predicates)
    observed = None if observed is None else frozenset(observed)
    goal_preds = _goal_predicates(task, observed, params.goal_predicates)
    ends: dict[State, EndStats] = {}
    for z, st in log.ends().items():
        z = restrict(z, observed)
        old = ends.get(z)
        ends[z] = st if old is None else EndStats(old.count + st.count, min(old.min_return, st.min_return),
                                                  max(old.max_return, st.max_return),
                                                  min(old.first_episode, st.first_episode))
    ends = {z: st for z, st in ends.items() if st.count >= params.min_count}
    skip = task.goal | canonical_set(list(exclude))
    pairs: dict[str, list[tuple[State, State]]] = {}
    for upper in ends:
        for a in upper:
            if predicate_of(a) not in goal_preds or a in skip:
                continue
            lower = upper - {a}
            if lower in ends:
                pairs.setdefault(a, []).append((upper, lower))
    out: dict[str, int] = {}
    for a, found in sorted(pairs.items()):
        if not _of_task(task, a):
            continue
        if all(ends[u].min_return > ends[lo].max_return for u, lo in found):
            out[a] = sum(ends[u].count + ends[lo].count for u, lo in found)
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


def revised_task(
    task: Task, add: Iterable[AtomLike] = (), remove: Iterable[AtomLike] = (), goals: Iterable[AtomLike] = ()
) -> Task:
    """The task with static facts added to and removed from its initial state, and goal atoms added, ground again.

    ``add`` and ``remove`` change the initial state and must be static facts (on predicates no
    action changes). ``goals`` are added to the goal (a conjunction, so the revised goal asks for
    them as well); they may be on any predicate of the task, fluent ones included (a goal atom is
    usually fluent, like ``taken(flagb)``). Goal atoms already in the goal change nothing.

    The problem is written out as PDDL (with :func:`problem_text`, to a private temporary folder)
    and read again with the task's reader and domain, so the result is a normal :class:`Task`
    (with its own unified-planning problem) that :func:`~planshape.planning.backends.solve` accepts.

    Raises:
        ConfigurationError: a fact to add or remove is on a predicate some action changes (only static
            facts are revised), uses an unknown predicate or object, or is both added and removed; a goal
            atom uses an unknown predicate or object.
    """
    from planshape.planning.readers import load_task

    add_set, remove_set = canonical_set(list(add)), canonical_set(list(remove))
    goal_set = canonical_set(list(goals))
    changed = _changed_predicates(task.lifted)
    for atom in sorted(add_set | remove_set | goal_set):
        pred, args = parse_atom(atom)
        if pred not in task.predicates or task.predicates[pred] != len(args):
            raise ConfigurationError(f"{atom}: task {task.name} has no predicate {pred}/{len(args)}")
        if pred in changed and atom in add_set | remove_set:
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
        goal=task.lifted.goal | goal_set,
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
        min_count: an unexplained transition must be observed this often before facts are added for it;
            with ``goals``, each terminal state of a pair must be observed this often too (see
            :func:`goal_proposals`).
        goals: whether goal atoms are added where the env's reward says the goal is incomplete
            (:func:`goal_proposals`; off by default, reported apart in ``RevisionEvent.goals_added``).
        goal_predicates: the predicates whose atoms may be added to the goal; ``None``: the predicates
            of the task's goal atoms that are observed. A list is kept as a tuple.
    """

    attempts: int = DEFAULT_ATTEMPTS
    add: bool = True
    remove: bool = True
    max_revisions: int = 10
    min_episodes: int = 1
    min_count: int = 1
    goals: bool = False
    goal_predicates: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        for name in ("attempts", "max_revisions", "min_count"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigurationError(f"Revision.{name} must be a positive int, got {v!r}")
        v = self.min_episodes
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise ConfigurationError(f"Revision.min_episodes must be a non-negative int, got {v!r}")
        if not isinstance(self.goals, bool):
            raise ConfigurationError(f"Revision.goals must be a bool, got {self.goals!r}")
        preds = self.goal_predicates
        if preds is not None:
            # A bare string would be taken letter by letter: refuse it rather than guess.
            if not isinstance(preds, tuple | list) or not preds or not all(
                    isinstance(p, str) and p for p in preds):
                raise ConfigurationError(
                    f"Revision.goal_predicates must be None or a non-empty tuple of predicate names, got {preds!r}")
            object.__setattr__(self, "goal_predicates", tuple(p.lower() for p in preds))

    def earliest(self, history: Sequence[RevisionEvent]) -> int:
        """The first episode after which a revision may be made: ``min_episodes`` after the last one (0 before any)."""
        return history[-1].episode + self.min_episodes if history else 0

    def due(self, history: Sequence[RevisionEvent], episode: int) -> str:
        """Whether a revision may be made at the boundary after ``episode``, given the run's earlier ``history``.

        Returns:
            ``"spent"`` when ``max_revisions`` were made (K), ``"wait"`` within ``min_episodes`` of the last
            one, else ``"now"``. The one rule of :func:`revise`, ``shape_env``'s reviser and the compiled
            engine's :func:`~planshape.experiments.compiled.revise.run_with_revision`.
        """
        if len(history) >= self.max_revisions:
            return "spent"
        return "wait" if episode < self.earliest(history) else "now"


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
        goals_added: atoms added to the goal (goal revision, ``Revision(goals=True)``), apart from the
            static facts of ``added``.
        goal_evidence: for each goal atom added, the episodes that ended in the terminal states of its
            pairs (see :func:`goal_proposals`).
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
    goals_added: frozenset[str] = frozenset()
    goal_evidence: Mapping[str, int] = field(default_factory=dict)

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
    goals_before: Iterable[str] = (),
) -> dict[str, Any]:
    """What :func:`revise` would change, without building a task or replanning.

    Args:
        task: the current knowledge.
        log: the observed transitions.
        plan: the current plan (for :func:`refuted`).
        params: the :class:`Revision` parameters (``add``, ``remove``, ``attempts``, ``min_count``,
            ``goals``, ``goal_predicates``).
        predicates: the observed predicates (default: the log's).
        removed_before: facts removed by earlier revisions (restored when an observed change needs them).
        goals_before: goal atoms added by earlier revisions (never proposed again).

    Returns:
        a dict with ``"add"`` and ``"remove"`` (fact -> evidence count, as in :class:`RevisionEvent`),
        ``"goals"`` (goal atom -> evidence, :func:`goal_proposals`; empty unless ``params.goals``),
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
    goals = goal_proposals(task, log, params, predicates=observed, exclude=goals_before) if params.goals else {}
    return {"add": add, "remove": remove, "goals": goals, "unexplained": unexplained, "ambiguous": ambiguous}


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
    """Revise the task's static facts (and, with ``params.goals``, its goal) from the log, and replan.

    Facts are added for every observed change that the task does not explain but a schema does
    with one set of missing facts (:func:`explain`; seen at least ``params.min_count`` times); facts
    are removed as :func:`refuted` proposes for the plan ``plan``. A fact an earlier event of
    ``history`` removed is restored when an observed change needs it (the removal is undone).
    With ``params.goals``, the atoms :func:`goal_proposals` proposes are added to the goal
    (``goals_added``); a goal atom an earlier event of ``history`` added is not proposed again
    (also when that event's task had no plan and was not taken up). An event may add goal atoms only.
    When the revised task has no plan and the event also adds facts or goal atoms, the removals
    (which rest on weaker evidence: a transition never seen) are left out and the additions made
    alone (the message says which facts were not removed). A revised knowledge an earlier event
    found to have no plan is not tried again: the same evidence would otherwise bring the same
    dead end at every boundary and use up ``max_revisions``. ``None`` is returned when nothing is
    revised.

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
    if episode is None:
        episode = log.last_episode if log.last_episode is not None else 0
    if params.due(history, episode) != "now":
        return None
    # Only the events that were taken up changed the knowledge. A revised knowledge found to have no
    # plan is a dead end: the same evidence would propose it again at every boundary, so it is not
    # tried again (that used up max_revisions before).
    applied = [e for e in history if e.plan is not None]
    removed_before = frozenset().union(*(e.removed for e in applied)) - frozenset().union(
        *(e.restored for e in applied))
    goals_before = frozenset().union(*(e.goals_added for e in history))
    dead = {(e.task.init, e.task.goal) for e in history if e.plan is None}
    found = proposals(task, log, plan, params, predicates=predicates, removed_before=removed_before,
                      goals_before=goals_before)
    add, remove, goals = found["add"], found["remove"], found["goals"]
    if not add and not remove and not goals:
        return None
    added, removed, goals_added = frozenset(add), frozenset(remove), frozenset(goals)
    new_task = revised_task(task, added, removed, goals_added)
    dropped: frozenset[str] = frozenset()
    new_plan: Plan | None = None
    failure = None
    if (new_task.init, new_task.goal) not in dead:
        try:
            new_plan = replan(new_task, planner, timeout, cache=cache)
        except (UnsolvableError, NoPlanFoundError) as exc:
            failure = type(exc).__name__
    if new_plan is None and removed and (added or goals_added):
        # Removals rest on weaker evidence (a transition never seen) than additions (transitions and
        # returns seen): when together they leave no plan, the additions are made alone.
        weaker = revised_task(task, added, (), goals_added)
        if (weaker.init, weaker.goal) not in dead:
            try:
                new_plan = replan(weaker, planner, timeout, cache=cache)
                new_task, dropped, removed = weaker, removed, frozenset()
            except (UnsolvableError, NoPlanFoundError):
                pass
    if new_plan is None and failure is None:
        return None  # only dead ends were proposed
    restored = added & removed_before
    evidence = {**add, **{f: n for f, n in remove.items() if f in removed}}
    parts = []
    if added:
        parts.append(f"added {', '.join(sorted(added))}" + (f" (restored {', '.join(sorted(restored))})"
                                                             if restored else ""))
    if removed:
        parts.append(f"removed {', '.join(sorted(removed))}")
    if goals_added:
        parts.append(f"added to the goal {', '.join(sorted(goals_added))}")
    if dropped:
        parts.append(f"not removed {', '.join(sorted(dropped))} (the task would have no plan)")
    if new_plan is not None:
        message = f"episode {episode}: {'; '.join(parts)}; new plan of {len(new_plan)} step(s) by {planner}"
    else:
        message = (f"episode {episode}: {'; '.join(parts)}; the revised task has no plan ({failure}), "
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
        goals_added=goals_added,
        goal_evidence=dict(goals),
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
    "EndStats",
    "Explanation",
    "Refutation",
    "Revision",
    "RevisionEvent",
    "TransitionLog",
    "explain",
    "goal_proposals",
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
