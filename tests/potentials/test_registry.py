import inspect

import pytest

from planshape import ConfigurationError, StateLimitError, build_potential
from planshape.potentials import POTENTIALS, enumerate_abstract_states, potential_options
from planshape.potentials.registry import PotentialSpec

PREDS = ["robot-in", "taken"]

# What each potential takes beyond scale, max_return and predicates (the builders' docstrings say the same).
EXPECTED_OPTIONS = {
    "plan": {"step_values"},
    "plan-strict": {"step_values"},
    "mdp": {"max_states", "space"},
    "mdp-path": {"max_states", "space"},
    "goal-count": {"count_predicates"},
    "composed": {"count_predicates", "step_values"},
    "mdp-return": {"end_atoms", "count_predicates", "reward_per_atom", "mdp_gamma", "max_states", "space"},
    "mdp-vi": {"vi_reward", "vi_gamma", "relative", "max_states", "space"},
}


def test_each_potential_declares_exactly_its_options():
    assert set(POTENTIALS) == set(EXPECTED_OPTIONS)
    for name, expected in EXPECTED_OPTIONS.items():
        assert potential_options(name) == frozenset(expected), name
        doc = inspect.getdoc(POTENTIALS[name].build)
        assert all(option in doc for option in expected), name


def test_a_builder_may_not_take_arbitrary_options():
    def sloppy(task, plan, *, scale, max_return, predicates, **_):  # pragma: no cover - never called
        raise AssertionError

    with pytest.raises(TypeError, match="must declare its options"):
        PotentialSpec("sloppy", False, "takes anything", sloppy)


def test_misspelt_option_is_refused_naming_the_closest(flags_task):
    with pytest.raises(ConfigurationError) as info:
        build_potential("goal-count", flags_task, count_predicate=["taken"], predicates=PREDS)
    msg = str(info.value)
    assert "'goal-count'" in msg
    assert "'count_predicate'" in msg
    assert "did you mean 'count_predicates'" in msg
    assert "its options are: count_predicates" in msg


def test_misspelt_options_are_all_named(flags_task):
    with pytest.raises(ConfigurationError) as info:
        build_potential("mdp", flags_task, max_state=10, colour="red")
    msg = str(info.value)
    assert "'max_state' (did you mean 'max_states'?)" in msg
    assert "'colour'" in msg
    assert "its options are: max_states, space" in msg


@pytest.mark.parametrize("name", ["plan", "plan-strict", "mdp", "mdp-path"])
def test_option_of_another_potential_is_refused(flags_task, fig5_plan, name):
    with pytest.raises(ConfigurationError) as info:
        build_potential(name, flags_task, fig5_plan, predicates=PREDS, count_predicates=["taken"])
    msg = str(info.value)
    assert f"potential {name!r} does not take option 'count_predicates'" in msg
    assert "an option of goal-count, composed, mdp-return" in msg
    assert "potential_options" in msg


def test_strict_is_not_an_option_of_plan(flags_task, fig5_plan):
    # plan-strict is the strict variant; plan used to swallow strict= as well.
    with pytest.raises(ConfigurationError, match="has no option 'strict'"):
        build_potential("plan", flags_task, fig5_plan, strict=True)


def test_options_are_checked_before_the_plan(flags_task):
    with pytest.raises(ConfigurationError, match="'step_value'"):
        build_potential("plan", flags_task, step_value=[0, 1])


def test_potential_options_of_unknown_name(flags_task):
    with pytest.raises(ConfigurationError, match="did you mean 'goal-count'"):
        potential_options("goal-cont")


def test_filtering_one_set_of_options_builds_every_potential(flags_task, fig5_plan):
    # What a caller holding one set of options for several potentials does.
    shared = {"count_predicates": ["taken"], "end_atoms": ["robot-in(roomd)"], "reward_per_atom": 100.0}
    for name in POTENTIALS:
        mine = {k: v for k, v in shared.items() if k in potential_options(name)}
        pot = build_potential(name, flags_task, fig5_plan, scale="auto", max_return=600, predicates=PREDS, **mine)
        assert pot(frozenset({"robot-in(roomd)"} | {f"taken(flag{x})" for x in "abcdef"})) > 0


def test_declared_options_reach_the_potential(flags_task, fig5_plan):
    values = [2 * i for i in range(fig5_plan.length + 1)]
    plan = build_potential("plan", flags_task, fig5_plan, scale="auto", max_return=600, step_values=values)
    assert plan.scale == 600 / 32
    for name in ("mdp", "mdp-path"):
        with pytest.raises(StateLimitError, match="more than 10 states"):
            build_potential(name, flags_task, predicates=PREDS, max_states=10)
    space = enumerate_abstract_states(flags_task, predicates=PREDS)
    assert build_potential("mdp", flags_task, predicates=PREDS, space=space).space is space
    goals = build_potential("goal-count", flags_task, count_predicates=["robot-in"])
    assert goals.goal_atoms == frozenset({"robot-in(roomd)"})
