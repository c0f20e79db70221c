"""The planning task as planshape sees it: a lifted STRIPS schema and its grounding.

Both PDDL readers (unified-planning and tarski) are translated into the same
:class:`LiftedTask`; :func:`ground` turns it into a :class:`Task` with ground actions
whose preconditions and effects are sets of canonical atoms (see :mod:`planshape.atoms`).
Grounding keeps only the actions reachable in the delete relaxation, so two readers that
agree on the lifted task agree on the ground fluents too.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from planshape.atoms import AtomLike, canonical, make_atom, parse_atom, predicate_of
from planshape.errors import PDDLError

# A term is a variable ("?x") or an object name; an atom template is (predicate, terms).
AtomTemplate = tuple[str, tuple[str, ...]]


@dataclass(frozen=True)
class CostSpec:
    """The cost of an action schema: a constant, or a static numeric function of its terms."""

    constant: float = 1.0
    function: str | None = None
    terms: tuple[str, ...] = ()


@dataclass(frozen=True)
class ActionSchema:
    """A lifted STRIPS action: typed parameters, preconditions, add and delete effects.

    ``pre`` are the atoms that must hold, ``pre_neg`` those that must not (``(not (p ?x))``);
    ``distinct`` lists pairs of terms that must differ (``(not (= ?x ?y))``), ``equal`` pairs
    that must be equal (``(= ?x ?y)``).
    """

    name: str
    parameters: tuple[tuple[str, str], ...]
    pre: tuple[AtomTemplate, ...]
    add: tuple[AtomTemplate, ...]
    delete: tuple[AtomTemplate, ...]
    cost: CostSpec = CostSpec()
    distinct: tuple[tuple[str, str], ...] = ()
    equal: tuple[tuple[str, str], ...] = ()
    pre_neg: tuple[AtomTemplate, ...] = ()


@dataclass
class LiftedTask:
    """A typed STRIPS task in reader-independent form (all names lower case)."""

    domain_name: str
    problem_name: str
    type_parents: dict[str, str | None]
    objects: dict[str, str]
    predicates: dict[str, int]
    actions: list[ActionSchema]
    init: frozenset[str]
    goal: frozenset[str]
    numeric_init: dict[tuple[str, tuple[str, ...]], float] = field(default_factory=dict)
    uses_costs: bool = False

    def objects_of(self, type_name: str) -> list[str]:
        """All objects of ``type_name`` or one of its subtypes, sorted."""
        return sorted(o for o, t in self.objects.items() if self.is_subtype(t, type_name))

    def is_subtype(self, t: str | None, ancestor: str) -> bool:
        """Whether type ``t`` is ``ancestor`` or below it."""
        if ancestor == "object":
            return True
        seen = set()
        while t is not None and t not in seen:
            if t == ancestor:
                return True
            seen.add(t)
            t = self.type_parents.get(t)
        return False


@dataclass(frozen=True)
class GroundAction:
    """A ground action; ``name`` is its canonical spelling, e.g. ``move(halla,hallb)``.

    It is applicable in a state holding every atom of ``pre`` and none of ``pre_neg`` (the
    negative preconditions, empty in STRIPS tasks).
    """

    name: str
    schema: str
    args: tuple[str, ...]
    pre: frozenset[str]
    add: frozenset[str]
    delete: frozenset[str]
    cost: float = 1.0
    pre_neg: frozenset[str] = frozenset()

    def applicable(self, state: frozenset[str]) -> bool:
        """Whether every precondition holds in ``state`` (and no negative one)."""
        return self.pre <= state and not (self.pre_neg & state)

    def apply(self, state: frozenset[str]) -> frozenset[str]:
        """The successor state (delete before add, as in STRIPS)."""
        return (state - self.delete) | self.add


@dataclass
class Task:
    """A ground STRIPS task.

    Attributes:
        lifted: the reader-independent lifted task it was ground from.
        reader: ``"up"`` or ``"tarski"``.
        domain_path / problem_path: the files it was read from.
        actions: ground actions reachable in the delete relaxation, by canonical name.
        init: the true atoms of the initial state (static ones included).
        goal: the goal atoms.
        fluents: the atoms some action adds or deletes, the only ones that change.
        static: the true atoms that no action changes (such as ``next-to``).
        up_problem: the unified-planning problem, when the UP reader was used (for UP backends).
    """

    lifted: LiftedTask
    reader: str
    domain_path: str
    problem_path: str
    actions: dict[str, GroundAction]
    init: frozenset[str]
    goal: frozenset[str]
    fluents: frozenset[str]
    static: frozenset[str]
    up_problem: Any = None

    @property
    def name(self) -> str:
        """The problem's name."""
        return self.lifted.problem_name

    @property
    def objects(self) -> dict[str, str]:
        """Objects by name, with their types."""
        return self.lifted.objects

    @property
    def predicates(self) -> dict[str, int]:
        """Predicates by name, with their arity."""
        return self.lifted.predicates

    @property
    def fluent_predicates(self) -> frozenset[str]:
        """Predicates that some action changes."""
        return frozenset(predicate_of(a) for a in self.fluents)

    @property
    def uses_costs(self) -> bool:
        """Whether the task declares action costs (``:action-costs``)."""
        return self.lifted.uses_costs

    def abstract(self, state: Iterable[str]) -> frozenset[str]:
        """The part of a full state that can change: its fluent atoms."""
        return frozenset(state) & self.fluents

    @property
    def init_abstract(self) -> frozenset[str]:
        """The initial state restricted to fluent atoms (z0 of the paper)."""
        return self.init & self.fluents

    def is_goal(self, state: Iterable[str]) -> bool:
        """Whether ``state`` (full or fluent-only; static goals hold by construction) satisfies the goal."""
        state = frozenset(state) | self.static
        return self.goal <= state

    def action(self, name: AtomLike) -> GroundAction:
        """Look up a ground action by name, given as ``move(halla,hallb)`` or a tuple, any case."""
        return self.actions[canonical(name)]

    def applicable(self, state: frozenset[str]) -> list[GroundAction]:
        """The ground actions applicable in a full state, in name order."""
        return [a for a in self.actions.values() if a.applicable(state)]

    def __repr__(self) -> str:
        return (
            f"Task({self.lifted.domain_name}/{self.name}, reader={self.reader}, {len(self.actions)} ground actions, "
            f"{len(self.fluents)} fluents)"
        )


def _instantiate(template: AtomTemplate, binding: Mapping[str, str]) -> str:
    pred, terms = template
    return make_atom(pred, (binding.get(t, t) for t in terms))


def ground(lifted: LiftedTask, *, reader: str, domain_path: str, problem_path: str, up_problem: Any = None) -> Task:
    """Ground a lifted task, keeping the actions reachable in the delete relaxation.

    Static predicates (no action changes them) prune bindings early by joining the
    preconditions with the initial facts, which keeps grounding small on typical tasks.
    Negative preconditions are ignored by the relaxation (it over-approximates what is
    reachable), except static ones, which hold or fail once and for all.
    """
    changed = {t[0] for a in lifted.actions for t in (*a.add, *a.delete)}
    static_facts: dict[str, set[tuple[str, ...]]] = {}
    for atom in lifted.init:
        p, args = parse_atom(atom)
        if p not in changed:
            static_facts.setdefault(p, set()).add(args)

    candidates: list[GroundAction] = []
    for schema in lifted.actions:
        candidates.extend(_ground_schema(lifted, schema, static_facts, changed))

    # Delete-relaxed reachability from the initial state.
    reached = set(lifted.init)
    pending = list(candidates)
    kept: list[GroundAction] = []
    progress = True
    while progress:
        progress = False
        rest = []
        for a in pending:
            if a.pre <= reached:
                kept.append(a)
                new = a.add - reached
                if new:
                    reached |= new
                progress = True
            else:
                rest.append(a)
        pending = rest
    kept = _settle_negative_preconditions(kept, lifted.init)
    actions = {a.name: a for a in sorted(kept, key=lambda a: a.name)}
    fluents = frozenset(itertools.chain.from_iterable((a.add | a.delete) for a in actions.values()))
    # Fluents that can never become true and are not true initially carry no information.
    fluents = frozenset(f for f in fluents if f in reached)
    static = frozenset(a for a in lifted.init if a not in fluents)
    return Task(
        lifted=lifted,
        reader=reader,
        domain_path=str(domain_path),
        problem_path=str(problem_path),
        actions=actions,
        init=frozenset(lifted.init),
        goal=frozenset(lifted.goal),
        fluents=fluents,
        static=static,
        up_problem=up_problem,
    )


def _settle_negative_preconditions(actions: list[GroundAction], init: frozenset[str]) -> list[GroundAction]:
    """Settle the negative preconditions on atoms that no action changes.

    An action whose negative precondition is such an atom, true initially (it holds forever), is
    dropped; such atoms false initially are left out of ``pre_neg``.

    Afterwards every negative precondition is a fluent atom, so that a search encoding only the
    fluents (as :mod:`planshape.planning.search` does) checks all of them. Dropping an action can
    make more atoms static, hence the loop.
    """
    if not any(a.pre_neg for a in actions):
        return actions
    while True:
        changed = set(itertools.chain.from_iterable((a.add | a.delete) for a in actions))
        forever = init - changed
        kept = [a for a in actions if not (a.pre_neg & forever)]
        if len(kept) == len(actions):
            break
        actions = kept
    return [a if a.pre_neg <= changed else dataclasses.replace(a, pre_neg=a.pre_neg & changed) for a in actions]


def _ground_schema(
    lifted: LiftedTask, schema: ActionSchema, static_facts: dict[str, set[tuple[str, ...]]], changed: set[str]
) -> Iterable[GroundAction]:
    params = [p for p, _ in schema.parameters]
    domains = {p: lifted.objects_of(t) for p, t in schema.parameters}
    static_pre = [t for t in schema.pre if t[0] not in changed]
    # Bind parameters by joining static preconditions first (most constraining), then the rest by type.
    static_pre.sort(key=lambda t: len(static_facts.get(t[0], ())))

    def extend(binding: dict[str, str], k: int) -> Iterable[dict[str, str]]:
        if k == len(static_pre):
            free = [p for p in params if p not in binding]
            for values in itertools.product(*(domains[p] for p in free)):
                yield {**binding, **dict(zip(free, values))}
            return
        pred, terms = static_pre[k]
        for fact in static_facts.get(pred, ()):
            if len(fact) != len(terms):
                continue
            new = dict(binding)
            ok = True
            for term, value in zip(terms, fact):
                if term.startswith("?"):
                    if term in new:
                        if new[term] != value:
                            ok = False
                            break
                    elif value in domains.get(term, ()):
                        new[term] = value
                    else:
                        ok = False
                        break
                elif term != value:
                    ok = False
                    break
            if ok:
                yield from extend(new, k + 1)

    init = lifted.init
    for binding in extend({}, 0):
        if any(binding.get(x, x) == binding.get(y, y) for x, y in schema.distinct):
            continue
        if any(binding.get(x, x) != binding.get(y, y) for x, y in schema.equal):
            continue
        args = tuple(binding[p] for p in params)
        pre_neg = frozenset(_instantiate(t, binding) for t in schema.pre_neg)
        # A static atom that holds initially holds forever: the action is never applicable.
        if any(predicate_of(a) not in changed and a in init for a in pre_neg):
            continue
        pre_neg = frozenset(a for a in pre_neg if predicate_of(a) in changed)
        pre = frozenset(_instantiate(t, binding) for t in schema.pre)
        add = frozenset(_instantiate(t, binding) for t in schema.add)
        delete = frozenset(_instantiate(t, binding) for t in schema.delete) - add
        if schema.cost.function is not None:
            key = (schema.cost.function, tuple(binding.get(t, t) for t in schema.cost.terms))
            if key not in lifted.numeric_init:
                raise PDDLError(
                    f"action {schema.name}{args}: cost ({key[0]} {' '.join(key[1])}) has no value in :init",
                    path=None,
                )
            cost = float(lifted.numeric_init[key])
        else:
            cost = float(schema.cost.constant)
        yield GroundAction(make_atom(schema.name, args), schema.name, args, pre, add, delete, cost, pre_neg)
