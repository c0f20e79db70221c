"""Low-level routes through a flag maze: flag orders, and the fewest steps that take them.

The maze's costs live here, next to the maze: a plan is optimal at the abstract level
(fewest MOVE/TAKE actions), but what it commits the agent to in the world is the length
of the shortest low-level route that takes the flags in the plan's order. Every function
searches the map's own ``next_cell`` array (breadth-first over ``(cell, flags taken)``),
the same arrays the environment steps with.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

from planshape.envs.maze_map import FlagMap, load_map
from planshape.envs.pairs import get_pair
from planshape.errors import ConfigurationError
from planshape.planning.plan import Plan


def flag_order(plan: Plan | Sequence[str]) -> list[str]:
    """The flags in the order a plan takes them (from its ``take(flag,...)`` actions).

    Args:
        plan: a plan, or its canonical action strings (``"take(flagc,roomc)"``).

    Returns:
        Canonical flag names, e.g. ``["flagc", "flage", ...]``; empty when nothing is taken.
    """
    actions = plan.actions if isinstance(plan, Plan) else plan
    return [a[len("take(") :].split(",")[0].rstrip(")") for a in actions if a.startswith("take(")]


def flag_label(flag: str) -> str:
    """The paper's letter of a flag (``"flagc"`` -> ``"C"``); other names are kept as they are."""
    return flag[4:].upper() if flag.startswith("flag") and len(flag) > 4 else flag


def optimal_route_cost(fmap: FlagMap) -> int:
    """Fewest low-level steps from the start to the goal with every flag taken."""
    return _route_bfs(fmap, None)


def flag_order_cost(fmap: FlagMap, order: Sequence[str]) -> int:
    """Fewest low-level steps taking the flags exactly in ``order`` (canonical names), then the goal.

    Entering a flag's cell takes it, so a route may not pass an unvisited later flag early.

    Raises:
        ConfigurationError: an unknown flag, an order that does not name every flag once, or
            no route that takes them in that order.
    """
    index = {n: i for i, n in enumerate(fmap.flag_names)}
    try:
        seq = [index[f.lower()] for f in order]
    except KeyError as exc:
        raise ConfigurationError(f"unknown flag {exc.args[0]!r}; the map has {', '.join(fmap.flag_names)}") from None
    if sorted(seq) != list(range(fmap.n_flags)):
        raise ConfigurationError(f"the order must name every flag once, got {list(order)}")
    return _route_bfs(fmap, seq)


def pair_route_costs(pair_name: str) -> tuple[int, int]:
    """``(plan route, optimum)``: low-level steps of a pair's fixed plan's flag order, and of the best route.

    Used for the wrong-sequence pair (Section VII-B4), whose given plan is valid at the
    abstract level but long in the merged-hall world.

    Raises:
        ConfigurationError: the pair has no fixed plan file.
    """
    from planshape.planning import load_task, read_plan
    from planshape.resources import pddl_path

    pair = get_pair(pair_name)
    if pair.plan_file is None:
        raise ConfigurationError(f"pair {pair_name!r} has no fixed plan file")
    task = load_task(pddl_path(pair.domain), pddl_path(pair.problem))
    plan = read_plan(task, pddl_path(pair.plan_file))
    fmap = load_map(pair.map_name)
    return flag_order_cost(fmap, flag_order(plan)), optimal_route_cost(fmap)


def _route_bfs(fmap: FlagMap, seq: list[int] | None) -> int:
    # State (cell, k): with an order, k = flags of the order taken so far; without, a flag mask.
    nc, foc = fmap.next_cell, fmap.flag_of_cell
    n, full = fmap.n_flags, (1 << fmap.n_flags) - 1

    def enter(k: int, cell: int) -> int | None:
        f = int(foc[cell])
        if f < 0:
            return k
        if seq is None:
            return k | (1 << f)
        if f in seq[:k]:
            return k
        return k + 1 if seq[k] == f else None

    done = full if seq is None else n
    k0 = enter(0, fmap.start_cell)
    if k0 is None:
        raise ConfigurationError("the start cell holds a flag that is not first in the order")
    start = (fmap.start_cell, k0)
    dist = {start: 0}
    queue = deque([start])
    while queue:
        c, k = queue.popleft()
        for d in nc[c]:
            d = int(d)
            k2 = enter(k, d)
            if k2 is None:
                continue
            if d == fmap.goal_cell:
                if k2 == done:
                    return dist[(c, k)] + 1
                continue  # entering the goal early ends the episode
            if (d, k2) not in dist:
                dist[(d, k2)] = dist[(c, k)] + 1
                queue.append((d, k2))
    how = " in that order" if seq else ""
    raise ConfigurationError(f"no low-level route takes every flag{how} and ends at the goal")


__all__ = ["flag_label", "flag_order", "flag_order_cost", "optimal_route_cost", "pair_route_costs"]
