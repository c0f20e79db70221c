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


# ----------------------------------------------------------------------------- the knowledge's doors

IMPOSSIBLE = FLAGS_PROBLEM.parent / "problem-impossible-transition.pddl"
ROOM_EB = {"next-to(roomb,roome)", "next-to(roome,roomb)"}


@pytest.fixture(scope="module")
def correct_task():
    return load_task(str(FLAGS_DOMAIN), str(FLAGS_PROBLEM))


def _lines(fig, prefix):
    # The facts of each line whose gid is "<prefix>:<fact>,<fact>" (the facts end with ")").
    out = []
    for line in fig.axes[0].lines:
        kind, _, body = (line.get_gid() or "").partition(":")
        if kind == prefix:
            out.append({f + ")" for f in body.removesuffix(")").split("),")})
    return out


def test_revision_colours_the_doors_added_and_removed(correct_task):
    from matplotlib.colors import to_hex

    from planshape.envs.draw import DOOR_STYLES, draw_knowledge, knowledge_doors
    from planshape.planning.revision import revised_task

    fmap = load_map("plan-too-long")  # the world has roomE-roomB, the knowledge does not
    added, removed = ROOM_EB, {"next-to(halla,roomd)"}
    after = revised_task(correct_task, add=added, remove=removed)
    assert after.init - correct_task.init == added and correct_task.init - after.init == removed
    fig = draw_knowledge(fmap, correct_task, after)
    green, red = _lines(fig, "door-added"), _lines(fig, "door-removed")
    assert len(green) == 1 and set().union(*green) == added
    assert len(red) == 1 and set().union(*red) == removed  # one direction: a one-way door of its own
    # The lines are drawn as their status says: green solid, red dashed and crossed at the middle.
    by_gid = {line.get_gid(): line for line in fig.axes[0].lines}
    g = by_gid["door-added:next-to(roomb,roome),next-to(roome,roomb)"]
    r = by_gid["door-removed:next-to(halla,roomd)"]
    assert to_hex(g.get_color()) == DOOR_STYLES["added"][0] and g.get_linestyle() == "-"
    assert to_hex(r.get_color()) == DOOR_STYLES["removed"][0] and r.get_linestyle() == "--"
    assert r.get_marker() == "X" and list(r.get_markevery()) == [1]
    kept = knowledge_doors(fmap, correct_task, after)
    n_kept = sum(d.status == "kept" for d in kept)
    assert len(_lines(fig, "door-kept")) == n_kept == 7  # the knowledge's 7 two-way doors, one of them half kept
    # halla->roomd is gone from the knowledge but the map has it: a map-only hint, the missing fact only.
    assert _lines(fig, "door-map-only") == [removed]
    assert not _lines(fig, "not-in-map")
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert legend == [DOOR_STYLES[s][3] for s in ("kept", "added", "removed", "map-only")]


def test_one_task_shows_the_map_doors_it_lacks_and_those_it_invents(correct_task):
    from planshape.envs.draw import draw_knowledge, knowledge_doors

    # plan-too-long: the knowledge lacks the world's roomE-roomB door, drawn as a hint.
    fig = draw_knowledge(load_map("plan-too-long"), correct_task)
    assert _lines(fig, "door-map-only") == [ROOM_EB]
    assert len(_lines(fig, "door-known")) == 7 and not _lines(fig, "not-in-map")
    # impossible-transition: the knowledge has a roomE-roomB door the world lacks, marked on its line.
    wrong = load_task(str(FLAGS_DOMAIN), str(IMPOSSIBLE))
    doors = knowledge_doors(load_map("correct"), wrong)
    assert [d.facts for d in doors if not d.in_map] == [tuple(sorted(ROOM_EB))]
    assert all(d.status == "known" for d in doors)
    fig = draw_knowledge(load_map("correct"), wrong)
    assert _lines(fig, "not-in-map") == [ROOM_EB] and not _lines(fig, "door-map-only")
    assert len(_lines(fig, "door-known")) == 8
    # The correct pair: its knowledge is the map's, no hint either way.
    doors = knowledge_doors(load_map("correct"), correct_task)
    assert all(d.in_map and d.status == "known" and len(d.facts) == 2 for d in doors) and len(doors) == 7


def test_a_door_revised_one_way_is_split_and_arrowed(correct_task):
    from planshape.envs.draw import draw_knowledge, knowledge_doors
    from planshape.planning.revision import revised_task

    wrong = load_task(str(FLAGS_DOMAIN), str(IMPOSSIBLE))
    after = revised_task(wrong, remove=["next-to(roomb,roome)"])  # the first of the two revisions
    doors = {(d.status, d.facts): d for d in knowledge_doors(load_map("correct"), wrong, after)}
    assert doors[("removed", ("next-to(roomb,roome)",))].one_way
    assert not doors[("kept", ("next-to(roome,roomb)",))].in_map
    plan = solve(after, "bfs")
    fig = draw_knowledge(load_map("correct"), wrong, after, plan=plan, title="first revision")
    ax = fig.axes[0]
    a = {line.get_gid(): line for line in ax.lines}
    removed, kept = a["door-removed:next-to(roomb,roome)"], a["door-kept:next-to(roome,roomb)"]
    # Side by side, not on top of each other.
    assert not np.allclose(removed.get_xydata(), kept.get_xydata())
    assert "not-in-map:next-to(roome,roomb)" in a
    # Two direction heads plus the route's arrows, one per move between areas.
    arrows = [t for t in ax.texts if type(t).__name__ == "Annotation"]
    assert len(arrows) == 2 + len(plan_areas(plan)) - 1
    assert ax.get_title() == "first revision"


def test_draws_into_given_axes(correct_task, tmp_path):
    from matplotlib.image import imread

    from planshape.envs.draw import draw_knowledge
    from planshape.potentials.draw import pyplot

    fig, (left, right) = pyplot().subplots(1, 2, figsize=(12, 5))
    wrong = load_task(str(FLAGS_DOMAIN), str(IMPOSSIBLE))
    assert draw_knowledge(load_map("correct"), wrong, ax=left) is fig
    assert draw_knowledge(load_map("correct"), correct_task, ax=right) is fig
    assert len(left.lines) == 9 and len(right.lines) == 7  # 8 doors + the not-in-map ring; 7 doors
    assert imread(save_png(fig, tmp_path / "two.png")).shape[1] > 800


def test_knowledge_that_does_not_fit_the_map_is_named(correct_task):
    from planshape.envs.draw import draw_knowledge, next_to_pairs

    taxi = load_task(str(FLAGS_DOMAIN.parent.parent / "taxi" / "domain.pddl"),
                     str(FLAGS_DOMAIN.parent.parent / "taxi" / "problem.pddl"))
    with pytest.raises(ConfigurationError, match="no predicate next-to/2") as err:
        draw_knowledge(load_map("correct"), taxi)
    assert taxi.name in str(err.value)
    text = FLAGS_PROBLEM.read_text().replace("roomE - area", "roomE roomZ - area").replace(
        "(next-to roomC roomE)", "(next-to roomC roomE) (next-to roomZ roomC)")
    other = load_task(str(FLAGS_DOMAIN), text)
    assert ("roomz", "roomc") in next_to_pairs(other)
    with pytest.raises(ConfigurationError, match="'roomz', not areas of the map"):
        draw_knowledge(load_map("correct"), correct_task, other)
