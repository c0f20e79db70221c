"""Pictures of what the knowledge says about a flag maze: the map, the plan's route, and Φ per cell.

:func:`potential_grid` is the data of the heatmap (Φ of the abstract state of every cell, given
the flags already taken); :func:`draw_maze` draws it over the map (walls, doors, areas, flags,
start and goal) with the plan's route through the areas as arrows between area centres, in plan
order. The figure is matplotlib's, drawn with the Agg backend, imported only when a picture is
asked for (``import planshape`` stays light); :func:`save_png` writes it atomically.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from planshape.atoms import parse_atom
from planshape.envs.flag_maze import abstract_state
from planshape.envs.maze_map import FlagMap
from planshape.errors import ConfigurationError
from planshape.planning.plan import Plan
from planshape.potentials import OffsetPotential, PlanPotential, Potential, WeightedSum
from planshape.potentials.draw import pyplot, save_png

if TYPE_CHECKING:  # pragma: no cover - types only
    from matplotlib.figure import Figure

#: Area colours (light, so that the heatmap and the labels read over them), cycled.
AREA_COLOURS = ("#deebf7", "#fee6ce", "#e5f5e0", "#efedf5", "#ffffcc", "#fde0ef", "#e0f3f8", "#f0f0f0")


def check_flags(fmap: FlagMap, flags: Iterable[str]) -> tuple[str, ...]:
    """Canonical names of ``flags``, each a letter (``"A"``) or a PDDL name (``"flagA"``), any case.

    Raises:
        ConfigurationError: a flag the map does not have (the message lists the map's flags).
    """
    by_key: dict[str, str] = {}
    for f in fmap.flags:
        by_key[f.letter.lower()] = f.name.lower()
        by_key[f.name.lower()] = f.name.lower()
    out: list[str] = []
    for given in flags:
        key = str(given).strip().lower()
        if key not in by_key:
            valid = ", ".join(f.letter for f in fmap.flags)
            raise ConfigurationError(f"unknown flag {given!r}; the map's flags are {valid} (or flagA, ...)")
        if by_key[key] not in out:
            out.append(by_key[key])
    return tuple(out)


def _plan_terms(potential: Potential) -> list[PlanPotential]:
    # The Fig. 1 terms of a potential (a plan term may sit in a sum or under an offset).
    if isinstance(potential, PlanPotential):
        return [potential]
    if isinstance(potential, WeightedSum | OffsetPotential):
        return [t for _, p in potential.terms for t in _plan_terms(p)]
    return []


def cell_state(fmap: FlagMap, cell: int, flags: Iterable[str] = ()) -> frozenset[str]:
    """The abstract state of the agent on ``cell`` having taken ``flags``; entering a flag's cell takes it."""
    taken = set(flags)
    f = int(fmap.flag_of_cell[cell])
    if f >= 0:
        taken.add(fmap.flag_names[f])
    return abstract_state(fmap.area_names[int(fmap.area_of_cell[cell])], sorted(taken))


def potential_of(potential: Potential, z: frozenset[str]) -> float:
    """Φ(z) as a picture shows it: NaN off the plan of a Fig. 1 term, else Φ(z) with no memory.

    Off the plan, Fig. 1 gives a state the value of the last plan state the agent came from
    (``last``/``Max``), which depends on the history, not on z: there is no one number to draw.
    A potential without memory (``is_static``) is called as it is.
    """
    for term in _plan_terms(potential):
        if not term.strict and term.step_of(z) is None:
            return float("nan")
    if not potential.is_static:
        potential.reset_memory()
    value = float(potential(z))
    if not potential.is_static:
        potential.reset_memory()
    return value


def potential_grid(fmap: FlagMap, potential: Potential, flags: Iterable[str] = ()) -> np.ndarray:
    """Φ of every cell's abstract state (:func:`cell_state`), as a ``rows x cols`` array.

    Args:
        fmap: the map.
        potential: the potential (built with the abstraction's predicates, e.g.
            :data:`~planshape.envs.flag_maze.ABSTRACT_PREDICATES`).
        flags: the flags already taken (canonical names; see :func:`check_flags`).

    Returns:
        ``grid[row, col]`` = :func:`potential_of` the cell's state: NaN where a Fig. 1 term has
        no value of its own (off the plan).
    """
    taken = tuple(flags)
    values = [potential_of(potential, cell_state(fmap, c, taken)) for c in range(fmap.n_cells)]
    return np.array(values, dtype=np.float64).reshape(fmap.rows, fmap.cols)


def plan_areas(plan: Plan | Sequence[Iterable[str]], fmap: FlagMap | None = None) -> list[str]:
    """The areas the plan's trajectory visits, in order (``robot-in`` of each state, repeats merged).

    Args:
        plan: a plan, or its trajectory of abstract states.
        fmap: when given, check that every area is one of the map's.

    Raises:
        ConfigurationError: a state with no ``robot-in`` atom, or an area the map lacks.
    """
    states = plan.states if isinstance(plan, Plan) else plan
    out: list[str] = []
    for i, z in enumerate(states):
        rooms = [parse_atom(a)[1][0] for a in z if parse_atom(a)[0] == "robot-in"]
        if len(rooms) != 1:
            raise ConfigurationError(f"plan state {i} has {len(rooms)} robot-in atoms; a flag-maze plan has one")
        if fmap is not None and rooms[0] not in fmap.area_names:
            raise ConfigurationError(
                f"the plan visits {rooms[0]!r}, which is not an area of the map {fmap.source} "
                f"(its areas: {', '.join(fmap.area_names)})"
            )
        if not out or out[-1] != rooms[0]:
            out.append(rooms[0])
    return out


def area_centres(fmap: FlagMap) -> dict[str, tuple[float, float]]:
    """``(x, y)`` = (column, row) of each area's cell nearest its mean cell (inside the area, convex or not)."""
    out = {}
    cells = np.arange(fmap.n_cells)
    rows, cols = cells // fmap.cols, cells % fmap.cols
    for i, name in enumerate(fmap.area_names):
        mine = fmap.area_of_cell == i
        r, c = rows[mine], cols[mine]
        k = int(np.argmin((r - r.mean()) ** 2 + (c - c.mean()) ** 2))
        out[name] = (float(c[k]), float(r[k]))
    return out


def _walls(fmap: FlagMap) -> tuple[list, list]:
    # Segments (in cell-edge coordinates) of the walls between areas, and of the doors.
    walls, doors = [], []
    door_set = set(fmap.doors)
    for r in range(fmap.rows):
        for c in range(fmap.cols):
            for other, seg in (((r, c + 1), [(c + 0.5, r - 0.5), (c + 0.5, r + 0.5)]),
                               ((r + 1, c), [(c - 0.5, r + 0.5), (c + 0.5, r + 0.5)])):
                if other[0] >= fmap.rows or other[1] >= fmap.cols:
                    continue
                if (min((r, c), other), max((r, c), other)) in door_set:
                    doors.append(seg)
                elif not fmap.edge_open((r, c), other):
                    walls.append(seg)
    return walls, doors


def draw_maze(
    fmap: FlagMap,
    *,
    potential: Potential | None = None,
    flags: Iterable[str] = (),
    plan: Plan | None = None,
    title: str | None = None,
) -> Figure:
    """The map with the plan's route through the areas and a heatmap of Φ.

    Args:
        fmap: the map (walls, doors, areas coloured and named, flags, start ``S``, goal ``G``).
        potential: draw Φ of every cell (:func:`potential_grid`) as a heatmap with a colour bar;
            cells where Φ has no value of its own (NaN) keep their area's colour.
        flags: flags already taken (canonical names): the heatmap's condition; they are drawn in
            lower case, struck out.
        plan: draw its route (:func:`plan_areas`) as numbered arrows between area centres.
        title: the figure's title.

    Returns:
        The figure; its first axes hold the heatmap as their only image (``ax.images[0]``,
        whose array is the grid), so callers can check what was drawn.

    Raises:
        ConfigurationError: the plan visits an area the map lacks.
    """
    from matplotlib.collections import LineCollection
    from matplotlib.colors import ListedColormap

    plt = pyplot()
    taken = tuple(flags)
    route = plan_areas(plan, fmap) if plan is not None else []
    width = max(6.0, fmap.cols * 0.45 + (2.0 if potential is not None else 0.5))
    fig, ax = plt.subplots(figsize=(width, max(3.5, fmap.rows * 0.45 + 1.0)))
    area_idx = fmap.area_of_cell.reshape(fmap.rows, fmap.cols)
    n_areas = len(fmap.area_names)
    colours = ListedColormap([AREA_COLOURS[i % len(AREA_COLOURS)] for i in range(n_areas)])
    extent = (-0.5, fmap.cols - 0.5, fmap.rows - 0.5, -0.5)
    # The areas as a background that is not an image, so ax.images holds the heatmap only.
    ax.pcolormesh(np.arange(fmap.cols + 1) - 0.5, np.arange(fmap.rows + 1) - 0.5, area_idx, cmap=colours,
                  vmin=-0.5, vmax=n_areas - 0.5, shading="flat")
    if potential is not None:
        grid = potential_grid(fmap, potential, taken)
        masked = np.ma.masked_invalid(grid)
        im = ax.imshow(masked, cmap="viridis", alpha=0.85, extent=extent, origin="upper", interpolation="nearest",
                       zorder=1.5)  # over the areas (a QuadMesh, zorder 1), under the walls and labels
        im.set_array(grid)  # the plotted data is the grid itself (NaN cells stay transparent)
        if not np.isnan(grid).all():  # a colour bar of no values would show a made-up range
            bar = fig.colorbar(im, ax=ax, fraction=0.04, pad=0.02)
            bar.set_label(f"Φ ({getattr(potential, 'name', type(potential).__name__)})")
        if np.isnan(grid).all():
            note = "no cell is on the plan with these flags taken: Fig. 1 carries the last plan value everywhere"
        else:
            note = "uncoloured: off the plan (Fig. 1 carries the last plan value there)"
        if np.isnan(grid).any():
            ax.text(0.0, -0.04, note, transform=ax.transAxes, fontsize=7, va="top")
    walls, doors = _walls(fmap)
    ax.add_collection(LineCollection(walls, colors="#1e1e1e", linewidths=2.5))
    ax.add_collection(LineCollection(doors, colors="#ffffff", linewidths=1.0, linestyles=":"))
    ax.add_patch(plt.Rectangle((-0.5, -0.5), fmap.cols, fmap.rows, fill=False, edgecolor="#1e1e1e", linewidth=3))
    centres = area_centres(fmap)
    for label, name in zip(fmap.area_labels, fmap.area_names, strict=True):
        x, y = centres[name]
        ax.text(x, y + 0.35, label, ha="center", va="top", fontsize=7, color="#333333", style="italic",
                bbox={"boxstyle": "round,pad=0.1", "fc": "#ffffff", "ec": "none", "alpha": 0.7})
    for f in fmap.flags:
        r, c = f.position
        done = f.name.lower() in taken
        ax.text(c, r, f.letter.lower() if done else f.letter, ha="center", va="center", fontsize=10,
                fontweight="bold", color="#888888" if done else "#b35900",
                bbox={"boxstyle": "round,pad=0.15", "fc": "#ffffff" if done else "#ffd27f", "ec": "#b35900"})
    for (r, c), text, colour in ((fmap.start, "S", "#c81414"), (fmap.goal, "G", "#00963c")):
        ax.text(c, r, text, ha="center", va="center", fontsize=10, fontweight="bold", color="#ffffff",
                bbox={"boxstyle": "circle,pad=0.2", "fc": colour, "ec": "none"})
    for k, (a, b) in enumerate(zip(route, route[1:])):
        (x0, y0), (x1, y1) = centres[a], centres[b]
        ax.annotate("", xy=(x1, y1), xytext=(x0, y0),
                    arrowprops={"arrowstyle": "-|>", "color": "#c81414", "lw": 1.8, "shrinkA": 6, "shrinkB": 6,
                                "connectionstyle": "arc3,rad=0.2"})
        ax.text((x0 + x1) / 2 + 0.25 * (y1 - y0) / max(1.0, np.hypot(x1 - x0, y1 - y0)) * 3,
                (y0 + y1) / 2 - 0.25 * (x1 - x0) / max(1.0, np.hypot(x1 - x0, y1 - y0)) * 3, str(k + 1),
                fontsize=7, color="#c81414", ha="center", va="center",
                bbox={"boxstyle": "circle,pad=0.1", "fc": "#ffffff", "ec": "#c81414", "lw": 0.6})
    ax.set_xlim(-0.6, fmap.cols - 0.4)
    ax.set_ylim(fmap.rows - 0.4, -0.6)
    ax.set_aspect("equal")
    ax.set_xticks(range(fmap.cols))
    ax.set_yticks(range(fmap.rows))
    ax.tick_params(labelsize=6, length=0)
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig


__all__ = [
    "AREA_COLOURS",
    "area_centres",
    "cell_state",
    "check_flags",
    "draw_maze",
    "plan_areas",
    "potential_grid",
    "potential_of",
    "save_png",
]
