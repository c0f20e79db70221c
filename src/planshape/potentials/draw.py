"""A picture of a plan's abstract trajectory: one node per state, one edge per ground action, with Φ.

The graph of a plan is a path, so it needs no graph layout: the nodes are placed left to right
in plan order and wrap onto a new row every ``per_row`` nodes, which keeps a 16-step plan on
three rows and a 60-step one readable. Drawing it with matplotlib alone (boxes, arrows, text)
is therefore simpler than a networkx or graphviz dependency would be: networkx's layouts are
for general graphs and would still need matplotlib to draw, and graphviz is a system binary
that a ``pip install`` cannot provide. matplotlib (a core dependency, used for the experiments'
figures) is imported with the Agg backend only when a picture is drawn.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from planshape.fileio import write_atomic
from planshape.planning.plan import Plan
from planshape.potentials.base import Potential
from planshape.potentials.plan import PlanPotential

if TYPE_CHECKING:  # pragma: no cover - types only
    from matplotlib.figure import Figure

#: Atoms listed in a node's label at most (the rest are counted).
MAX_ATOMS_SHOWN = 4


@dataclass(frozen=True)
class PlanNode:
    """One state of a plan's trajectory, as the graph labels it.

    Attributes:
        step: its index in the trajectory (0 is the initial state).
        added: atoms true here and not in the previous state (all atoms of the initial state).
        removed: atoms of the previous state that are false here.
        phi: Φ of the state, met in plan order from the start of an episode.
        action: the ground action that led here (``None`` for the initial state).
    """

    step: int
    added: tuple[str, ...]
    removed: tuple[str, ...]
    phi: float | None
    action: str | None

    def label(self) -> str:
        """The node's text: ``z<step>``, the changed atoms (``+`` added, ``-`` removed) and Φ."""
        lines = [f"z{self.step}"]
        changed = [f"+{a}" for a in self.added] + [f"−{a}" for a in self.removed]
        if self.step == 0:
            changed = list(self.added)
        lines += changed[:MAX_ATOMS_SHOWN]
        if len(changed) > MAX_ATOMS_SHOWN:
            lines.append(f"(+{len(changed) - MAX_ATOMS_SHOWN} more)")
        if not changed:
            lines.append("(no change)")
        if self.phi is not None:
            lines.append(f"Φ = {self.phi:g}")
        return "\n".join(lines)


def plan_nodes(plan: Plan, potential: Potential | None = None) -> list[PlanNode]:
    """The nodes of a plan's trajectory graph, ``len(plan) + 1`` of them.

    Args:
        plan: the plan (its ``states`` are the abstract trajectory).
        potential: Φ to show; it is evaluated along the trajectory from a fresh memory, as an
            episode that follows the plan would meet it (memory is reset again afterwards).
            ``None`` shows no Φ.
    """
    states: Sequence[frozenset[str]] = plan.states
    phis: list[float | None] = [None] * len(states)
    if potential is not None:
        potential.reset_memory()
        phis = [float(potential(z)) for z in states]
        potential.reset_memory()
    nodes = []
    for i, z in enumerate(states):
        before = states[i - 1] if i else frozenset()
        nodes.append(PlanNode(step=i, added=tuple(sorted(z - before)), removed=tuple(sorted(before - z)),
                              phi=phis[i], action=plan.actions[i - 1] if i else None))
    return nodes


def _action_label(action: str) -> str:
    # "move(halla,hallb)" -> "move\n(halla,hallb)": two short lines fit between two nodes.
    name, sep, rest = action.partition("(")
    return f"{name}\n({rest}" if sep else name


def draw_plan_graph(
    plan: Plan,
    potential: Potential | None = None,
    *,
    per_row: int = 6,
    title: str | None = None,
) -> Figure:
    """The plan's abstract trajectory as a left-to-right graph, wrapped every ``per_row`` nodes.

    Args:
        plan: the plan.
        potential: Φ shown in each node (see :func:`plan_nodes`); e.g. a
            :class:`~planshape.potentials.PlanPotential` of the plan.
        per_row: nodes per row (at least 2).
        title: the figure's title.

    Returns:
        The figure. Each node's text artist has ``gid`` ``"node-<step>"`` and each edge label
        ``"edge-<step>"`` (the action into that step), so callers can find what was drawn.
    """
    plt = pyplot()
    per_row = max(2, int(per_row))
    nodes = plan_nodes(plan, potential)
    n_rows = (len(nodes) + per_row - 1) // per_row
    dx, dy, w = 3.2, 2.4, 2.3  # node spacing and width, in data units (about inches)
    fig, ax = plt.subplots(figsize=(dx * min(per_row, len(nodes)) + 0.4, dy * n_rows + (0.5 if title else 0.2)))

    def where(i: int) -> tuple[float, float]:
        return (i % per_row) * dx + w / 2, -(i // per_row) * dy

    for node in nodes:
        x, y = where(node.step)
        on_plan = True
        if isinstance(potential, PlanPotential):
            on_plan = potential.step_of(plan.states[node.step]) is not None
        ax.text(x, y, node.label(), ha="center", va="center", fontsize=7, family="monospace", gid=f"node-{node.step}",
                bbox={"boxstyle": "round,pad=0.3", "fc": "#deebf7" if on_plan else "#fee6ce", "ec": "#08519c",
                      "lw": 0.8})
    for node in nodes[1:]:
        (x0, y0), (x1, y1) = where(node.step - 1), where(node.step)
        if y0 == y1:  # same row: a straight arrow between the boxes, the action above it
            ax.annotate("", xy=(x1 - w / 2, y1), xytext=(x0 + w / 2, y0),
                        arrowprops={"arrowstyle": "-|>", "color": "#444444", "lw": 1.0})
            ax.text((x0 + x1) / 2, y0 + 0.12, _action_label(node.action or ""), ha="center", va="bottom",
                    fontsize=6.5, color="#7f2704", gid=f"edge-{node.step}")
        else:  # a wrap: from the row's last node down to the next row's first
            ax.annotate("", xy=(x1, y1 + 0.75), xytext=(x0, y0 - 0.75),
                        arrowprops={"arrowstyle": "-|>", "color": "#888888", "lw": 0.8, "ls": "--",
                                    "connectionstyle": "angle,angleA=-90,angleB=180,rad=8"})
            ax.text(x0 + 0.1, y0 - 0.95, _action_label(node.action or ""), ha="left", va="top", fontsize=6.5,
                    color="#7f2704", gid=f"edge-{node.step}")
    ax.set_xlim(-0.2, dx * min(per_row, len(nodes)))
    ax.set_ylim(-(n_rows - 1) * dy - 1.1, 1.1)
    ax.axis("off")
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig


def pyplot():  # noqa: ANN201 - matplotlib.pyplot, a module
    """``matplotlib.pyplot`` on the Agg backend (no display needed), imported on first use."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_png(fig: Figure, path: str | Path, dpi: int = 100) -> Path:
    """Write ``fig`` as a PNG atomically (a reader never sees half a file) and close it."""
    plt = pyplot()
    try:
        write_atomic(path, lambda fh: fig.savefig(fh, format="png", dpi=dpi))
    finally:
        plt.close(fig)
    return Path(path)


__all__ = ["MAX_ATOMS_SHOWN", "PlanNode", "draw_plan_graph", "plan_nodes", "pyplot", "save_png"]
