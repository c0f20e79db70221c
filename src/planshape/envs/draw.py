"""Pictures of what the knowledge says about a flag maze: the map, the plan's route, and Φ per cell.

:func:`potential_grid` is the data of the heatmap (Φ of the abstract state of every cell, given
the flags already taken); :func:`draw_maze` draws it over the map (walls, doors, areas, flags,
start and goal) with the plan's route through the areas as arrows between area centres, in plan
order. :func:`knowledge_doors` is the data of a picture of the knowledge itself (its ``next-to``
doors, what a revision added and removed, the map's doors it lacks); :func:`draw_knowledge` draws
them over the map. The figures are matplotlib's, drawn with the Agg backend, imported only when a
picture is asked for (``import planshape`` stays light); :func:`save_png` writes them atomically.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from planshape.atoms import make_atom, parse_atom
from planshape.envs.flag_maze import abstract_state
from planshape.envs.maze_map import FlagMap
from planshape.errors import ConfigurationError
from planshape.planning.plan import Plan
from planshape.planning.task import Task
from planshape.potentials import OffsetPotential, PlanPotential, Potential, WeightedSum
from planshape.potentials.draw import pyplot, save_png

if TYPE_CHECKING:  # pragma: no cover - types only
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

#: Area colours (light, so that the heatmap and the labels read over them), cycled.
AREA_COLOURS = ("#deebf7", "#fee6ce", "#e5f5e0", "#efedf5", "#ffffcc", "#fde0ef", "#e0f3f8", "#f0f0f0")
#: The colour of a plan's route in :func:`draw_maze`.
ROUTE_COLOUR = "#c81414"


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
    plt = pyplot()
    taken = tuple(flags)
    route = plan_areas(plan, fmap) if plan is not None else []
    width = max(6.0, fmap.cols * 0.45 + (2.0 if potential is not None else 0.5))
    fig, ax = plt.subplots(figsize=(width, max(3.5, fmap.rows * 0.45 + 1.0)))
    centres = _draw_map(ax, fmap, taken)
    if potential is not None:
        extent = (-0.5, fmap.cols - 0.5, fmap.rows - 0.5, -0.5)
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
    _draw_route(ax, route, centres, ROUTE_COLOUR)
    _frame(ax, fmap, title)
    fig.tight_layout()
    return fig


def _draw_map(ax: Axes, fmap: FlagMap, taken: tuple[str, ...] = ()) -> dict[str, tuple[float, float]]:
    # The map under a picture: areas (a background that is not an image, so ax.images holds a
    # heatmap only), walls, the map's doors, area names, flags, start and goal; the area centres returned.
    from matplotlib.collections import LineCollection
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Rectangle

    area_idx = fmap.area_of_cell.reshape(fmap.rows, fmap.cols)
    n_areas = len(fmap.area_names)
    colours = ListedColormap([AREA_COLOURS[i % len(AREA_COLOURS)] for i in range(n_areas)])
    ax.pcolormesh(np.arange(fmap.cols + 1) - 0.5, np.arange(fmap.rows + 1) - 0.5, area_idx, cmap=colours,
                  vmin=-0.5, vmax=n_areas - 0.5, shading="flat")
    walls, doors = _walls(fmap)
    ax.add_collection(LineCollection(walls, colors="#1e1e1e", linewidths=2.5))
    ax.add_collection(LineCollection(doors, colors="#ffffff", linewidths=1.0, linestyles=":"))
    ax.add_patch(Rectangle((-0.5, -0.5), fmap.cols, fmap.rows, fill=False, edgecolor="#1e1e1e", linewidth=3))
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
    return centres


def _draw_route(ax: Axes, route: Sequence[str], centres: dict[str, tuple[float, float]], colour: str) -> None:
    # The route as numbered arrows between area centres (annotations, not lines: ax.lines stay the caller's).
    for k, (a, b) in enumerate(zip(route, route[1:])):
        (x0, y0), (x1, y1) = centres[a], centres[b]
        ax.annotate("", xy=(x1, y1), xytext=(x0, y0),
                    arrowprops={"arrowstyle": "-|>", "color": colour, "lw": 1.8, "shrinkA": 6, "shrinkB": 6,
                                "connectionstyle": "arc3,rad=0.2"})
        ax.text((x0 + x1) / 2 + 0.25 * (y1 - y0) / max(1.0, np.hypot(x1 - x0, y1 - y0)) * 3,
                (y0 + y1) / 2 - 0.25 * (x1 - x0) / max(1.0, np.hypot(x1 - x0, y1 - y0)) * 3, str(k + 1),
                fontsize=7, color=colour, ha="center", va="center",
                bbox={"boxstyle": "circle,pad=0.1", "fc": "#ffffff", "ec": colour, "lw": 0.6})


def _frame(ax: Axes, fmap: FlagMap, title: str | None) -> None:
    ax.set_xlim(-0.6, fmap.cols - 0.4)
    ax.set_ylim(fmap.rows - 0.4, -0.6)
    ax.set_aspect("equal")
    ax.set_xticks(range(fmap.cols))
    ax.set_yticks(range(fmap.rows))
    ax.tick_params(labelsize=6, length=0)
    if title:
        ax.set_title(title, fontsize=9)


# ----------------------------------------------------------------------------- the knowledge's doors

#: Statuses of :class:`KnowledgeDoor`, in drawing order.
DOOR_STATUSES = ("known", "kept", "added", "removed", "map-only")
#: How each status is drawn: colour, line style, line width and legend text.
DOOR_STYLES: dict[str, tuple[str, str, float, str]] = {
    "known": ("#4d4d4d", "-", 2.5, "door in the knowledge"),
    "kept": ("#8c8c8c", "-", 2.5, "door kept by the revision"),
    "added": ("#1a9641", "-", 3.0, "door added by the revision"),
    "removed": ("#d7191c", "--", 2.5, "door removed by the revision"),
    "map-only": ("#4292c6", ":", 2.2, "the map's door, not in the knowledge"),
}
#: The colour of the route in :func:`draw_knowledge` (red and green mean removed and added there).
KNOWLEDGE_ROUTE_COLOUR = "#2b5fb3"
#: The colour of the mark on a door of the knowledge that the map does not have.
NOT_IN_MAP_COLOUR = "#ff7f00"
_NEXT_TO = "next-to"


@dataclass(frozen=True)
class KnowledgeDoor:
    """A connection between two areas in a picture of the knowledge (:func:`knowledge_doors`).

    Attributes:
        areas: the two areas, canonical names, sorted.
        status: ``"known"`` (no revision drawn), ``"kept"``, ``"added"`` or ``"removed"`` (by the
            revision), or ``"map-only"`` (the map joins the two areas, the knowledge does not).
        facts: the ``next-to`` facts it stands for, sorted: both directions or one (a door the
            knowledge knows one way only); for ``"map-only"``, the facts the knowledge lacks.
        in_map: whether a move of the map crosses between the two areas.
    """

    areas: tuple[str, str]
    status: str
    facts: tuple[str, ...]
    in_map: bool

    @property
    def one_way(self) -> bool:
        """Whether it stands for one direction only (drawn with an arrow head)."""
        return len(self.facts) == 1


def next_to_pairs(task: Task, fmap: FlagMap | None = None) -> frozenset[tuple[str, str]]:
    """The ``next-to(a, b)`` facts of the task's initial state as ordered pairs ``(a, b)``, ``a != b``.

    Args:
        task: flag-maze knowledge (a task with the predicate ``next-to/2``).
        fmap: when given, check that every area of the facts is one of the map's.

    Raises:
        ConfigurationError: the task has no ``next-to/2`` predicate, or a fact names an area the map lacks.
    """
    if task.predicates.get(_NEXT_TO) != 2:
        raise ConfigurationError(
            f"task {task.name} (domain {task.lifted.domain_name}) has no predicate {_NEXT_TO}/2: "
            f"it is not flag-maze knowledge (its predicates: {', '.join(sorted(task.predicates))})"
        )
    pairs = set()
    for atom in task.init:
        pred, args = parse_atom(atom)
        if pred == _NEXT_TO and args[0] != args[1]:
            pairs.add((args[0], args[1]))
    if fmap is not None:
        unknown = sorted({a for pair in pairs for a in pair} - set(fmap.area_names))
        if unknown:
            raise ConfigurationError(
                f"task {task.name}'s next-to facts name {', '.join(map(repr, unknown))}, not areas of the map "
                f"{fmap.source} (its areas: {', '.join(fmap.area_names)})"
            )
    return frozenset(pairs)


def _fact(pair: tuple[str, str]) -> str:
    return make_atom(_NEXT_TO, pair)


def knowledge_doors(fmap: FlagMap, before: Task, after: Task | None = None) -> list[KnowledgeDoor]:
    """The connections a picture of the knowledge draws: its doors, what a revision changed, the map's others.

    A door is a pair of areas joined by ``next-to`` facts (either direction). Without ``after``
    every door of ``before`` is ``"known"``. With it, the facts of a pair are split by what the
    revision did: ``"kept"`` (in both), ``"added"`` (in ``after`` only), ``"removed"`` (in ``before``
    only); a pair with facts of two statuses gives one door per status. Then the map's own doors
    (areas a move crosses between, :meth:`FlagMap.area_adjacency`) missing from the final knowledge
    (``after``, else ``before``) are ``"map-only"``, with the facts the knowledge lacks.

    Args:
        fmap: the map (the world).
        before: the knowledge (e.g. a pair's task).
        after: the revised knowledge, or ``None``.

    Returns:
        the doors sorted by areas, then status (:data:`DOOR_STATUSES` order).

    Raises:
        ConfigurationError: a task that is not flag-maze knowledge, or names areas the map lacks
            (:func:`next_to_pairs`).
    """
    old = next_to_pairs(before, fmap)
    new = next_to_pairs(after, fmap) if after is not None else old
    world = fmap.area_adjacency()
    world_doors = {tuple(sorted(p)) for p in world}
    groups: dict[tuple[str, str], dict[str, list[tuple[str, str]]]] = {}
    for pair in old | new:
        if after is None:
            status = "known"
        else:
            status = "kept" if pair in old and pair in new else "added" if pair in new else "removed"
        groups.setdefault(tuple(sorted(pair)), {}).setdefault(status, []).append(pair)
    for pair in world:
        if pair not in new:
            groups.setdefault(tuple(sorted(pair)), {}).setdefault("map-only", []).append(pair)
    out = [
        KnowledgeDoor(areas, status, tuple(sorted(_fact(p) for p in facts)), areas in world_doors)
        for areas, by_status in groups.items()
        for status, facts in by_status.items()
    ]
    return sorted(out, key=lambda d: (d.areas, DOOR_STATUSES.index(d.status)))


def draw_knowledge(
    fmap: FlagMap,
    task_before: Task,
    task_after: Task | None = None,
    *,
    ax: Axes | None = None,
    plan: Plan | None = None,
    title: str | None = None,
) -> Figure:
    """The map with the knowledge's doors as lines between area centres, before and after a revision.

    Each :func:`knowledge_doors` door is one line between the two area centres (its ``gid`` is
    ``"door-<status>:<facts, comma-separated>"``): grey for the knowledge's doors (dark without
    ``task_after``, lighter when the revision kept them), green for doors the revision added, red
    dashed and crossed for those it removed, and a light blue dotted line for the map's doors the
    final knowledge lacks. A door known one way only has an arrow head in its direction; a door of
    the final knowledge that the map does not have is marked with an orange ring (gid
    ``"not-in-map:<facts>"``). The map's walls, doors, areas, flags, start and goal are drawn as
    in :func:`draw_maze`, and a legend names what is drawn.

    Args:
        fmap: the map (the world).
        task_before: the knowledge.
        task_after: the revised knowledge (e.g. :attr:`RevisionEvent.task
            <planshape.planning.revision.RevisionEvent>`), or ``None`` to draw ``task_before`` alone.
        ax: axes to draw into (their figure is returned); ``None``: a new figure.
        plan: draw its route (:func:`plan_areas`) as numbered blue arrows between area centres
            (the plan of the final knowledge, typically).
        title: the axes' title.

    Returns:
        The figure; the axes' ``lines`` are the doors and the not-in-map marks, in
        :func:`knowledge_doors` order (the legend's and the route's artists are not lines).

    Raises:
        ConfigurationError: a task that is not flag-maze knowledge or does not fit the map, or a
            plan visiting an area the map lacks.
    """
    from matplotlib.lines import Line2D

    doors = knowledge_doors(fmap, task_before, task_after)
    route = plan_areas(plan, fmap) if plan is not None else []
    if ax is None:
        plt = pyplot()
        fig, ax = plt.subplots(figsize=(max(6.0, fmap.cols * 0.45 + 0.5), max(4.0, fmap.rows * 0.45 + 1.4)))
        own = True
    else:
        fig, own = ax.figure, False
    centres = _draw_map(ax, fmap)
    per_pair: dict[tuple[str, str], int] = {}
    for d in doors:
        per_pair[d.areas] = per_pair.get(d.areas, 0) + 1
    seen: dict[tuple[str, str], int] = {}
    warned = False
    for d in doors:
        colour, style, width, _ = DOOR_STYLES[d.status]
        (x0, y0), (x1, y1) = centres[d.areas[0]], centres[d.areas[1]]
        # Doors of one pair side by side: shifted across the line so that each stays visible.
        k, n = seen.get(d.areas, 0), per_pair[d.areas]
        seen[d.areas] = k + 1
        length = max(float(np.hypot(x1 - x0, y1 - y0)), 1e-9)
        shift = (k - (n - 1) / 2) * 0.3
        dx, dy = -(y1 - y0) / length * shift, (x1 - x0) / length * shift
        xs = [x0 + dx, (x0 + x1) / 2 + dx, x1 + dx]
        ys = [y0 + dy, (y0 + y1) / 2 + dy, y1 + dy]
        crossed = d.status == "removed"
        ax.plot(xs, ys, color=colour, linestyle=style, linewidth=width, zorder=2.5, solid_capstyle="round",
                marker="X" if crossed else None, markevery=[1] if crossed else None, markersize=11,
                markeredgecolor="#ffffff", markerfacecolor=colour, gid=f"door-{d.status}:{','.join(d.facts)}")
        if d.one_way and d.status != "map-only":
            src, dst = parse_atom(d.facts[0])[1]
            (ax0, ay0), (ax1, ay1) = centres[src], centres[dst]
            # The head past the middle, where the cross or the not-in-map ring sits.
            ax.annotate("", xy=(ax0 + 0.82 * (ax1 - ax0) + dx, ay0 + 0.82 * (ay1 - ay0) + dy),
                        xytext=(ax0 + 0.65 * (ax1 - ax0) + dx, ay0 + 0.65 * (ay1 - ay0) + dy),
                        arrowprops={"arrowstyle": "-|>", "color": colour, "lw": width, "mutation_scale": 16},
                        zorder=2.6)
        if d.status in ("known", "kept", "added") and not d.in_map:
            warned = True
            ax.plot([xs[1]], [ys[1]], linestyle="none", marker="o", markersize=15, markerfacecolor="none",
                    markeredgecolor=NOT_IN_MAP_COLOUR, markeredgewidth=2.5, zorder=2.7,
                    gid=f"not-in-map:{','.join(d.facts)}")
    _draw_route(ax, route, centres, KNOWLEDGE_ROUTE_COLOUR)
    handles = []
    present = {d.status for d in doors}
    for status in DOOR_STATUSES:
        if status in present:
            colour, style, width, text = DOOR_STYLES[status]
            crossed = status == "removed"
            handles.append(Line2D([], [], color=colour, linestyle=style, linewidth=width, label=text,
                                  marker="X" if crossed else None, markersize=8, markeredgecolor="#ffffff"))
    if warned:
        handles.append(Line2D([], [], linestyle="none", marker="o", markersize=10, markerfacecolor="none",
                              markeredgecolor=NOT_IN_MAP_COLOUR, markeredgewidth=2,
                              label="in the knowledge, not in the map"))
    if route:
        handles.append(Line2D([], [], color=KNOWLEDGE_ROUTE_COLOUR, linewidth=1.8, marker=">", markersize=6,
                              label="the plan's route"))
    if handles:
        # Below the map: tight_layout keeps it in the figure there, not at the side.
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.04), ncol=3, fontsize=7,
                  frameon=False)
    _frame(ax, fmap, title)
    if own:
        fig.tight_layout()
    return fig




__all__ = [
    "AREA_COLOURS",
    "DOOR_STATUSES",
    "DOOR_STYLES",
    "KNOWLEDGE_ROUTE_COLOUR",
    "NOT_IN_MAP_COLOUR",
    "ROUTE_COLOUR",
    "KnowledgeDoor",
    "area_centres",
    "cell_state",
    "check_flags",
    "draw_knowledge",
    "draw_maze",
    "knowledge_doors",
    "next_to_pairs",
    "plan_areas",
    "potential_grid",
    "potential_of",
    "save_png",
]
