"""A shaped env's spec is JSON when shape_env was given names and paths, and gym.make re-makes it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import EnvSpec

import planshape
from paths import FIG5, FLAGS_DOMAIN, FLAGS_PROBLEM
from planshape.abstraction import abstraction_from_spec, abstraction_spec
from planshape.envs import flag_maze_abstraction
from planshape.errors import ConfigurationError
from planshape.wrappers.shape_env import ShapeRewardFromPDDL


def _rewards(env, seed=3, steps=5000):
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(steps):
        _, r, terminated, truncated, _ = env.step(int(rng.integers(env.action_space.n)))
        out.append(r)
        if terminated or truncated:
            env.reset()
    return np.array(out)


@pytest.mark.parametrize("abstraction", [
    flag_maze_abstraction,
    "planshape.envs.flag_maze:flag_maze_abstraction",
    planshape.from_info(robot_in="area", taken="flags"),  # the README's example
])
def test_spec_to_json_and_back_remakes_the_same_shaping(abstraction):
    env = planshape.shape_env(gym.make("planshape/FlagMaze-v0"), FLAGS_DOMAIN, FLAGS_PROBLEM,
                              abstraction=abstraction, gamma=0.99, plan_file=FIG5, potential={"plan": 1.0,
                              "goal-count": 0.5}, count_predicates=["taken"], scale="auto", max_return=600)
    assert isinstance(env, ShapeRewardFromPDDL)
    text = env.spec.to_json()
    assert "PlanPotential" not in text and str(FLAGS_DOMAIN) in text
    again = gym.make(EnvSpec.from_json(text))
    assert isinstance(again, ShapeRewardFromPDDL) and again.plan.actions == env.plan.actions
    np.testing.assert_array_equal(_rewards(again), _rewards(env))
    assert not np.array_equal(_rewards(env), _rewards(env.unwrapped))  # the shaping is in the rewards compared


def test_objects_keep_a_plain_shape_reward_whose_spec_is_not_json(flags_task, fig5_plan):
    env = planshape.shape_env(gym.make("planshape/FlagMaze-v0"), FLAGS_DOMAIN, FLAGS_PROBLEM,
                              abstraction=lambda obs, info: flag_maze_abstraction(obs, info),
                              gamma=0.99, plan=fig5_plan)
    assert type(env) is planshape.ShapeReward
    assert abstraction_spec(lambda obs, info: []) is None


def test_abstraction_specs_round_trip_and_bad_ones_are_refused():
    assert abstraction_spec(flag_maze_abstraction) == "planshape.envs.flag_maze:flag_maze_abstraction"
    info = planshape.from_info(robot_in="area", taken="flags")
    assert abstraction_spec(info) == {"from_info": {"robot-in": "area", "taken": "flags"}}
    assert abstraction_from_spec(abstraction_spec(info)).predicates == info.predicates
    assert abstraction_from_spec("planshape.envs.flag_maze:flag_maze_abstraction") is flag_maze_abstraction
    with pytest.raises(ConfigurationError, match="names nothing importable"):
        abstraction_from_spec("planshape.envs:no_such_thing")
    with pytest.raises(ConfigurationError, match="from_info"):
        abstraction_from_spec({"to_info": {}})
