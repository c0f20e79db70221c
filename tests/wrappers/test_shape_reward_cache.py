"""The fast path of ShapeReward: remembered canonical atoms, views and plan steps give the same numbers."""

import gymnasium as gym
import numpy as np
import pytest

import planshape
from paths import FIG5, FLAGS_DOMAIN, FLAGS_PROBLEM
from planshape import Abstraction, PlanPotential, canonical_set
from planshape.atoms import CanonicalCache
from planshape.envs import flag_maze_abstraction


@pytest.mark.parametrize("atoms", [
    ["Robot-In(HallA)", ("taken", "flagC")],
    ("robot-in", "halla"),  # a tuple is one atom, as for canonical_set
    "(robot-in halla)",
    frozenset({"robot-in(halla)", "taken(flagc)"}),
    {"robot-in(halla)"},
    [["robot-in", "halla"]],  # unhashable atoms: no memory, same answer
    [],
])
def test_the_cache_agrees_with_canonical_set(atoms):
    cache = CanonicalCache()
    assert cache(atoms) == canonical_set(atoms)
    assert cache(atoms) == canonical_set(atoms)  # the remembered answer too


def test_generators_are_read_once():
    cache = CanonicalCache()
    assert cache(a for a in ["robot-in(halla)", "taken(flaga)"]) == {"robot-in(halla)", "taken(flaga)"}


def test_a_list_changed_in_place_gives_its_new_atoms():
    # An abstraction that reuses one list object must not get the previous step's answer.
    cache = CanonicalCache()
    atoms = ["robot-in(halla)"]
    assert cache(atoms) == {"robot-in(halla)"}
    atoms[0] = "robot-in(hallb)"
    assert cache(atoms) == {"robot-in(hallb)"}


def test_a_list_and_a_tuple_with_the_same_items_differ():
    cache = CanonicalCache()
    assert cache(["has-key", "in(left)"]) == {"has-key()", "in(left)"}
    assert cache(("has-key", "in(left)")) == {"has-key(in(left))"}  # a tuple is one atom
    assert cache(("in", "left")) == {"in(left)"}
    assert cache(["in", "left"]) == {"in()", "left()"}


def test_the_memory_is_bounded():
    cache = CanonicalCache(max_size=3)
    for i in range(10):
        assert cache([f"at(c{i})"]) == {f"at(c{i})"}
    assert len(cache._memo_items) <= 3


def test_then_is_applied_once_per_distinct_report():
    calls = []
    cache = CanonicalCache(then=lambda z: calls.append(z) or z)
    for _ in range(5):
        cache(["at(a)"])
    assert calls == [frozenset({"at(a)"})]


def test_views_follow_replaced_predicates(fig5_plan):
    pot = PlanPotential(fig5_plan.states, predicates=["robot-in", "taken"])
    z = frozenset({"robot-in(halla)", "taken(flaga)"})
    assert pot.view(z) == z
    pot.predicates = frozenset({"robot-in"})
    assert pot.view(z) == {"robot-in(halla)"}


def test_a_replaced_plan_is_not_read_from_the_lookup(fig5_plan):
    pot = PlanPotential(fig5_plan.states, predicates=["robot-in", "taken"])
    hallb = frozenset({"robot-in(hallb)"})
    pot(hallb)
    assert pot.info()["plan_step"] == 1
    other = PlanPotential([{"robot-in(halla)"}, {"robot-in(roomb)"}, {"robot-in(hallb)"}], predicates=["robot-in"])
    pot._step, pot.step_values = other._step, other.step_values
    pot(hallb)
    assert pot.info()["plan_step"] == 2


def test_the_fast_path_gives_the_numbers_of_the_plain_path(flags_task, fig5_plan):
    # The same walk through the wrapper and by hand (abstraction -> canonical atoms -> Fig. 1), F bit for bit.
    env = planshape.shape_env(gym.make("planshape/FlagMaze-v0"), FLAGS_DOMAIN, FLAGS_PROBLEM,
                              abstraction=flag_maze_abstraction, gamma=0.99, plan_file=FIG5, scale=2.5)
    ref = PlanPotential(fig5_plan.states, scale=2.5, predicates=["robot-in", "taken"])
    plain = Abstraction(flag_maze_abstraction.fn, predicates=["robot-in", "taken"])
    actions = np.random.default_rng(5).integers(0, 8, 3000).tolist()
    obs, info = env.reset(seed=0)
    ref.reset()
    phi = ref(plain(obs, info))
    shaped = []
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        phi2 = ref(plain(obs, info))
        expected = info["planshape"]["env_reward"] + (0.99 * (0.0 if term else phi2) - phi)
        assert r == expected and info["planshape"]["potential"] == phi2
        shaped.append(info["planshape"]["shaping"])
        phi = phi2
        if term or trunc:
            obs, info = env.reset()
            ref.reset()
            phi = ref(plain(obs, info))
    assert len(set(shaped)) > 2  # the walk met several potentials
    assert ref.max == env.potential.max
