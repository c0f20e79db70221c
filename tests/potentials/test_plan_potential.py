import pytest

from planshape import ConfigurationError, PlanPotential

FLAGS = ("robot-in", "taken")


def z(area, *flags):
    return frozenset({f"robot-in({area})"} | {f"taken(flag{f})" for f in flags})


@pytest.fixture
def fig5_potential(fig5_plan):
    return PlanPotential(fig5_plan.states, predicates=FLAGS)


def test_fig5_values_named_in_the_paper(fig5_potential):
    p = fig5_potential
    assert p.step_of(z("roome", "c", "e", "f")) == 6
    assert p.step_of(z("roomb", "c", "e", "f")) == 9
    assert p.step_of(z("halla")) == 0
    assert p.step_of(z("roomd", *"abcdef")) == 16
    assert p.step_of(z("roomd")) is None


def test_repeated_state_keeps_last_step():
    traj = [{"at(a)"}, {"at(b)"}, {"at(a)"}, {"at(c)"}]
    p = PlanPotential(traj)
    assert p.step_of(frozenset({"at(a)"})) == 2
    assert p.max_step == 3


def test_fig1_last_and_max_across_two_episodes():
    a, b, c, x, y = (frozenset({f"at({n})"}) for n in "abcxy")
    p = PlanPotential([a, b, c], scale=2.0)
    # Episode 1: a -> b -> x (non-plan, reached from step 1) -> c -> y (reached from step 2).
    p.reset()
    assert [p(s) for s in (a, b, x, c, y)] == [0, 2, 2, 4, 4]
    assert p.max == {x: 1, y: 2}
    # Episode 2: last restarts at 0; entering x from step 0 returns Max(x) = 1 and raises last to 1.
    p.reset()
    assert p(a) == 0
    assert p(x) == 2  # Max(x)*scale, and last = Max(x)
    assert p.last == 1
    assert p(y) == 4  # last (1) < Max(y) (2): last = 2
    assert p.last == 2
    assert p(x) == 4  # last (2) > Max(x) (1): Max(x) = 2
    assert p.max[x] == 2
    p.reset_memory()
    assert p.max == {} and p.last == 0


def test_strict_variant_gives_zero_off_plan():
    a, b, x = (frozenset({f"at({n})"}) for n in "abx")
    p = PlanPotential([a, b], strict=True)
    assert [p(s) for s in (a, b, x, b)] == [0, 1, 0, 1]
    assert p.max == {}


def test_predicates_restrict_matching(fig5_plan):
    # Plan states hold flag-in too; a state reported on robot-in/taken still matches.
    p = PlanPotential(fig5_plan.states, predicates=FLAGS)
    assert p(z("hallb")) == 1
    full = PlanPotential(fig5_plan.states)
    assert full.step_of(z("hallb")) is None


def test_step_values_and_validation():
    a, b, c = (frozenset({f"at({n})"}) for n in "abc")
    p = PlanPotential([a, b, c], step_values=[0, 5, 7])
    assert [p(s) for s in (a, b, c)] == [0, 5, 7]
    with pytest.raises(ConfigurationError, match="one value per trajectory state"):
        PlanPotential([a, b], step_values=[0])
    with pytest.raises(ConfigurationError, match="at least one state"):
        PlanPotential([])
    with pytest.raises(ConfigurationError, match="'big'"):
        PlanPotential([a], scale="big")
