"""Breadth-first search over a ground task, on bitsets (optimal in plan length).

Used by the ``bfs`` backend (:mod:`planshape.planning.bfs`) and by the abstract-MDP enumeration: states are Python
ints whose bits are the task's fluent atoms, so successor generation is a few integer
operations per action.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass

from planshape.errors import PlannerTimeoutError, StateLimitError, UnsolvableError
from planshape.planning.task import GroundAction, Task


@dataclass(frozen=True)
class BitTask:
    """A ground task encoded on bitsets over its fluent atoms."""

    atoms: tuple[str, ...]
    index: dict[str, int]
    actions: tuple[GroundAction, ...]
    pre: tuple[int, ...]
    add: tuple[int, ...]
    delete: tuple[int, ...]
    init: int
    goal: int
    goal_possible: bool
    #: Negative preconditions (atoms that must not hold), one bitset per action; empty: none anywhere.
    pre_neg: tuple[int, ...] = ()

    def encode(self, atoms: Iterable[str]) -> int:
        """The bitset of a set of fluent atoms (other atoms are ignored)."""
        bits = 0
        for a in atoms:
            i = self.index.get(a)
            if i is not None:
                bits |= 1 << i
        return bits

    def decode(self, bits: int) -> frozenset[str]:
        """The fluent atoms of a bitset."""
        out = []
        i = 0
        while bits:
            if bits & 1:
                out.append(self.atoms[i])
            bits >>= 1
            i += 1
        return frozenset(out)

    def successors(self, state: int) -> Iterable[tuple[int, int]]:
        """``(action index, successor)`` pairs of the applicable actions."""
        pre, add, delete, neg = self.pre, self.add, self.delete, self.pre_neg
        if neg:
            for k in range(len(pre)):
                p = pre[k]
                if state & p == p and not state & neg[k]:
                    yield k, (state & ~delete[k]) | add[k]
            return
        for k in range(len(pre)):
            p = pre[k]
            if state & p == p:
                yield k, (state & ~delete[k]) | add[k]

    def is_goal(self, state: int) -> bool:
        """Whether a bitset state satisfies the goal."""
        return self.goal_possible and state & self.goal == self.goal


def _out_of_time(what: str, timeout: float | None, detail: str) -> PlannerTimeoutError:
    return PlannerTimeoutError(
        f"breadth-first search ran out of time {what} after {timeout:g} s ({detail}); "
        "raise the timeout or use fast-downward"
    )


def encode_task(
    task: Task, actions: Iterable[GroundAction] | None = None, *, timeout: float | None = None
) -> BitTask:
    """Encode ``task`` (or a subset of its actions) on bitsets over its fluent atoms.

    Raises:
        PlannerTimeoutError: ``timeout`` seconds passed first (tasks with millions of ground actions).
    """
    deadline = None if timeout is None else time.perf_counter() + timeout
    atoms = tuple(sorted(task.fluents))
    index = {a: i for i, a in enumerate(atoms)}
    chosen = []
    for n, a in enumerate(actions if actions is not None else task.actions.values()):
        if deadline is not None and n % 4096 == 0 and time.perf_counter() > deadline:
            raise _out_of_time("encoding the task", timeout, f"{n} of {len(task.actions)} ground actions encoded")
        # Static preconditions hold or fail once and for all.
        if (a.pre - task.fluents) <= task.static:
            chosen.append(a)

    def bits(s: Iterable[str]) -> int:
        return sum(1 << index[x] for x in s if x in index)

    # A negative precondition on an atom no action changes was settled at grounding (the action dropped or
    # the atom left out), so every one left is a fluent atom and has a bit.
    neg = tuple(bits(getattr(a, "pre_neg", ())) for a in chosen)
    return BitTask(
        atoms=atoms,
        index=index,
        actions=tuple(chosen),
        pre=tuple(bits(a.pre) for a in chosen),
        add=tuple(bits(a.add) for a in chosen),
        delete=tuple(bits(a.delete) for a in chosen),
        init=bits(task.init),
        goal=bits(task.goal),
        goal_possible=(task.goal - task.fluents) <= task.static,
        pre_neg=neg if any(neg) else (),
    )


def breadth_first_plan(bt: BitTask, *, timeout: float | None = None, max_states: int | None = None) -> list[int]:
    """A shortest plan (action indices) by breadth-first search.

    Raises:
        UnsolvableError: the reachable state space holds no goal state.
        PlannerTimeoutError: ``timeout`` seconds passed first.
        StateLimitError: more than ``max_states`` states were seen first.
    """
    deadline = None if timeout is None else time.perf_counter() + timeout
    parent: dict[int, tuple[int, int] | None] = {bt.init: None}
    queue = deque([bt.init])
    expanded = 0
    # An expansion tests every action: look at the clock about every 100,000 action tests, so that a
    # task with many ground actions does not overrun its time-out by thousands of expansions.
    check_every = max(1, 100_000 // max(1, len(bt.pre)))
    goal_state = bt.init if bt.is_goal(bt.init) else None
    while queue and goal_state is None:
        state = queue.popleft()
        expanded += 1
        if deadline is not None and expanded % check_every == 1 % check_every and time.perf_counter() > deadline:
            raise _out_of_time("searching", timeout, f"{len(parent)} states seen")
        if max_states is not None and len(parent) > max_states:
            raise StateLimitError(
                f"breadth-first search passed its limit of {max_states} states before reaching the goal; "
                "raise max_states or use fast-downward"
            )
        for k, succ in bt.successors(state):
            if succ not in parent:
                parent[succ] = (state, k)
                if bt.is_goal(succ):
                    goal_state = succ
                    break
                queue.append(succ)
    if goal_state is None:
        raise UnsolvableError(
            f"the task is unsolvable: breadth-first search explored all {len(parent)} reachable states "
            "and none satisfies the goal; check the goal and the initial state"
        )
    steps = []
    node = goal_state
    while parent[node] is not None:
        prev, k = parent[node]
        steps.append(k)
        node = prev
    steps.reverse()
    return steps
