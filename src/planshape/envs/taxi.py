"""Gymnasium's Taxi-v4 as planning knowledge: the abstraction and the problem of each episode.

Taxi-v4 draws a new passenger stand and destination (and taxi cell) at every reset, so one
problem file describes one start case out of 300: shaping every episode with its plan
misleads the learner. :func:`taxi_problem` reads the episode's first observation and returns
its own problem, for :class:`~planshape.potentials.EpisodePotential` (or
``shape_env(env, TAXI_DOMAIN, taxi_problem, ...)``).

The knowledge (``pddl/taxi/domain.pddl``) has one object per cell, ``c<row><col>`` with row 0
at the top as in gymnasium's map; ``road`` joins the cells the taxi can drive between (read
from gymnasium's own map, walls left out), ``stand`` marks R, G, Y and B. The abstraction
reports where the taxi is and where the passenger is (at a stand, or ``in-taxi``); the
destination is not part of the abstract state, it is the goal of the episode's problem.
Plans are then the shortest routes, and Fig. 1's potential counts the steps along them.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from gymnasium.envs.toy_text.taxi import MAP

from planshape.abstraction import Abstraction
from planshape.errors import ConfigurationError
from planshape.planning.readers import ProblemSpec
from planshape.resources import pddl_path

#: The grid's size (rows, columns).
ROWS, COLS = 5, 5
#: The four stands (R, G, Y, B) as (row, col), in gymnasium's order (``TaxiEnv.locs``).
STANDS: tuple[tuple[int, int], ...] = ((0, 0), (0, 4), (4, 0), (4, 3))
STAND_NAMES = ("R", "G", "Y", "B")
#: The passenger index that means "in the taxi".
IN_TAXI = 4
#: The number of Taxi-v4 observations.
N_STATES = ROWS * COLS * 5 * 4
#: The predicates :data:`taxi_abstraction` reports.
TAXI_PREDICATES = frozenset({"taxi-at", "passenger-at", "in-taxi"})
#: The knowledge's domain file, relative to the shipped ``pddl/`` folder.
TAXI_DOMAIN_FILE = "taxi/domain.pddl"
#: The example problem file (one start case), relative to ``pddl/``.
TAXI_PROBLEM_FILE = "taxi/problem.pddl"
#: The PDDL name of the domain.
TAXI_DOMAIN_NAME = "taxi"


def taxi_domain_path() -> Path:
    """The shipped Taxi domain file (also inside an installed wheel)."""
    return pddl_path(TAXI_DOMAIN_FILE)


def cell_name(row: int, col: int) -> str:
    """The PDDL object of a cell, ``c<row><col>``."""
    return f"c{row}{col}"


def decode(observation: Any) -> tuple[int, int, int, int]:
    """``(taxi_row, taxi_col, passenger, destination)`` of a Taxi-v4 observation.

    The same arithmetic as ``TaxiEnv.decode`` (state = ((row·5 + col)·5 + passenger)·4 + destination),
    without needing the env; ``passenger`` is a stand index 0-3 or :data:`IN_TAXI`.

    Raises:
        ConfigurationError: not an integer observation in [0, 500).
    """
    bad = f"a Taxi-v4 observation is an integer in [0, {N_STATES}), got {observation!r}"
    try:
        i = int(observation)
    except (TypeError, ValueError):
        raise ConfigurationError(bad) from None
    if isinstance(observation, bool) or i != observation or not 0 <= i < N_STATES:
        raise ConfigurationError(bad)
    i, destination = divmod(i, 4)
    i, passenger = divmod(i, 5)
    row, col = divmod(i, COLS)
    return row, col, passenger, destination


def roads() -> tuple[tuple[str, str], ...]:
    """Every (from, to) pair of neighbouring cells the taxi can drive between, read from gymnasium's map.

    North and south are open inside the grid; east and west are open where the map shows ``:``
    between the cells, exactly as ``TaxiEnv`` decides its moves.
    """
    out = []
    for r in range(ROWS):
        for c in range(COLS):
            if r > 0:
                out.append((cell_name(r, c), cell_name(r - 1, c)))
            if r < ROWS - 1:
                out.append((cell_name(r, c), cell_name(r + 1, c)))
            if c < COLS - 1 and MAP[1 + r][2 * c + 2] == ":":
                out.append((cell_name(r, c), cell_name(r, c + 1)))
            if c > 0 and MAP[1 + r][2 * c] == ":":
                out.append((cell_name(r, c), cell_name(r, c - 1)))
    return tuple(sorted(out))


def _passenger_atom(passenger: int) -> str:
    if passenger == IN_TAXI:
        return "in-taxi()"
    return f"passenger-at({cell_name(*STANDS[passenger])})"


def taxi_atoms(observation: Any, info: Mapping[str, Any]) -> list[str]:
    """f_abs of Taxi-v4: ``taxi-at(cell)`` and ``passenger-at(stand)`` or ``in-taxi()``."""
    row, col, passenger, _ = decode(observation)
    return [f"taxi-at({cell_name(row, col)})", _passenger_atom(passenger)]


#: The abstraction of Taxi-v4 (picklable, for vector-env workers).
taxi_abstraction = Abstraction(taxi_atoms, predicates=TAXI_PREDICATES, name="taxi")


def taxi_problem_spec(row: int, col: int, passenger: int, destination: int, *, name: str | None = None) -> ProblemSpec:
    """The problem of one start case: taxi at (row, col), passenger at a stand (or in the taxi), its destination.

    Args:
        row: the taxi's row (0 at the top).
        col: the taxi's column (0 at the left).
        passenger: the passenger's stand index 0-3 (R, G, Y, B), or :data:`IN_TAXI`.
        destination: the destination's stand index 0-3.
        name: the problem's PDDL name (default ``taxi-<row><col>-<passenger>-<destination>``).

    Raises:
        ConfigurationError: a value out of range, or a passenger already at its destination.
    """
    for what, value, top in (("row", row, ROWS), ("col", col, COLS), ("passenger", passenger, 5),
                             ("destination", destination, 4)):
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < top:
            raise ConfigurationError(f"{what} must be an integer in [0, {top}), got {value!r}")
    if passenger == destination:
        raise ConfigurationError(
            f"the passenger is already at its destination {STAND_NAMES[destination]} (an episode's end, not a start)"
        )
    objects = {cell_name(r, c): "cell" for r in range(ROWS) for c in range(COLS)}
    init = [f"road({a},{b})" for a, b in roads()]
    init += [f"stand({cell_name(*s)})" for s in STANDS]
    init += [f"taxi-at({cell_name(row, col)})", _passenger_atom(passenger)]
    goal = [f"passenger-at({cell_name(*STANDS[destination])})"]
    return ProblemSpec(objects, init, goal, name=name or f"taxi-{row}{col}-{passenger}-{destination}")


def taxi_problem(observation: Any, info: Mapping[str, Any]) -> ProblemSpec:
    """The problem of the episode that starts with ``observation`` (a problem function for episode shaping)."""
    return taxi_problem_spec(*decode(observation))


def taxi_problems() -> list[ProblemSpec]:
    """The problems of every start case Taxi-v4 draws: 25 taxi cells × 4 stands × 3 other destinations.

    For ``EpisodePotential.precompute`` / ``prepare_shaping(..., precompute=taxi_problems())``.
    """
    return [taxi_problem_spec(r, c, p, d) for r in range(ROWS) for c in range(COLS)
            for p in range(4) for d in range(4) if p != d]


__all__ = [
    "COLS",
    "IN_TAXI",
    "N_STATES",
    "ROWS",
    "STANDS",
    "STAND_NAMES",
    "TAXI_DOMAIN_FILE",
    "TAXI_DOMAIN_NAME",
    "TAXI_PREDICATES",
    "TAXI_PROBLEM_FILE",
    "cell_name",
    "decode",
    "roads",
    "taxi_abstraction",
    "taxi_atoms",
    "taxi_domain_path",
    "taxi_problem",
    "taxi_problem_spec",
    "taxi_problems",
]
