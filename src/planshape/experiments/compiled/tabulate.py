"""Tabulate a potential object over every abstract id, for the compiled engine.

The engine (:mod:`planshape.experiments.compiled.engine`) does not know about atoms: it sees the
Fig. 1 plan term as a table ``plan_step[z]`` and the static part as ``static_phi[z]``, over
abstract ids ``z = area_index * 2**n_flags + flagmask``. :func:`tabulate` enumerates every
id, builds the atom set ``{robot-in(area)} ∪ {taken(flag_i) : bit i set}`` the
flag-maze abstraction would report (:func:`planshape.envs.flag_maze.abstract_state`, the
one definition of f_abs), and asks the potential object.

Plan step values: the engine's Fig. 1 uses the table entry itself as the value of a plan
state. With the default ``step_values`` (0, 1, ..., n) that entry is the step index; with
custom integer-valued ``step_values`` (e.g. a cost-aware plan measured in low-level steps)
the entry is ``int(step_values[step])``, which keeps Fig. 1's last/Max comparisons
identical because they only compare values. Non-integer step values cannot be
represented and raise :class:`~planshape.errors.ConfigurationError`.

Levels (``build_potential(..., offset=c)``, an
:class:`~planshape.potentials.base.OffsetPotential`): the constant term goes into
``static_phi``, c on every id. The engine's Φ is ``plan_weight * value + static_phi[z]``, a sum,
so a plan term and the offset add exactly as they do in the Python potential (Fig. 1's
``last``/``Max`` bookkeeping reads the plan term's own values, never the offset); a terminal
state's Φ, offset included, is 0 in F when ``zero_terminal`` is set, as in
:class:`~planshape.wrappers.ShapeReward`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from planshape.envs.flag_maze import abstract_state
from planshape.envs.maze_map import load_map
from planshape.errors import ConfigurationError
from planshape.experiments.compiled.engine import Shaping, World
from planshape.potentials import PlanPotential, Potential, WeightedSum
from planshape.potentials.base import ConstantPotential


def abstract_atoms(area_names: tuple[str, ...], flag_names: tuple[str, ...]) -> list[frozenset[str]]:
    """The atom set of every abstract id, in id order.

    Args:
        area_names: area names by area index (lower case, e.g. ``"halla"``).
        flag_names: flag names by bit (``"flaga"`` is bit 0).

    Returns:
        ``out[area * 2**n_flags + mask]`` = ``{robot-in(area)} ∪ {taken(flag_i)}``.
    """
    n = len(flag_names)
    return [
        abstract_state(area, [flag_names[i] for i in range(n) if mask >> i & 1])
        for area in area_names
        for mask in range(1 << n)
    ]


def _terms(potential: Potential) -> list[tuple[float, Potential]]:
    # Flatten nested weighted sums into (weight, leaf) pairs.
    if isinstance(potential, WeightedSum):
        out = []
        for w, p in potential.terms:
            out.extend((w * w2, p2) for w2, p2 in _terms(p))
        return out
    return [(1.0, potential)]


def _names(world_or_map: Any) -> tuple[tuple[str, ...], tuple[str, ...]]:
    areas = getattr(world_or_map, "area_names", None)
    flags = getattr(world_or_map, "flag_names", None)
    if areas is None or flags is None:
        raise ConfigurationError(
            "tabulate needs area_names and flag_names (pass a FlagMap from planshape.envs.load_map or a FlagMazeEnv)"
        )
    return tuple(str(a).lower() for a in areas), tuple(str(f).lower() for f in flags)


def tabulate(
    potential: Potential | None,
    world_or_map: Any,
    gamma: float,
    zero_terminal: bool = True,
) -> Shaping:
    """The engine tables of ``potential`` over the abstract ids of a flag-maze world.

    Args:
        potential: a potential (PlanPotential / MDPPathPotential, static potentials such as
            MDPPotential, MDPVIPotential or GoalCountPotential, a WeightedSum of those, or any of
            them with an offset); ``None`` for no shaping.
        world_or_map: a :class:`~planshape.envs.FlagMap` (or anything with ``area_names`` and
            ``flag_names``, e.g. the env's unwrapped base).
        gamma: the shaping discount.
        zero_terminal: ``Phi`` of a terminal state is 0 in ``F``.

    Returns:
        An :class:`~planshape.experiments.compiled.engine.Shaping`; for ``None`` one with no plan term
        and zero static potential.

    Raises:
        ConfigurationError: more than one plan term, non-integer plan step values, or a
            potential kind that cannot be tabulated.
    """
    areas, flags = _names(world_or_map)
    n_abstract = len(areas) << len(flags)
    if potential is None:
        return Shaping(plan_step=None, plan_weight=0.0, gamma=gamma, zero_terminal=zero_terminal)
    zs = abstract_atoms(areas, flags)
    static = np.zeros(n_abstract, dtype=np.float64)
    plan_step: np.ndarray | None = None
    plan_weight = 0.0
    strict = False
    for w, term in _terms(potential):
        if isinstance(term, PlanPotential):
            if plan_step is not None:
                raise ConfigurationError("the engine supports at most one plan (Fig. 1) term per potential")
            values = np.asarray(term.step_values, dtype=np.float64)
            if not np.all(values == np.round(values)):
                raise ConfigurationError("plan step_values must be integer-valued to be tabulated for the engine")
            plan_step = np.full(n_abstract, -1, dtype=np.int32)
            for i, z in enumerate(zs):
                step = term.step_of(z)
                if step is not None:
                    plan_step[i] = int(values[step])
            plan_weight = float(w) * float(term.scale)
            strict = bool(term.strict)
        elif isinstance(term, ConstantPotential):
            static += float(w) * term.value  # a level: the same on every id
        elif term.is_static:
            static += float(w) * np.array([term(z) for z in zs], dtype=np.float64)
        else:
            raise ConfigurationError(f"cannot tabulate the non-static potential {term!r}")
    return Shaping(
        plan_step=plan_step,
        plan_weight=plan_weight if plan_step is not None else 0.0,
        strict=strict,
        static_phi=static,
        gamma=gamma,
        zero_terminal=zero_terminal,
    )


def world_of(map_name: str, max_episode_steps: int | None = None) -> World:
    """The engine :class:`World` of a built-in map."""
    return World.from_env(load_map(map_name), max_episode_steps=max_episode_steps)


__all__ = ["abstract_atoms", "tabulate", "world_of"]
