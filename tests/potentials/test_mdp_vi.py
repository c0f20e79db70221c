"""mdp-vi: Section III-B read literally, Φ(z) = V(z) with R on entering the goal and discount γ_vi."""

from __future__ import annotations

import numpy as np
import pytest

from planshape import ConfigurationError, build_potential, load_task
from planshape.envs import load_map
from planshape.envs.flag_maze import abstract_state
from planshape.experiments.compiled.tabulate import abstract_atoms, tabulate
from planshape.potentials import enumerate_abstract_states
from planshape.potentials.mdp import MDPVIPotential, goal_value_iteration

PREDS = ("robot-in", "taken")
ALL_FLAGS = [f"flag{x}" for x in "abcdef"]
Z0 = abstract_state("halla", [])
GOAL = abstract_state("roomd", ALL_FLAGS)


@pytest.fixture(scope="module")
def space(flags_task):
    return enumerate_abstract_states(flags_task, predicates=PREDS)


@pytest.fixture(scope="module")
def vi(flags_task, space):
    return build_potential("mdp-vi", flags_task, predicates=PREDS, space=space)


def test_goal_is_worth_r_and_the_start_r_gamma_to_the_16(vi):
    assert vi(GOAL) == 100.0
    assert vi(Z0) == pytest.approx(100.0 * 0.99**16, rel=1e-12)
    assert vi.v0 == pytest.approx(85.14577710948755, rel=1e-12)
    values = list(vi.table.values())
    assert max(values) == 100.0
    assert min(values) == pytest.approx(100.0 * 0.99**17)  # the farthest states are 17 steps away


def test_every_state_is_r_gamma_to_its_distance(flags_task, space):
    pot = MDPVIPotential(flags_task, vi_reward=7.0, vi_gamma=0.9, predicates=PREDS, space=space)
    expected = 7.0 * 0.9 ** space.distance
    np.testing.assert_allclose(pot.values, expected, rtol=1e-12)
    assert len(pot.table) == 448


def test_neighbours_along_the_optimal_plan_differ_by_about_one(vi, fig5_plan):
    phis = [vi(frozenset(z)) for z in fig5_plan.states]
    steps = np.diff(phis)
    n = len(steps)
    assert n == 16
    # Step k of the plan enters a state 16 - (k + 1) steps from the goal: Φ rises by R(1 − γ)γ^(15 − k).
    np.testing.assert_allclose(steps, [100 * 0.01 * 0.99 ** (15 - k) for k in range(n)], rtol=1e-9)
    assert np.all((steps > 0.85) & (steps <= 1.0 + 1e-12))


def test_relative_starts_at_zero(flags_task, space, vi):
    rel = build_potential("mdp-vi", flags_task, predicates=PREDS, space=space, relative=True)
    assert rel(Z0) == 0.0
    assert rel(GOAL) == pytest.approx(100.0 - vi.v0)
    for z, value in vi.table.items():
        assert rel(z) == pytest.approx(value - vi.v0, abs=1e-12)
    assert "relative" in repr(rel)


def test_auto_scale_divides_by_the_highest_value(flags_task, space, vi):
    auto = build_potential("mdp-vi", flags_task, predicates=PREDS, space=space, scale="auto", max_return=600)
    assert auto.scale == 6.0
    assert auto(GOAL) == 600.0
    rel = build_potential("mdp-vi", flags_task, predicates=PREDS, space=space, scale="auto", max_return=600,
                          relative=True)
    assert rel.scale == pytest.approx(600 / (100 - vi.v0))
    assert rel(GOAL) == pytest.approx(600.0)
    assert vi.scale == 1.0  # the default: V used directly


# A one-way door into a trap: from roomT the goal cannot be reached.
TRAP_DOMAIN = """
(define (domain trap)
  (:requirements :strips :typing)
  (:types area)
  (:predicates (robot-in ?a - area) (next-to ?a ?b - area))
  (:action move :parameters (?a ?b - area)
    :precondition (and (robot-in ?a) (next-to ?a ?b))
    :effect (and (robot-in ?b) (not (robot-in ?a)))))
"""
TRAP_PROBLEM = """
(define (problem trap1) (:domain trap)
  (:objects hall roomg roomt - area)
  (:init (robot-in hall) (next-to hall roomg) (next-to roomg hall) (next-to hall roomt))
  (:goal (robot-in roomg)))
"""


def test_states_that_cannot_reach_the_goal_get_zero():
    task = load_task(TRAP_DOMAIN, TRAP_PROBLEM)
    pot = build_potential("mdp-vi", task)
    assert pot(frozenset({"robot-in(roomg)"})) == 100.0
    assert pot(frozenset({"robot-in(hall)"})) == pytest.approx(99.0)
    assert pot(frozenset({"robot-in(roomt)"})) == 0.0
    rel = build_potential("mdp-vi", task, relative=True)
    assert rel(frozenset({"robot-in(roomt)"})) == pytest.approx(-99.0)
    assert rel(frozenset({"robot-in(hall)"})) == 0.0


def test_value_iteration_on_a_chain():
    # 0 -> 1 -> 2 (goal); 3 is a dead end reachable from 0.
    v = goal_value_iteration([[1, 3], [2], [], []], np.array([False, False, True, False]), 10.0, 0.5)
    np.testing.assert_array_equal(v, [2.5, 5.0, 10.0, 0.0])


@pytest.mark.parametrize(
    ("options", "shown"),
    [
        ({"vi_gamma": 1.0}, "got 1.0"),
        ({"vi_gamma": 0.0}, "got 0.0"),
        ({"vi_gamma": -0.5}, "got -0.5"),
        ({"vi_gamma": True}, "got True"),
        ({"vi_gamma": "0.99"}, "got '0.99'"),
        ({"vi_reward": 0.0}, "got 0.0"),
        ({"vi_reward": -100}, "got -100"),
        ({"vi_reward": float("inf")}, "got inf"),
        ({"vi_reward": float("nan")}, "got nan"),
        ({"relative": "yes"}, "got 'yes'"),
    ],
)
def test_bad_parameters_are_refused_with_the_value(flags_task, space, options, shown):
    with pytest.raises(ConfigurationError, match=shown):
        build_potential("mdp-vi", flags_task, predicates=PREDS, space=space, **options)


def test_misspelt_option_is_refused(flags_task, space):
    with pytest.raises(ConfigurationError, match="did you mean 'vi_gamma'"):
        build_potential("mdp-vi", flags_task, predicates=PREDS, space=space, vi_gama=0.9)


@pytest.mark.parametrize("relative", [False, True])
def test_tabulated_table_equals_the_potential_on_every_abstract_state(flags_task, space, relative):
    pot = build_potential("mdp-vi", flags_task, predicates=PREDS, space=space, relative=relative, scale="auto",
                          max_return=600)
    fmap = load_map("correct")
    zs = abstract_atoms(fmap.area_names, fmap.flag_names)
    shaping = tabulate(pot, fmap, 0.99, zero_terminal=False)
    assert shaping.plan_step is None
    assert len(zs) == 448
    np.testing.assert_array_equal(shaping.static_phi, [pot(z) for z in zs])
    assert shaping.static_phi.max() == pytest.approx(600.0)
