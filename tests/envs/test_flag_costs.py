"""Cost-aware plans: costs from the maze's BFS, plans that are shortest low-level routes."""

import pytest

from planshape.envs import load_map
from planshape.envs.flag_costs import cost_aware_plan, point_graph
from planshape.envs.routes import flag_order_cost, optimal_route_cost
from planshape.planning import load_task, solve
from planshape.resources import pddl_path

FIG5_ORDER = ["flagc", "flage", "flagf", "flagb", "flaga", "flagd"]
WRONG_ORDER = ["flagb", "flaga", "flagc", "flage", "flagf", "flagd"]


def test_low_level_bfs_costs():
    correct, merged = load_map("correct"), load_map("merged-hall")
    assert optimal_route_cost(correct) == 74
    assert flag_order_cost(correct, FIG5_ORDER) == 74
    assert optimal_route_cost(merged) == 73
    assert flag_order_cost(merged, WRONG_ORDER) == 78  # the paper's wrong sequence


def test_point_graph_links():
    g = point_graph(load_map("correct"))
    assert g.start.startswith("halla-start")
    assert not any(a == g.goal for a, _ in g.links)  # nothing leaves the goal
    assert all(d >= 1 for d in g.links.values())


def test_shipped_cost_pddl_reads_and_is_cost_optimal():
    task = load_task(pddl_path("flags-costs/domain.pddl"), pddl_path("flags-costs/problem.pddl"))
    assert task.uses_costs
    plan = solve(task, "fast-downward-opt", timeout=60)
    assert plan.status == "optimal" and plan.cost == 74


def test_shipped_files_match_the_generator(tmp_path):
    from planshape.envs.flag_costs import write_cost_pddl

    for pair, name in (("correct", "problem.pddl"), ("wrong-sequence", "problem-merged-hall.pddl")):
        dom, prob = write_cost_pddl(pair, tmp_path / pair)
        assert prob.read_text() == pddl_path(f"flags-costs/{name}").read_text()
        assert dom.read_text() == pddl_path("flags-costs/domain.pddl").read_text()


def test_cost_aware_plan_correct_maze():
    cap = cost_aware_plan("correct")
    assert cap.cost == 74
    assert flag_order_cost(load_map("correct"), cap.flags) == 74
    assert cap.states[0] == frozenset({"robot-in(halla)"})
    assert len(cap.states) == 17  # the same 16 abstract changes as a unit-cost optimal plan
    assert list(cap.step_values) == sorted(cap.step_values) and cap.step_values[0] == 0
    assert cap.potential.scale == pytest.approx(600 / cap.step_values[-1])
    assert cap.potential.step_of(cap.states[-1]) == len(cap.states) - 1


@pytest.mark.slow
def test_cost_aware_plan_repairs_wrong_sequence_and_learns():
    from planshape.experiments.studies.learning import cost_aware_learning

    cap = cost_aware_plan("wrong-sequence", "symk-opt")
    assert cap.cost == 73 and cap.flags[-1] == "flagd"
    res = cost_aware_learning("wrong-sequence", "sarsa", runs=2, episodes=300)
    assert res["cost"] == 73 and res["runs"] == 2 and res["window"] == 60
    # The repaired order is learnt: most flags are collected in the last fifth of a short run.
    assert res["flags_order"].split()[-1] == "flagd" and res["flags_mean"] > 4
