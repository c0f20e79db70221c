"""Breadth-first search over a ground task, on bitsets (optimal in plan length).

Used by the ``tarski-bfs`` backend and by the abstract-MDP enumeration: states are Python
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
        pre, add, delete = self.pre, self.add, self.delete
        for k in range(len(pre)):
            p = pre[k]
            if state & p == p:
                yield k, (state & ~delete[k]) | add[k]

    def is_goal(self, state: int) -> bool:
        """Whether a bitset state satisfies the goal."""
        return self.goal_possible and state & self.goal == self.goal


def encode_task(task: Task, actions: Iterable[GroundAction] | None = None) -> BitTask:
    """Encode ``task`` (or a subset of its actions) on bitsets over its fluent atoms."""
    atoms = tuple(sorted(task.fluents))
    index = {a: i for i, a in enumerate(atoms)}
    chosen = []
    for a in actions if actions is not None else task.actions.values():
        # Static preconditions hold or fail once and for all.
        if (a.pre - task.fluents) <= task.static:
            chosen.append(a)

    def bits(s: Iterable[str]) -> int:
        return sum(1 << index[x] for x in s if x in index)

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
    goal_state = bt.init if bt.is_goal(bt.init) else None
    while queue and goal_state is None:
        state = queue.popleft()
        expanded += 1
        if deadline is not None and expanded % 512 == 1 and time.perf_counter() > deadline:
            raise PlannerTimeoutError(
                f"breadth-first search ran out of time after {timeout:g} s ({len(parent)} states seen); "
                "raise the timeout or use fast-downward"
            )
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
