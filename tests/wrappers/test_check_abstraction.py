"""check_abstraction: a run of the shaped env, and a report that names the silent failures."""

import copy

import gymnasium as gym
import pytest
from gymnasium.wrappers import TimeLimit

import planshape
from corridor_env import Corridor, corridor_atoms
from paths import FIG5, FLAGS_DOMAIN, FLAGS_PROBLEM
from planshape import Abstraction, ConfigurationError, ShapeReward, check_abstraction
from planshape.envs import flag_maze_abstraction


def _flag_env(abstraction=flag_maze_abstraction, max_steps=200, **kw):
    return planshape.shape_env(gym.make("planshape/FlagMaze-v0", max_episode_steps=max_steps), FLAGS_DOMAIN,
                               FLAGS_PROBLEM, abstraction=abstraction, gamma=0.99, plan_file=FIG5, **kw)


def test_a_good_abstraction_passes_and_the_report_reads_well():
    env = _flag_env()
    report = check_abstraction(env, steps=600, seed=0)
    assert report.ok, report
    assert report.steps == 600 and report.episodes == len(report.start_matched) >= 3  # episodes of <= 200 steps
    assert len(report.states) > 3 and report.plan_states >= 2
    assert 0 in report.plan_steps.values() and max(report.plan_steps.values()) >= 1
    assert report.start_matched == [True] * report.episodes
    assert report.start_state == {"robot-in(halla)"}
    assert report.phi_min == 0 and report.phi_max >= 1
    assert report.unreported_predicates == {"flag-in"}  # the abstraction reports robot-in and taken only
    assert report.never_reported <= env.task.fluents and not any(a.startswith("flag-in") for a in report.never_reported)
    text = str(report)
    assert "no problems found" in text and "abstract states seen" in text and "matched at" in text
    assert "flag-in" in text


def test_the_check_runs_on_a_copy_and_is_deterministic():
    env = _flag_env()
    first = check_abstraction(env, steps=300, seed=3)
    assert env.potential.max == {}  # the env's own potential never ran
    assert env.unwrapped.cell == env.unwrapped.start_cell
    again = check_abstraction(env, steps=300, seed=3)
    assert again.states == first.states and again.plan_steps == first.plan_steps
    other = check_abstraction(env, steps=300, seed=4)
    assert other.states != first.states


def test_copy_env_false_runs_on_the_env_and_resets_the_potentials_memory():
    env = _flag_env()
    report = check_abstraction(env, steps=300, seed=0, copy_env=False)
    assert report.steps == 300
    assert env.potential.max == {}  # Fig. 1's Max was filled by the run and forgotten afterwards
    assert len(report.states) > report.plan_states  # the run left the plan, so Max had entries


def test_given_actions_follow_a_route():
    env = _flag_env()
    route = [2, 2, 0, 0, 6]  # into hallB (plan step 1), then into roomA (off the plan)
    report = check_abstraction(env, actions=route)
    assert report.steps == len(route)
    assert report.plan_steps == {frozenset({"robot-in(halla)"}): 0, frozenset({"robot-in(hallb)"}): 1}
    assert frozenset({"robot-in(rooma)"}) in report.states
    policy = check_abstraction(env, steps=4, actions=lambda obs: 2)
    assert policy.steps == 4 and frozenset({"robot-in(hallb)"}) in policy.states
    with pytest.raises(ConfigurationError, match="actions holds only 5"):
        check_abstraction(env, steps=10, actions=route)
    with pytest.raises(ConfigurationError, match="actions is empty"):
        check_abstraction(env, actions=[])


def test_a_fluent_never_reported_is_a_start_mismatch_problem(corridor_task):
    plan = planshape.solve(corridor_task, "bfs")
    assert corridor_task.is_goal(plan.states[-1])
    pot = planshape.build_potential("plan", corridor_task, plan)  # compared on every fluent, key-in included
    env = ShapeReward(TimeLimit(Corridor(), 20), pot, 0.9, abstraction=corridor_atoms, task=corridor_task)
    report = check_abstraction(env, steps=200, seed=0)
    assert not report.ok
    assert report.start_matched and not any(report.start_matched)
    assert report.start_mismatches == [frozenset({"in(left)"})]
    assert report.never_reported == {"key-in(right)"}
    problem = next(p for p in report.problems if "start state" in p)
    assert "{in(left), key-in(right)}" in problem and ":init" in problem
    assert any("key-in(right)" in w for w in report.warnings)
    assert any("not the plan's start state" in w for w in report.warnings)  # the wrapper's own warning, captured


def test_a_constant_potential_is_a_problem():
    stuck = Abstraction(lambda obs, info: ["robot-in(halla)"], predicates=["robot-in", "taken"])
    report = check_abstraction(_flag_env(stuck), steps=100, seed=0)
    assert not report.ok and len(report.states) == 1
    assert any("Φ was 0 at every one of the 1 abstract state(s)" in p for p in report.problems)
    assert any("no plan state past the start" in w for w in report.warnings)


def test_no_plan_state_is_a_problem():
    # A flag reported as taken from the start: the plan takes flag F only after C and E, so no state is a plan state.
    off = Abstraction(lambda obs, info: [f"robot-in({info['area']})", "taken(flagf)"], predicates=["robot-in", "taken"])
    report = check_abstraction(_flag_env(off), steps=200, seed=0)
    assert report.plan_states == 0
    assert any("no state seen was a plan state" in p for p in report.problems)
    assert any("not the plan's start state" in p for p in report.problems)


def test_an_unknown_atom_stops_the_run_and_is_reported():
    typo = Abstraction(lambda obs, info: ["robot-in(hallz)"], predicates=["robot-in"])
    report = check_abstraction(_flag_env(typo), steps=50)
    assert report.steps == 0 and not report.ok
    assert any("AbstractionError" in p and "hallz" in p for p in report.problems)


class NoCopy(gym.Wrapper):
    def __deepcopy__(self, memo):
        raise TypeError("this env holds a window")


def test_an_env_that_cannot_be_copied_says_what_to_do():
    env = NoCopy(_flag_env())
    with pytest.raises(ConfigurationError, match="cannot copy the env.*copy_env=False"):
        check_abstraction(env, steps=5)
    report = check_abstraction(env, steps=5, copy_env=False)
    assert report.steps == 5


def test_bad_arguments_are_refused():
    with pytest.raises(ConfigurationError, match="needs an env with a ShapeReward"):
        check_abstraction(gym.make("planshape/FlagMaze-v0"))
    env = _flag_env()
    for kwargs, match in [({"steps": 0}, "steps must be a positive int, got 0"),
                          ({"seed": 1.5}, "seed must be an int or None"),
                          ({"actions": "NNE"}, "actions must be None"),
                          ({"copy_env": 1}, "copy_env must be True or False")]:
        with pytest.raises(ConfigurationError, match=match):
            check_abstraction(env, **kwargs)


def test_a_copy_of_a_shaped_env_checks_the_same():
    env = _flag_env()
    assert check_abstraction(copy.deepcopy(env), steps=100).states == check_abstraction(env, steps=100).states
