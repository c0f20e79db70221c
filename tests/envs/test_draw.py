"""The pictures' data: the heatmap is Φ of each cell's abstract state, the plan graph has a node per state."""

from __future__ import annotations

import math

import numpy as np
import pytest

from paths import FIG5, FLAGS_DOMAIN, FLAGS_PROBLEM
from planshape.envs import ABSTRACT_PREDICATES, abstract_state, load_map
from planshape.envs.draw import cell_state, check_flags, draw_maze, plan_areas, potential_grid, save_png
from planshape.errors import ConfigurationError
from planshape.planning import load_task, solve
from planshape.potentials import build_potential
from planshape.potentials.draw import draw_plan_graph, plan_nodes


@pytest.fixture(scope="module")
def knowledge():
    task = load_task(str(FLAGS_DOMAIN), str(FLAGS_PROBLEM))
    plan = solve(task, "file", plan_file=str(FIG5))
    return task, plan


def _fresh(pot, z):
    pot.reset_memory()
    return pot(z)


@pytest.mark.parametrize("flags", [(), ("flagc",), ("flagc", "flage")])
def test_heatmap_is_the_plan_potential_of_each_cell(knowledge, flags):
    task, plan = knowledge
    fmap = load_map("correct")
    pot = build_potential("plan", task, plan, predicates=ABSTRACT_PREDICATES)
    grid = potential_grid(fmap, pot, flags)
    assert grid.shape == (fmap.rows, fmap.cols)
    on_plan = 0
    for cell in range(fmap.n_cells):
        r, c = fmap.position(cell)
        z = cell_state(fmap, cell, flags)
        step = pot.step_of(z)
        if step is None:
            assert math.isnan(grid[r, c])
        else:
            on_plan += 1
            assert grid[r, c] == _fresh(pot, z) == pot.value_of_step(step)
    assert on_plan > 0
    # The start cell, no flags: z0, Φ = 0; entering flag C's cell takes it.
    if not flags:
        assert grid[fmap.start] == 0.0
    assert "taken(flagc)" in cell_state(fmap, fmap.cell(*fmap.flags[2].position))


def test_heatmap_of_a_static_potential_has_a_value_everywhere(knowledge):
    task, plan = knowledge
    fmap = load_map("correct")
    pot = build_potential("mdp", task, plan, predicates=ABSTRACT_PREDICATES)
    grid = potential_grid(fmap, pot, ("flaga",))
    assert not np.isnan(grid).any()
    r, c = fmap.start
    assert grid[r, c] == pot(abstract_state("halla", ["flaga"]))


def test_the_figure_plots_the_grid(knowledge, tmp_path):
    from matplotlib.image import imread

    task, plan = knowledge
    fmap = load_map("correct")
    pot = build_potential("plan", task, plan, predicates=ABSTRACT_PREDICATES)
    fig = draw_maze(fmap, potential=pot, flags=("flagc",), plan=plan)
    drawn = np.asarray(fig.axes[0].images[0].get_array(), dtype=float)
    np.testing.assert_array_equal(drawn, potential_grid(fmap, pot, ("flagc",)))
    out = save_png(fig, tmp_path / "maze.png")
    img = imread(out)
    assert img.shape[0] > 300 and img.shape[1] > 500


def test_route_is_the_plans_areas(knowledge):
    _, plan = knowledge
    areas = plan_areas(plan, load_map("correct"))
    assert areas[:3] == ["halla", "hallb", "roomc"] and areas[-1] == "roomd"
    with pytest.raises(ConfigurationError, match="not an area of the map"):
        plan_areas([frozenset({"robot-in(nowhere)"})], load_map("correct"))


def test_flag_names(knowledge):
    fmap = load_map("correct")
    assert check_flags(fmap, ["A", "flagC", "c"]) == ("flaga", "flagc")
    with pytest.raises(ConfigurationError, match="A, B, C, D, E, F") as err:
        check_flags(fmap, ["Z"])
    assert "'Z'" in str(err.value)


@pytest.mark.parametrize("length", [16, 60])
def test_plan_graph_has_a_node_per_state(knowledge, length, tmp_path):
    from matplotlib.image import imread

    from planshape.planning.plan import Plan

    task, plan = knowledge
    if length != plan.length:  # a longer trajectory: the plan's, repeated (a graph, not a valid plan)
        k = length // plan.length + 1
        states = (plan.states + plan.states[1:] * k)[: length + 1]
        actions = (plan.actions * (k + 1))[:length]
        plan = Plan(actions=tuple(actions), cost=float(length), backend="test", status="test", wall_time=0.0,
                    states=tuple(states))
    pot = build_potential("plan", task, plan)
    nodes = plan_nodes(plan, pot)
    assert len(nodes) == plan.length + 1 == length + 1
    assert nodes[0].phi == 0.0 and nodes[1].added == ("robot-in(hallb)",) and nodes[1].removed == ("robot-in(halla)",)
    fig = draw_plan_graph(plan, pot)
    gids = [t.get_gid() for t in fig.axes[0].texts if t.get_gid()]
    assert sum(g.startswith("node-") for g in gids) == length + 1
    assert sum(g.startswith("edge-") for g in gids) == length
    img = imread(save_png(fig, tmp_path / "graph.png"))
    assert img.shape[1] > 1000 and img.shape[0] > 200
