"""tabulate(): the engine tables reproduce the potential objects (Fig. 1 reimplemented over tables)."""

from __future__ import annotations

import numpy as np
import pytest

from planshape import load_task, solve
from planshape.envs import load_map
from planshape.errors import ConfigurationError
from planshape.experiments.compiled.tabulate import abstract_atoms, tabulate
from planshape.potentials import PlanPotential, WeightedSum, build_potential, potential_options
from planshape.resources import pddl_path


@pytest.fixture(scope="module")
def knowledge():
    task = load_task(pddl_path("flags/domain.pddl"), pddl_path("flags/problem.pddl"))
    plan = solve(task, "file", plan_file=pddl_path("flags/plans/fig5.plan"))
    return task, plan, load_map("correct")


def fig1_tables(shaping, ids: list[int], max_table: np.ndarray) -> list[float]:
    """Fig. 1 over the engine's tables, in numpy (one episode; ``max_table`` persists)."""
    plan = shaping.plan_step
    static = shaping.static_phi
    last = 0.0
    out = []
    for z in ids:
        value = 0.0
        if plan is not None and shaping.plan_weight != 0:
            if plan[z] >= 0:
                last = value = float(plan[z])
            elif shaping.strict:
                value = 0.0
            elif last > max_table[z]:
                max_table[z] = last
                value = last
            else:
                last = value = max_table[z]
        out.append(shaping.plan_weight * value + static[z])
    return out


@pytest.mark.parametrize("name", ["plan", "plan-strict", "mdp", "mdp-path", "goal-count", "composed"])
def test_tables_match_potential(knowledge, name):
    task, plan, fmap = knowledge
    options = {"count_predicates": ("taken",)} if "count_predicates" in potential_options(name) else {}
    pot = build_potential(name, task, plan, scale="auto", max_return=600, predicates=("robot-in", "taken"), **options)
    shaping = tabulate(pot, fmap, 0.99)
    zs = abstract_atoms(fmap.area_names, fmap.flag_names)
    rng = np.random.default_rng(5)
    plan_ids = [i for i, z in enumerate(zs) if any(z == frozenset(p) for p in plan.states)]
    max_table = np.zeros(len(zs))
    pot.reset_memory()
    for _ in range(30):
        # Mix plan states (to move Fig. 1's "last") with random states.
        ids = [int(rng.choice(plan_ids)) if rng.random() < 0.4 else int(rng.integers(len(zs))) for _ in range(40)]
        pot.reset()
        expected = [pot(zs[i]) for i in ids]
        got = fig1_tables(shaping, ids, max_table)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-9)


def test_none_and_errors(knowledge):
    task, plan, fmap = knowledge
    s = tabulate(None, fmap, 0.99)
    assert s.plan_step is None and s.plan_weight == 0.0
    p = PlanPotential(plan.states, scale=2.0)
    with pytest.raises(ConfigurationError):
        tabulate(WeightedSum([(1.0, p), (1.0, PlanPotential(plan.states))]), fmap, 0.99)
    with pytest.raises(ConfigurationError):
        tabulate(PlanPotential(plan.states, step_values=[0.5 * i for i in range(len(plan.states))]), fmap, 0.99)
    with pytest.raises(ConfigurationError):
        tabulate(p, object(), 0.99)


def test_weights_and_integer_step_values(knowledge):
    task, plan, fmap = knowledge
    values = [3 * i for i in range(len(plan.states))]
    s = tabulate(
        WeightedSum(
            [(0.5, PlanPotential(plan.states, scale=2.0, step_values=values, predicates=("robot-in", "taken")))]
        ),
        fmap,
        0.9,
    )
    assert s.plan_weight == pytest.approx(1.0)
    assert sorted(int(v) for v in s.plan_step[s.plan_step >= 0]) == values
    assert s.gamma == 0.9
