"""build_potential(..., offset=c): Φ' = Φ + c for every registered potential, in Python and in the engine."""

from __future__ import annotations

from collections import deque

import gymnasium as gym
import numpy as np
import pytest

from planshape import ConfigurationError, ShapeReward, build_potential, shape_env
from planshape.envs import load_map
from planshape.envs.flag_maze import flag_maze_abstraction
from planshape.experiments.compiled.tabulate import abstract_atoms, tabulate
from planshape.potentials import POTENTIALS, enumerate_abstract_states, potential_options
from planshape.potentials.base import ConstantPotential, OffsetPotential, WeightedSum
from planshape.resources import pddl_path

PREDS = ("robot-in", "taken")
C = 84.0
NAMES = ["plan", "plan-strict", "mdp", "mdp-path", "mdp-vi", "goal-count", "composed"]


def options_for(name, task):
    shared = {"count_predicates": ["taken"], "end_atoms": ["robot-in(roomd)"], "reward_per_atom": 100.0}
    return {k: v for k, v in shared.items() if k in potential_options(name)}


def pair_of(name, task, plan, offset):
    """The potential without and with the offset, built alike."""
    kw = {"scale": "auto", "max_return": 600, "predicates": PREDS, **options_for(name, task)}
    return build_potential(name, task, plan, **kw), build_potential(name, task, plan, offset=offset, **kw)


@pytest.fixture(scope="module")
def zs():
    fmap = load_map("correct")
    return abstract_atoms(fmap.area_names, fmap.flag_names)


def test_every_registered_potential_takes_an_offset(flags_task, fig5_plan):
    # The list above must cover the registry, so a new potential is tested here too.
    assert set(NAMES) | {"mdp-return"} == set(POTENTIALS)
    for name in POTENTIALS:
        base, moved = pair_of(name, flags_task, fig5_plan, 5.0)
        assert isinstance(moved, OffsetPotential) and moved.base is not base and moved.offset == 5.0
        assert "offset" not in potential_options(name)  # applied by build_potential, not a builder's option


@pytest.mark.parametrize("name", NAMES)
def test_offset_adds_c_on_every_abstract_state_keeping_fig1_memory(flags_task, fig5_plan, zs, name):
    base, moved = pair_of(name, flags_task, fig5_plan, C)
    plan_ids = [i for i, z in enumerate(zs) if any(z == frozenset(p) for p in fig5_plan.states)]
    rng = np.random.default_rng(3)
    base.reset_memory()
    moved.reset_memory()
    diffs = []
    for _ in range(20):
        base.reset()
        moved.reset()
        # Plan states move Fig. 1's "last", the others exercise its Max memory.
        for _ in range(30):
            i = int(rng.choice(plan_ids)) if rng.random() < 0.4 else int(rng.integers(len(zs)))
            diffs.append(moved(zs[i]) - base(zs[i]))
    for z in zs:  # and every abstract state once, after that history
        diffs.append(moved(z) - base(z))
    np.testing.assert_allclose(diffs, C, rtol=0, atol=1e-9)
    assert moved.info() == base.info()
    assert moved.is_static == base.is_static and moved.follows_plan == base.follows_plan
    assert moved.start_state() == base.start_state()


@pytest.mark.parametrize("name", NAMES)
def test_tabulate_carries_the_offset(flags_task, fig5_plan, zs, name):
    fmap = load_map("correct")
    base, moved = pair_of(name, flags_task, fig5_plan, C)
    t0, t1 = tabulate(base, fmap, 0.99), tabulate(moved, fmap, 0.99)
    np.testing.assert_allclose(t1.static_phi, t0.static_phi + C, rtol=0, atol=1e-9)
    assert t1.plan_weight == t0.plan_weight and t1.strict == t0.strict
    if t0.plan_step is None:
        assert t1.plan_step is None
        # Static potentials: the table is the Python potential, offset included.
        np.testing.assert_allclose(t1.static_phi, [moved(z) for z in zs], rtol=0, atol=1e-9)
    else:
        np.testing.assert_array_equal(t1.plan_step, t0.plan_step)
        # Fig. 1 over the tables, as the engine computes it, against the Python potential.
        rng = np.random.default_rng(8)
        max_table = np.zeros(len(zs))
        moved.reset_memory()
        for _ in range(10):
            moved.reset()
            last = 0.0
            for _ in range(40):
                z = int(rng.integers(len(zs)))
                value = 0.0
                if t1.plan_step[z] >= 0:
                    last = value = float(t1.plan_step[z])
                elif not t1.strict:
                    if last > max_table[z]:
                        max_table[z] = value = last
                    else:
                        last = value = max_table[z]
                assert t1.plan_weight * value + t1.static_phi[z] == pytest.approx(moved(zs[z]), abs=1e-9)


def route_to_goal(env):
    """The actions of a shortest walk from the start to the goal cell (BFS over the env's own arrays)."""
    base = env.unwrapped
    prev = {base.start_cell: None}
    queue = deque([base.start_cell])
    while queue:
        cell = queue.popleft()
        if cell == base.goal_cell:
            break
        for a, nxt in enumerate(base.next_cell[cell]):
            if int(nxt) not in prev:
                prev[int(nxt)] = (cell, a)
                queue.append(int(nxt))
    actions, cell = [], base.goal_cell
    while prev[cell] is not None:
        cell, a = prev[cell]
        actions.append(a)
    return actions[::-1]


@pytest.mark.parametrize("zero_terminal", [True, False])
def test_shaping_changes_by_minus_one_minus_gamma_c_per_step(flags_task, fig5_plan, zero_terminal):
    gamma = 0.99
    fs = []
    for offset in (0.0, C):
        pot = build_potential("plan", flags_task, fig5_plan, scale="auto", max_return=600, predicates=PREDS,
                              offset=offset)
        env = ShapeReward(gym.make("planshape/FlagMaze-v0"), pot, gamma, abstraction=flag_maze_abstraction,
                          task=flags_task, zero_terminal=zero_terminal)
        env.reset(seed=0)
        out = []
        for a in route_to_goal(env):
            _, _, terminated, _, info = env.step(a)
            out.append((info["planshape"]["shaping"], terminated))
        assert out[-1][1] and not any(t for _, t in out[:-1])  # the walk ends in the goal
        fs.append(out)
    (f0, f1) = ([f for f, _ in o] for o in fs)
    delta = np.subtract(f1, f0)
    # F' − F = γ(Φ' − Φ)(s') − (Φ' − Φ)(s) = −(1 − γ)c on every step but the terminal one ...
    np.testing.assert_allclose(delta[:-1], -(1 - gamma) * C, rtol=0, atol=1e-9)
    # ... which is −c when Φ(terminal) is taken as 0, and −(1 − γ)c with the raw terminal potential.
    assert delta[-1] == pytest.approx(-C if zero_terminal else -(1 - gamma) * C, abs=1e-9)


def test_shape_env_passes_the_offset(flags_task):
    env = shape_env(gym.make("planshape/FlagMaze-v0"), pddl_path("flags/domain.pddl"),
                    pddl_path("flags/problem.pddl"), abstraction=flag_maze_abstraction, gamma=0.99,
                    potential="mdp-vi", relative=True, offset=16.0)
    _, info = env.reset(seed=0)
    assert info["planshape"]["potential"] == pytest.approx(16.0)  # relative: 0 at z0, then the level


def test_offset_zero_is_the_potential_itself(flags_task, fig5_plan):
    pot = build_potential("mdp", flags_task, predicates=PREDS, offset=0)
    assert type(pot).__name__ == "MDPPotential"


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), "84", True, None])
def test_bad_offset_is_refused_with_its_value(flags_task, bad):
    with pytest.raises(ConfigurationError, match="offset must be a finite number") as info:
        build_potential("goal-count", flags_task, offset=bad)
    assert repr(bad) in str(info.value)


def test_unknown_options_are_still_refused_beside_an_offset(flags_task):
    with pytest.raises(ConfigurationError, match="has no option 'offest'") as info:
        build_potential("goal-count", flags_task, offset=1.0, offest=1.0)
    assert "(besides scale, max_return, predicates and offset)" in str(info.value)


def test_offset_of_a_composed_potential_is_added_once(flags_task, fig5_plan):
    base, moved = pair_of("composed", flags_task, fig5_plan, 10.0)
    consts = [p for _, p in moved.terms if isinstance(p, ConstantPotential)]
    assert len(consts) == 1 and consts[0].value == 10.0
    assert isinstance(moved, WeightedSum) and len(moved.terms) == len(base.terms) + 1


def test_constant_potential_refuses_non_numbers():
    with pytest.raises(ConfigurationError, match="got 'x'"):
        ConstantPotential("x")
    with pytest.raises(ConfigurationError, match="moves a Potential"):
        OffsetPotential(3.0, 1.0)


def test_offset_with_a_precomputed_space(flags_task):
    space = enumerate_abstract_states(flags_task, predicates=PREDS)
    pot = build_potential("mdp-vi", flags_task, predicates=PREDS, space=space, offset=-85.0)
    assert pot.base.space is space
    assert pot(frozenset({"robot-in(roomd)"} | {f"taken(flag{x})" for x in "abcdef"})) == pytest.approx(15.0)


def test_a_problem_function_passes_the_offset_too():
    # EpisodePotential checks the options of each episode's potential: offset is one of everybody's.
    problem = str(pddl_path("flags/problem.pddl"))
    env = shape_env(gym.make("planshape/FlagMaze-v0"), str(pddl_path("flags/domain.pddl")), lambda obs, info: problem,
                    abstraction=flag_maze_abstraction, gamma=0.99, potential="mdp-vi", relative=True, offset=16.0)
    _, info = env.reset(seed=0)
    assert info["planshape"]["potential"] == pytest.approx(16.0)


def _start_potential(problem, potential, **options):
    env = shape_env(gym.make("planshape/FlagMaze-v0"), pddl_path("flags/domain.pddl"), problem,
                    abstraction=flag_maze_abstraction, gamma=0.99, potential=potential, **options)
    _, info = env.reset(seed=0)
    return info["planshape"]["potential"]


@pytest.mark.parametrize("fixed", [True, False], ids=["fixed-problem", "problem-function"])
@pytest.mark.parametrize("spec", [{"mdp": 1, "goal-count": 1}, {"mdp": 2.0}], ids=["combination", "weighted"])
def test_an_offset_moves_a_combination_or_a_weighted_potential_once(spec, fixed):
    # Before: a combination refused offset=, and a weight multiplied it (2Φ + 2c).
    problem = str(pddl_path("flags/problem.pddl"))
    given = problem if fixed else (lambda obs, info: problem)
    base = _start_potential(given, spec, scale=1.0)
    moved = _start_potential(given, spec, scale=1.0, offset=16.0)
    assert moved - base == pytest.approx(16.0)


def test_an_offset_moves_a_potential_object_too(flags_task):
    pot = build_potential("mdp-vi", flags_task, predicates=PREDS)
    base = _start_potential(pddl_path("flags/problem.pddl"), pot)
    assert _start_potential(pddl_path("flags/problem.pddl"), pot, offset=-5.0) - base == pytest.approx(-5.0)


def test_a_bad_offset_to_shape_env_is_refused_with_its_value():
    with pytest.raises(ConfigurationError, match="offset must be a finite number.*'16'"):
        _start_potential(pddl_path("flags/problem.pddl"), "plan", offset="16")
