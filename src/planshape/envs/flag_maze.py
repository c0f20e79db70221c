"""The flag-collection maze of Grzes & Kudenko (Section IV) as a gymnasium environment.

The agent makes king moves on a grid of areas separated by walls with doors, collects
flags by entering their cells, and the episode ends when it enters the goal cell, with
reward ``100 * (number of flags taken)`` there and ``0`` on every other step.

Observation: ``Discrete(n_cells * 2**n_flags)``; ``obs = cell * 2**n_flags + flagmask``,
``cell = row * cols + col``, flag bit ``i`` for flag ``i`` in sorted letter order.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from planshape.abstraction import Abstraction
from planshape.atoms import make_atom
from planshape.envs.maze_map import ACTION_DELTAS, ACTION_NAMES, FLAG_REWARD, N_ACTIONS, FlagMap, load_map
from planshape.errors import ConfigurationError

# Area colours of the rgb_array picture, cycled when a map has more areas.
_PALETTE = np.array(
    [
        (222, 235, 247),
        (254, 230, 206),
        (229, 245, 224),
        (239, 237, 245),
        (255, 255, 204),
        (253, 224, 239),
        (224, 243, 248),
        (240, 240, 240),
    ],
    dtype=np.uint8,
)
_WALL = np.array((30, 30, 30), dtype=np.uint8)
_DOOR = np.array((255, 255, 255), dtype=np.uint8)
_FLAG = np.array((230, 160, 0), dtype=np.uint8)
_GOAL = np.array((0, 150, 60), dtype=np.uint8)
_AGENT = np.array((220, 20, 20), dtype=np.uint8)
_CELL_PX = 12


class FlagMazeEnv(gym.Env):
    """The flag-collection maze; deterministic, tabular observations.

    Args:
        map_name: a built-in map (``"correct"``, ``"plan-too-long"``, ``"merged-hall"``),
            a path to a ``.map`` file, or a :class:`~planshape.envs.maze_map.FlagMap`.
        render_mode: ``None``, ``"ansi"`` or ``"rgb_array"``.

    Attributes:
        map: the parsed map.
        next_cell, flag_of_cell, area_of_cell: the map's transition arrays (see
            :class:`~planshape.envs.maze_map.FlagMap`); ``step`` uses exactly these.
        start_cell, goal_cell, n_flags, flag_names, area_names: as on the map
            (names canonical lower case).
        cell, flagmask: the current state.

    Raises:
        ConfigurationError: unknown map name, missing file or bad render mode.
        MapError: a malformed map file.
    """

    metadata = {"render_modes": ["ansi", "rgb_array"], "render_fps": 4}

    def __init__(self, map_name: str | os.PathLike | FlagMap = "correct", render_mode: str | None = None) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigurationError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        self.map = load_map(map_name)
        self.render_mode = render_mode
        m = self.map
        self.next_cell = m.next_cell
        self.flag_of_cell = m.flag_of_cell
        self.area_of_cell = m.area_of_cell
        self.start_cell = m.start_cell
        self.goal_cell = m.goal_cell
        self.n_flags = m.n_flags
        self.flag_names = m.flag_names
        self.area_names = m.area_names
        self.n_cells = m.n_cells
        self.observation_space = spaces.Discrete(m.n_cells << m.n_flags)
        self.action_space = spaces.Discrete(N_ACTIONS)

        # step() is the hot path of the Python learners: numpy scalar indexing costs
        # far more than list indexing, so it reads list copies of the same arrays.
        self._next = self.next_cell.tolist()
        self._flag_bit = [0 if f < 0 else 1 << int(f) for f in self.flag_of_cell]
        self._shift = m.n_flags
        self._goal = m.goal_cell
        self._positions = [m.position(c) for c in range(m.n_cells)]
        self._area_label = [m.area_labels[a] for a in self.area_of_cell.tolist()]
        labels = m.flag_labels
        self._flags_of_mask = [
            tuple(sorted(labels[i] for i in range(m.n_flags) if mask >> i & 1)) for mask in range(1 << m.n_flags)
        ]
        self._goal_reward = [FLAG_REWARD * bin(mask).count("1") for mask in range(1 << m.n_flags)]
        self._background: np.ndarray | None = None

        self.cell = self.start_cell
        self.flagmask = self._flag_bit[self.start_cell]

    # --- encoding -------------------------------------------------------------------

    def encode(self, cell: int, flagmask: int) -> int:
        """Observation index of ``(cell, flagmask)``."""
        return (int(cell) << self._shift) | int(flagmask)

    def decode(self, observation: int) -> tuple[int, int]:
        """``(cell, flagmask)`` of an observation index."""
        observation = int(observation)
        return observation >> self._shift, observation & ((1 << self._shift) - 1)

    def info_of(self, observation: int) -> dict[str, Any]:
        """The ``info`` dict the environment reports with this observation."""
        cell, mask = self.decode(observation)
        return {"position": self._positions[cell], "area": self._area_label[cell], "flags": self._flags_of_mask[mask]}

    # --- gymnasium API ----------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[int, dict[str, Any]]:
        """Put the agent on the start cell with no flags (except one lying on the start)."""
        super().reset(seed=seed)
        self.cell = self.start_cell
        self.flagmask = self._flag_bit[self.start_cell]
        return (self.cell << self._shift) | self.flagmask, self._info()

    def step(self, action: int) -> tuple[int, SupportsFloat, bool, bool, dict[str, Any]]:
        """Apply one king move (see :data:`ACTION_NAMES`); a blocked move leaves the agent in place."""
        if not 0 <= action < N_ACTIONS:
            raise ConfigurationError(f"action must be an integer in 0..{N_ACTIONS - 1}, got {action!r}")
        cell = self._next[self.cell][action]
        mask = self.flagmask | self._flag_bit[cell]
        self.cell, self.flagmask = cell, mask
        if cell == self._goal:
            reward, terminated = self._goal_reward[mask], True
        else:
            reward, terminated = 0.0, False
        return (
            (cell << self._shift) | mask,
            reward,
            terminated,
            False,
            {"position": self._positions[cell], "area": self._area_label[cell], "flags": self._flags_of_mask[mask]},
        )

    def _info(self) -> dict[str, Any]:
        return {
            "position": self._positions[self.cell],
            "area": self._area_label[self.cell],
            "flags": self._flags_of_mask[self.flagmask],
        }

    # --- rendering --------------------------------------------------------------------

    def render(self) -> str | np.ndarray | None:
        """The current picture in the env's ``render_mode`` (``None`` when it has none)."""
        if self.render_mode == "ansi":
            return render_ansi(self.map, self.cell, self.flagmask)
        if self.render_mode == "rgb_array":
            return self._render_rgb()
        return None

    def _render_rgb(self) -> np.ndarray:
        m, s = self.map, _CELL_PX
        if self._background is None:
            self._background = _draw_background(m)
        img = self._background.copy()
        for i, f in enumerate(m.flags):
            if not self.flagmask >> i & 1:
                r, c = f.position
                img[r * s + 4 : r * s + s - 3, c * s + 4 : c * s + s - 3] = _FLAG
        r, c = m.position(self.cell)
        img[r * s + 3 : r * s + s - 2, c * s + 3 : c * s + s - 2] = _AGENT
        return img


def _draw_background(m: FlagMap) -> np.ndarray:
    s = _CELL_PX
    h, w = m.rows * s + 1, m.cols * s + 1
    img = np.empty((h, w, 3), dtype=np.uint8)
    colours = _PALETTE[m.area_of_cell.reshape(m.rows, m.cols) % len(_PALETTE)]
    img[: m.rows * s, : m.cols * s] = np.repeat(np.repeat(colours, s, axis=0), s, axis=1)
    img[-1, :], img[:, -1] = _WALL, _WALL
    door_set = set(m.doors)
    for r in range(m.rows):
        for c in range(m.cols):
            y, x = r * s, c * s
            # the north and west edge of every cell; the border counts as a wall
            for other, line in (
                ((r - 1, c), (slice(y, y + 1), slice(x, x + s + 1))),
                ((r, c - 1), (slice(y, y + s + 1), slice(x, x + 1))),
            ):
                if not m.edge_open((r, c), other):
                    img[line] = _WALL
                elif (min((r, c), other), max((r, c), other)) in door_set:
                    img[line] = _DOOR
    gr, gc = m.goal
    y, x = gr * s, gc * s
    img[y + 2 : y + s - 1, x + 2 : x + 3] = _GOAL
    img[y + 2 : y + s - 1, x + s - 2 : x + s - 1] = _GOAL
    img[y + 2 : y + 3, x + 2 : x + s - 1] = _GOAL
    img[y + s - 2 : y + s - 1, x + 2 : x + s - 1] = _GOAL
    return img


def render_ansi(m: FlagMap, cell: int | None = None, flagmask: int = 0) -> str:
    """The text picture of a map: walls ``|`` and ``-``, doors open, ``S``/``G`` start and goal.

    Flags not yet taken are upper-case letters, taken ones lower-case; the agent is ``@``.

    Args:
        m: the map.
        cell: the agent's cell, or ``None`` to draw no agent.
        flagmask: the flags taken.
    """
    chars = [["."] * m.cols for _ in range(m.rows)]
    chars[m.start[0]][m.start[1]] = "S"
    chars[m.goal[0]][m.goal[1]] = "G"
    for i, f in enumerate(m.flags):
        chars[f.position[0]][f.position[1]] = f.letter.lower() if flagmask >> i & 1 else f.letter
    if cell is not None:
        r, c = m.position(cell)
        chars[r][c] = "@"
    lines = ["    " + " ".join(str(c % 10) for c in range(m.cols))]
    for r in range(m.rows):
        lines.append(
            "   +" + "".join(("-" if not m.edge_open((r - 1, c), (r, c)) else " ") + "+" for c in range(m.cols))
        )
        row = f"{r:2d} |"
        for c in range(m.cols):
            row += chars[r][c] + (" " if m.edge_open((r, c), (r, c + 1)) else "|")
        lines.append(row)
    lines.append("   +" + "-+" * m.cols)
    return "\n".join(lines) + "\n"


#: The predicates of the paper's f_abs for the flag maze (Section VI-B).
ABSTRACT_PREDICATES: tuple[str, ...] = ("robot-in", "taken")


def abstract_state(area: str, flags: Iterable[str]) -> frozenset[str]:
    """The abstract state of the flag maze: ``{robot-in(area)} ∪ {taken(f) : f in flags}``.

    This is the one definition of the paper's f_abs for this family (Section VI-B): the
    env's :data:`flag_maze_abstraction`, the compiled engine's tables and the cost-aware
    plans all build their atom sets with it.

    Args:
        area: the area the robot is in (any case, e.g. ``"roomB"``).
        flags: the flags taken so far (any case).
    """
    return frozenset([make_atom("robot-in", (area,)), *(make_atom("taken", (f,)) for f in flags)])


def _flag_maze_atoms(observation: Any, info: Mapping[str, Any]) -> frozenset[str]:
    return abstract_state(info["area"], info["flags"])


#: The paper's f_abs for this family: :func:`abstract_state` of the ``area`` and ``flags`` the env reports.
flag_maze_abstraction = Abstraction(_flag_maze_atoms, predicates=ABSTRACT_PREDICATES, name="flag_maze_abstraction")


__all__ = [
    "ABSTRACT_PREDICATES",
    "ACTION_DELTAS",
    "ACTION_NAMES",
    "FLAG_REWARD",
    "FlagMazeEnv",
    "abstract_state",
    "flag_maze_abstraction",
    "render_ansi",
]
