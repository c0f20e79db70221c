"""ShapeReward keeps the task and plan it was built from, also when gymnasium re-makes it from its spec."""

import copy

import gymnasium as gym
import pytest

import planshape
from paths import FLAGS_DOMAIN, FLAGS_PROBLEM


@pytest.fixture(scope="module")
def shaped():
    return planshape.shape_env(
        gym.make("planshape/FlagMaze-v0"), FLAGS_DOMAIN, FLAGS_PROBLEM,
        abstraction=planshape.envs.flag_maze_abstraction, gamma=0.99, planner="fast-downward-opt",
    )


def test_task_and_plan_are_constructor_attributes(shaped):
    assert isinstance(shaped, planshape.ShapeReward)
    assert "taken(flaga)" in shaped.task.goal
    assert shaped.plan.length == 16
    assert len(shaped.potential.trajectory) == len(shaped.plan.states) == 17


def test_task_and_plan_survive_gym_make_of_the_spec(shaped):
    remade = gym.make(shaped.spec)
    wrapper = remade
    while not isinstance(wrapper, planshape.ShapeReward):
        wrapper = wrapper.env
    assert wrapper.plan is not None and wrapper.plan.actions == shaped.plan.actions
    assert wrapper.task is not None and wrapper.task.goal == shaped.task.goal


def test_shape_reward_without_a_plan_has_plan_none():
    env = gym.make("planshape/FlagMaze-v0")
    task = planshape.load_task(FLAGS_DOMAIN, FLAGS_PROBLEM)
    pot = planshape.build_potential("goal-count", task, predicates=("robot-in", "taken"), count_predicates=("taken",))
    w = planshape.ShapeReward(env, pot, 0.99, abstraction=planshape.envs.flag_maze_abstraction, task=task)
    assert w.task is task and w.plan is None
    assert copy.copy(w).task is task


def test_a_plan_that_is_not_a_plan_is_refused():
    env = gym.make("planshape/FlagMaze-v0")
    task = planshape.load_task(FLAGS_DOMAIN, FLAGS_PROBLEM)
    pot = planshape.build_potential("goal-count", task, predicates=("robot-in", "taken"), count_predicates=("taken",))
    with pytest.raises(planshape.ConfigurationError, match="plan must be a planshape Plan"):
        planshape.ShapeReward(env, pot, 0.99, abstraction=planshape.envs.flag_maze_abstraction, task=task,
                              plan=["move(a,b)"])
