"""Environments: the flag-collection maze, its pairs of world and knowledge, and its tooling.

Importing this package registers the gymnasium ids of :data:`PAIRS` (idempotently),
e.g. ``gymnasium.make("planshape/FlagMaze-v0")``.

Modules: :mod:`~planshape.envs.maze_map` (maps and the maze's facts),
:mod:`~planshape.envs.flag_maze` (the gymnasium env and its abstraction),
:mod:`~planshape.envs.pairs` (the paper's world/knowledge pairs),
:mod:`~planshape.envs.routes` (flag orders and low-level route costs),
:mod:`~planshape.envs.flag_costs` (cost-aware PDDL and plans from a map),
:mod:`~planshape.envs.generate` (random flag problems), :mod:`~planshape.envs.draw` (pictures of a
maze's plan route and Φ per cell) and :mod:`~planshape.envs.taxi`
(gymnasium's Taxi-v4: its abstraction and the problem of each episode).
"""

from __future__ import annotations

import gymnasium as gym

from planshape.envs.flag_maze import (
    ABSTRACT_PREDICATES,
    FlagMazeEnv,
    abstract_state,
    flag_maze_abstraction,
    render_ansi,
)
from planshape.envs.maze_map import (
    ACTION_DELTAS,
    ACTION_NAMES,
    FLAG_REWARD,
    MAX_EPISODE_STEPS,
    MAX_RETURN,
    N_ACTIONS,
    FlagMap,
    MapError,
    builtin_map_names,
    load_map,
    parse_map,
)
from planshape.envs.pairs import PAIRS, Pair, get_pair
from planshape.envs.taxi import taxi_abstraction, taxi_domain_path, taxi_problem, taxi_problems

ENTRY_POINT = "planshape.envs.flag_maze:FlagMazeEnv"


def register_envs() -> None:
    """Register one gymnasium id per pair (ids already registered are left alone)."""
    for pair in PAIRS.values():
        if pair.env_id in gym.registry:
            continue
        gym.register(
            id=pair.env_id,
            entry_point=ENTRY_POINT,
            max_episode_steps=MAX_EPISODE_STEPS,
            kwargs={"map_name": pair.map_name},
        )


register_envs()


__all__ = [
    "ABSTRACT_PREDICATES",
    "ACTION_DELTAS",
    "ACTION_NAMES",
    "ENTRY_POINT",
    "FLAG_REWARD",
    "MAX_EPISODE_STEPS",
    "MAX_RETURN",
    "N_ACTIONS",
    "PAIRS",
    "FlagMap",
    "FlagMazeEnv",
    "MapError",
    "Pair",
    "abstract_state",
    "builtin_map_names",
    "flag_maze_abstraction",
    "get_pair",
    "load_map",
    "parse_map",
    "register_envs",
    "render_ansi",
    "taxi_abstraction",
    "taxi_domain_path",
    "taxi_problem",
    "taxi_problems",
]
