"""Environments: the flag-collection maze and its pairs of world and knowledge.

Importing this package registers the gymnasium ids of :data:`PAIRS` (idempotently),
e.g. ``gymnasium.make("planshape/FlagMaze-v0")``.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from planshape.envs.maze_map import (
    ACTION_DELTAS,
    ACTION_NAMES,
    N_ACTIONS,
    FlagMap,
    MapError,
    builtin_map_names,
    load_map,
    parse_map,
)
from planshape.envs.pairs import PAIRS, Pair, get_pair

#: Steps after which gymnasium's TimeLimit truncates an episode; a safeguard only.
MAX_EPISODE_STEPS = 10_000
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


def __getattr__(name: str) -> Any:
    # The environment module pulls in planshape.wrappers; importing it lazily keeps
    # ``import planshape.envs`` (and gymnasium registration) free of import cycles.
    if name in ("FlagMazeEnv", "flag_maze_abstraction", "render_ansi", "FLAG_REWARD"):
        from planshape.envs import flag_maze

        return getattr(flag_maze, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "ACTION_DELTAS",
    "ACTION_NAMES",
    "ENTRY_POINT",
    "FLAG_REWARD",
    "MAX_EPISODE_STEPS",
    "N_ACTIONS",
    "PAIRS",
    "FlagMap",
    "FlagMazeEnv",
    "MapError",
    "Pair",
    "builtin_map_names",
    "flag_maze_abstraction",
    "get_pair",
    "load_map",
    "parse_map",
    "register_envs",
    "render_ansi",
]
