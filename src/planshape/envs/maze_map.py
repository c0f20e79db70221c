"""Flag-maze maps: the readable text format, its parser, and the precomputed transition arrays.

A map is read once into a :class:`FlagMap`, which holds the numpy arrays that *every*
consumer of the maze uses (the gymnasium environment's ``step``, the compiled engine,
the tests' searches), so there is a single model of the walls and doors.

The file format (documented again at the top of every shipped map)::

    area A roomA            # legend: grid character -> area name (a PDDL object)
    grid                    # one line per row, one character per cell
    AAAAAABBBBBBBEEEEE
    ...
    end
    door 3,4 4,4            # an opening between two orthogonally adjacent cells
    flag A 0,5 [flagA]      # letter, cell, optional PDDL object name
    start 5,4
    goal 11,1

Walls: none inside an area; one on every edge between two areas except at the doors;
the border is a wall.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from planshape.errors import ConfigurationError
from planshape.resources import domains_path

#: The eight king moves, in the fixed order of the action indices 0..7.
ACTION_NAMES: tuple[str, ...] = ("N", "NE", "E", "SE", "S", "SW", "W", "NW")
#: ``(d_row, d_col)`` of each action; row 0 is the top of the map, so north is ``-1``.
ACTION_DELTAS: tuple[tuple[int, int], ...] = ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))
N_ACTIONS = len(ACTION_NAMES)
#: Reward per flag carried into the goal cell (Section IV of the paper).
FLAG_REWARD = 100.0
#: The maximum return of the paper's maze: all six flags brought to the goal.
MAX_RETURN = 6 * FLAG_REWARD
#: Steps after which an episode is truncated. The paper names no limit: this is planshape's
#: safeguard against endless episodes (gymnasium's TimeLimit on the registered ids, and the
#: compiled engine's cap); an episode that hits it is truncated, not terminal.
MAX_EPISODE_STEPS = 10_000

MAP_SUFFIX = ".map"


class MapError(ConfigurationError):
    """A map file is malformed; the message names the file and the 1-based line.

    Attributes:
        path: the file at fault (or ``"<string>"`` for text parsed directly).
        line: 1-based line number, or ``None`` when the fault is not on one line.
    """

    def __init__(self, message: str, *, path: str, line: int | None = None) -> None:
        self.path = path
        self.line = line
        where = path if line is None else f"{path}:{line}"
        super().__init__(f"{where}: {message}")


@dataclass(frozen=True)
class FlagSpec:
    """One flag of a map: its letter (used in pictures), cell and PDDL object name."""

    letter: str
    position: tuple[int, int]
    name: str


@dataclass(frozen=True, eq=False)
class FlagMap:
    """A parsed flag maze with the precomputed arrays of its deterministic dynamics.

    Cells are numbered ``cell = row * cols + col``. Flags are indexed in sorted letter
    order (flag ``i`` is bit ``i`` of a flag mask).

    Attributes:
        source: the file the map was read from (or ``"<string>"``).
        rows, cols: the grid size.
        area_grid: tuple of row strings, one legend character per cell.
        area_chars: the legend character of each area, legend order.
        area_labels: area names as written in the file (e.g. ``"roomB"``), legend order.
        area_names: canonical (lower-case) area names, same order (e.g. ``"roomb"``).
        doors: each door as a sorted pair of ``(row, col)`` cells.
        flags: the flags in index order.
        start, goal: ``(row, col)`` of the start and goal.
        next_cell: int32 ``[n_cells, 8]``, the cell after each action (itself if blocked).
        flag_of_cell: int32 ``[n_cells]``, the flag index on that cell or ``-1``.
        area_of_cell: int32 ``[n_cells]``, index into ``area_names``.
    """

    source: str
    rows: int
    cols: int
    area_grid: tuple[str, ...]
    area_chars: tuple[str, ...]
    area_labels: tuple[str, ...]
    doors: tuple[tuple[tuple[int, int], tuple[int, int]], ...]
    flags: tuple[FlagSpec, ...]
    start: tuple[int, int]
    goal: tuple[int, int]
    area_names: tuple[str, ...] = field(init=False)
    next_cell: np.ndarray = field(init=False, repr=False)
    flag_of_cell: np.ndarray = field(init=False, repr=False)
    area_of_cell: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        # frozen dataclass: derived fields are set once here, through object.__setattr__.
        set_ = object.__setattr__
        set_(self, "area_names", tuple(a.lower() for a in self.area_labels))
        set_(self, "_legend_index", {ch: i for i, ch in enumerate(self.area_chars)})
        set_(self, "_door_set", frozenset((min(a, b), max(a, b)) for a, b in self.doors))
        area_of_cell = np.empty(self.n_cells, dtype=np.int32)
        for r, row in enumerate(self.area_grid):
            for c, ch in enumerate(row):
                area_of_cell[r * self.cols + c] = self._legend_index[ch]  # type: ignore[attr-defined]
        flag_of_cell = np.full(self.n_cells, -1, dtype=np.int32)
        for i, f in enumerate(self.flags):
            flag_of_cell[self.cell(*f.position)] = i
        next_cell = np.empty((self.n_cells, N_ACTIONS), dtype=np.int32)
        for r in range(self.rows):
            for c in range(self.cols):
                here = r * self.cols + c
                for a, (dr, dc) in enumerate(ACTION_DELTAS):
                    if self._move_open((r, c), dr, dc):
                        next_cell[here, a] = (r + dr) * self.cols + (c + dc)
                    else:
                        next_cell[here, a] = here
        for arr in (area_of_cell, flag_of_cell, next_cell):
            arr.setflags(write=False)
        set_(self, "area_of_cell", area_of_cell)
        set_(self, "flag_of_cell", flag_of_cell)
        set_(self, "next_cell", next_cell)

    # --- geometry -------------------------------------------------------------------

    @property
    def n_cells(self) -> int:
        """Number of cells, ``rows * cols``."""
        return self.rows * self.cols

    @property
    def n_flags(self) -> int:
        """Number of flags."""
        return len(self.flags)

    @property
    def max_return(self) -> float:
        """The best return an episode can get on this map: every flag brought to the goal."""
        return FLAG_REWARD * self.n_flags

    @property
    def flag_names(self) -> tuple[str, ...]:
        """Canonical (lower-case) PDDL names of the flags, in index order (``"flaga"``...)."""
        return tuple(f.name.lower() for f in self.flags)

    @property
    def flag_labels(self) -> tuple[str, ...]:
        """PDDL names of the flags as written (``"flagA"``...), in index order."""
        return tuple(f.name for f in self.flags)

    @property
    def start_cell(self) -> int:
        """Cell index of the start."""
        return self.cell(*self.start)

    @property
    def goal_cell(self) -> int:
        """Cell index of the goal."""
        return self.cell(*self.goal)

    def cell(self, row: int, col: int) -> int:
        """Cell index of ``(row, col)``."""
        return row * self.cols + col

    def position(self, cell: int) -> tuple[int, int]:
        """``(row, col)`` of a cell index."""
        return divmod(int(cell), self.cols)

    def area_at(self, row: int, col: int) -> str:
        """Area name (as written in the file) of a cell."""
        return self.area_labels[self._legend_index[self.area_grid[row][col]]]  # type: ignore[attr-defined]

    def _inside(self, r: int, c: int) -> bool:
        return 0 <= r < self.rows and 0 <= c < self.cols

    def edge_open(self, a: tuple[int, int], b: tuple[int, int]) -> bool:
        """Whether an orthogonal step between adjacent cells ``a`` and ``b`` is free of walls."""
        if not (self._inside(*a) and self._inside(*b)):
            return False
        if self.area_grid[a[0]][a[1]] == self.area_grid[b[0]][b[1]]:
            return True
        return (min(a, b), max(a, b)) in self._door_set  # type: ignore[attr-defined]

    def _move_open(self, here: tuple[int, int], dr: int, dc: int) -> bool:
        r, c = here
        if dr == 0 or dc == 0:
            return self.edge_open(here, (r + dr, c + dc))
        # A diagonal needs both L-shaped routes open: no corner cutting, no diagonal
        # squeeze through a one-cell door.
        target = (r + dr, c + dc)
        via_row, via_col = (r + dr, c), (r, c + dc)
        return (
            self.edge_open(here, via_row)
            and self.edge_open(via_row, target)
            and self.edge_open(here, via_col)
            and self.edge_open(via_col, target)
        )

    def area_adjacency(self) -> frozenset[tuple[str, str]]:
        """Ordered pairs of canonical area names joined by a move of the maze (both directions)."""
        pairs = set()
        for cell in range(self.n_cells):
            a = self.area_names[self.area_of_cell[cell]]
            for nxt in self.next_cell[cell]:
                b = self.area_names[self.area_of_cell[nxt]]
                if a != b:
                    pairs.add((a, b))
        return frozenset(pairs)


def _parse_cell(token: str, err: Callable[[str], MapError]) -> tuple[int, int]:
    try:
        r, c = token.split(",")
        return int(r), int(c)
    except ValueError:
        raise err(f"expected a cell as 'row,col', got {token!r}") from None


def parse_map(text: str, source: str = "<string>") -> FlagMap:
    """Parse map text into a :class:`FlagMap`.

    Args:
        text: the contents of a map file.
        source: the file name used in error messages.

    Raises:
        MapError: naming ``source`` and the line, when the text is malformed.
    """
    legend: dict[str, str] = {}
    legend_line: dict[str, int] = {}
    grid: list[str] = []
    grid_lines: list[int] = []
    doors: list[tuple[tuple[int, int], tuple[int, int], int]] = []
    flags: list[tuple[FlagSpec, int]] = []
    start: tuple[tuple[int, int], int] | None = None
    goal: tuple[tuple[int, int], int] | None = None
    in_grid = False
    grid_seen = False

    for lineno, raw in enumerate(text.splitlines(), start=1):

        def err(msg: str, _lineno: int = lineno) -> MapError:
            return MapError(msg, path=source, line=_lineno)

        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if in_grid:
            if line == "end":
                in_grid = False
                continue
            if " " in line:
                raise err(
                    f"a grid row holds one character per cell and no spaces, got {line!r} "
                    "(is the 'end' line of the grid missing?)"
                )
            grid.append(line)
            grid_lines.append(lineno)
            continue
        words = line.split()
        key, args = words[0].lower(), words[1:]
        if key == "area":
            if len(args) != 2 or len(args[0]) != 1:
                raise err(f"expected 'area <char> <name>', got {line!r}")
            ch, name = args
            if ch in legend:
                raise err(f"area character {ch!r} already defined on line {legend_line[ch]}")
            if name.lower() in (n.lower() for n in legend.values()):
                raise err(f"area name {name!r} defined twice")
            legend[ch], legend_line[ch] = name, lineno
        elif key == "grid":
            if args:
                raise err(f"'grid' takes no arguments, got {line!r}")
            if grid_seen:
                raise err("a second 'grid' block")
            in_grid = grid_seen = True
        elif key == "door":
            if len(args) != 2:
                raise err(f"expected 'door <r>,<c> <r>,<c>', got {line!r}")
            a, b = _parse_cell(args[0], err), _parse_cell(args[1], err)
            doors.append((min(a, b), max(a, b), lineno))
        elif key == "flag":
            if len(args) not in (2, 3) or len(args[0]) != 1 or not args[0].isalpha():
                raise err(f"expected 'flag <letter> <r>,<c> [pddl-name]', got {line!r}")
            letter = args[0].upper()
            name = args[2] if len(args) == 3 else f"flag{letter}"
            flags.append((FlagSpec(letter, _parse_cell(args[1], err), name), lineno))
        elif key in ("start", "goal"):
            if len(args) != 1:
                raise err(f"expected '{key} <r>,<c>', got {line!r}")
            value = (_parse_cell(args[0], err), lineno)
            if (start if key == "start" else goal) is not None:
                raise err(f"'{key}' given twice")
            if key == "start":
                start = value
            else:
                goal = value
        else:
            raise err(f"unknown directive {words[0]!r} (expected area, grid, door, flag, start or goal)")

    def err_at(msg: str, lineno: int | None = None) -> MapError:
        return MapError(msg, path=source, line=lineno)

    if in_grid:
        raise err_at("the 'grid' block is not closed by 'end'")
    if not grid:
        raise err_at("no 'grid' block")
    if not legend:
        raise err_at("no 'area' legend lines")
    cols = len(grid[0])
    for row, lineno in zip(grid, grid_lines):
        if len(row) != cols:
            raise err_at(f"grid row has {len(row)} cells, the first row has {cols}", lineno)
        for ch in row:
            if ch not in legend:
                raise err_at(f"grid character {ch!r} is not in the area legend {sorted(legend)}", lineno)
    rows = len(grid)
    used = {ch for row in grid for ch in row}
    for ch in legend:
        if ch not in used:
            raise err_at(f"area {legend[ch]!r} ({ch!r}) has no cell in the grid", legend_line[ch])

    def check_cell(p: tuple[int, int], lineno: int) -> None:
        if not (0 <= p[0] < rows and 0 <= p[1] < cols):
            raise err_at(f"cell {p[0]},{p[1]} is outside the {rows}x{cols} grid", lineno)

    seen_doors: set = set()
    for a, b, lineno in doors:
        check_cell(a, lineno)
        check_cell(b, lineno)
        if abs(a[0] - b[0]) + abs(a[1] - b[1]) != 1:
            raise err_at(f"door cells {a} and {b} are not orthogonally adjacent", lineno)
        if grid[a[0]][a[1]] == grid[b[0]][b[1]]:
            raise err_at(f"door cells {a} and {b} are in the same area (no wall to open)", lineno)
        if (a, b) in seen_doors:
            raise err_at(f"door {a}-{b} given twice", lineno)
        seen_doors.add((a, b))
    letters: dict[str, int] = {}
    cells: dict[tuple[int, int], int] = {}
    for f, lineno in flags:
        check_cell(f.position, lineno)
        if f.letter in letters:
            raise err_at(f"flag {f.letter} already defined on line {letters[f.letter]}", lineno)
        if f.position in cells:
            raise err_at(f"two flags on cell {f.position}", lineno)
        letters[f.letter], cells[f.position] = lineno, lineno
    if start is None:
        raise err_at("no 'start' line")
    if goal is None:
        raise err_at("no 'goal' line")
    check_cell(*start)
    check_cell(*goal)
    if goal[0] in cells:
        raise err_at("the goal cell holds a flag", goal[1])
    if start[0] == goal[0]:
        raise err_at("the start cell is the goal cell", start[1])

    chars = tuple(legend)
    return FlagMap(
        source=source,
        rows=rows,
        cols=cols,
        area_grid=tuple(grid),
        area_chars=chars,
        area_labels=tuple(legend[ch] for ch in chars),
        doors=tuple(sorted((a, b) for a, b, _ in doors)),
        flags=tuple(sorted((f for f, _ in flags), key=lambda f: f.letter)),
        start=start[0],
        goal=goal[0],
    )


def builtin_map_names() -> tuple[str, ...]:
    """Names of the maps shipped in ``domains/flag_maze/`` (file names without ``.map``)."""
    folder = domains_path("flag_maze")
    return tuple(sorted(p.stem for p in folder.glob(f"*{MAP_SUFFIX}")))


def resolve_map_path(map_name: str | os.PathLike) -> Path:
    """The file of a built-in map name (``"correct"``) or of a map path.

    Raises:
        ConfigurationError: when the name is neither a built-in map nor an existing file.
    """
    if isinstance(map_name, os.PathLike) or (isinstance(map_name, str) and (os.sep in map_name or "/" in map_name)):
        path = Path(map_name)
        if not path.is_file():
            raise ConfigurationError(f"map file {str(map_name)!r} does not exist")
        return path
    if not isinstance(map_name, str):
        raise ConfigurationError(
            f"map_name must be a built-in map name, a path or a FlagMap, got {type(map_name).__name__}: {map_name!r}"
        )
    name = map_name[: -len(MAP_SUFFIX)] if map_name.endswith(MAP_SUFFIX) else map_name
    path = domains_path(f"flag_maze/{name}{MAP_SUFFIX}")
    if path.is_file():
        return path
    local = Path(map_name)
    if map_name.endswith(MAP_SUFFIX) and local.is_file():
        return local
    raise ConfigurationError(
        f"unknown map {map_name!r}; built-in maps: {', '.join(builtin_map_names())} (or give a path to a .map file)"
    )


_CACHE: dict[str, FlagMap] = {}


def load_map(map_name: str | os.PathLike | FlagMap) -> FlagMap:
    """Load a built-in map by name (``"correct"``, ``"plan-too-long"``, ``"merged-hall"``) or a map file.

    Maps are immutable and cached by file path and modification time.

    Raises:
        ConfigurationError: unknown name or missing file.
        MapError: the file is malformed (the message names file and line).
    """
    if isinstance(map_name, FlagMap):
        return map_name
    path = resolve_map_path(map_name)
    key = f"{path.resolve()}@{path.stat().st_mtime_ns}"
    if key not in _CACHE:
        _CACHE[key] = parse_map(path.read_text(encoding="utf-8"), source=str(path))
    return _CACHE[key]


__all__ = [
    "ACTION_DELTAS",
    "ACTION_NAMES",
    "N_ACTIONS",
    "FlagMap",
    "FlagSpec",
    "MapError",
    "builtin_map_names",
    "load_map",
    "parse_map",
    "resolve_map_path",
]
