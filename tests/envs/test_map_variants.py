"""correct-alt1 and correct-alt2: other reconstructions of Fig. 2 with the knowledge of `correct`."""

from __future__ import annotations

import gymnasium as gym
import pytest
from gymnasium.utils.env_checker import check_env

from planshape import load_task, read_plan
from planshape.envs import MAX_EPISODE_STEPS, get_pair, load_map
from planshape.envs.routes import flag_order, flag_order_cost, optimal_route_cost
from planshape.resources import pddl_path

VARIANTS = ["correct-alt1", "correct-alt2"]


def door_cells(fmap):
    return {cell for door in fmap.doors for cell in door}


@pytest.mark.parametrize("name", VARIANTS)
def test_the_pair_has_the_knowledge_of_correct(name):
    pair, correct = get_pair(name), get_pair("correct")
    assert pair.map_name == name
    assert (pair.domain, pair.problem, pair.plan_file) == (correct.domain, correct.problem, correct.plan_file)
    assert pair.env_id != correct.env_id


@pytest.mark.filterwarnings("ignore:.*is different from the unwrapped version")
@pytest.mark.parametrize("name", VARIANTS)
def test_registered_env_passes_the_checker(name):
    env = gym.make(get_pair(name).env_id)
    assert env.unwrapped.map.source.endswith(f"{name}.map")
    check_env(env.unwrapped, skip_render_check=True)
    check_env(env, skip_render_check=True)
    assert env.spec.max_episode_steps == MAX_EPISODE_STEPS


@pytest.mark.parametrize("name", VARIANTS)
def test_same_areas_flags_start_and_goal_as_correct(name):
    m, c = load_map(name), load_map("correct")
    assert m.area_grid == c.area_grid and m.area_names == c.area_names
    assert m.area_adjacency() == c.area_adjacency()
    assert [(f.name, m.area_of_cell[m.cell(*f.position)]) for f in m.flags] == [
        (f.name, c.area_of_cell[c.cell(*f.position)]) for f in c.flags
    ]
    assert m.area_of_cell[m.start_cell] == c.area_of_cell[c.start_cell]
    assert m.area_of_cell[m.goal_cell] == c.area_of_cell[c.goal_cell]
    assert len(m.doors) == len(c.doors)


@pytest.mark.parametrize("name", VARIANTS)
def test_doors_are_placed_differently(name):
    m, c = load_map(name), load_map("correct")
    assert door_cells(m) != door_cells(c)
    assert set(m.doors) != set(c.doors)
    # The roomA-hallB wall is a single edge, so that door is shared; every other door moved.
    assert set(m.doors) & set(c.doors) == {((3, 5), (3, 6))}
    others = [load_map(v) for v in VARIANTS if v != name]
    assert all(set(m.doors) & set(o.doors) == {((3, 5), (3, 6))} for o in others)


@pytest.mark.parametrize("name", VARIANTS)
def test_every_flag_and_the_goal_are_reachable(bfs_steps, name):
    m = load_map(name)
    assert bfs_steps(m.next_cell, m.flag_of_cell, m.start_cell, m.goal_cell, m.n_flags, all_flags=True) is not None
    for f in m.flags:
        steps = bfs_steps(m.next_cell, m.flag_of_cell, m.start_cell, m.cell(*f.position), m.n_flags, False)
        assert steps is not None and steps > 0, f.name


def test_low_level_distances_differ(bfs_steps):
    steps = {}
    for name in ["correct", *VARIANTS]:
        m = load_map(name)
        steps[name] = (
            bfs_steps(m.next_cell, m.flag_of_cell, m.start_cell, m.goal_cell, m.n_flags, all_flags=False),
            optimal_route_cost(m),
        )
    assert steps == {"correct": (8, 74), "correct-alt1": (6, 70), "correct-alt2": (9, 79)}


@pytest.mark.parametrize("name", VARIANTS)
def test_fig5_plan_is_valid_and_walkable(name):
    pair = get_pair(name)
    task = load_task(pddl_path(pair.domain), pddl_path(pair.problem))
    plan = read_plan(task, pddl_path(pair.plan_file))  # replayed to the goal, or it raises
    assert plan.length == 16
    assert plan.states[-1] >= task.goal
    m = load_map(name)
    # The plan's flag order can be walked in this world, and is an optimal route here too.
    assert flag_order_cost(m, flag_order(plan)) == optimal_route_cost(m)
