"""ShapeReward refuses misuse with a planshape error that names the culprit (issue 12 §4).

Bad abstraction reports, bad env rewards, steps outside an episode, numpy discounts, nan
rewards and pickling of the shipped abstractions.
"""

import math
import pickle
import warnings
from fractions import Fraction

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.wrappers import TimeLimit, TransformReward

import planshape
from corridor_env import DOMAIN, PROBLEM, Corridor, corridor_atoms
from paths import FIG5, FLAGS_DOMAIN, FLAGS_PROBLEM
from planshape import Abstraction, AbstractionError, ConfigurationError, PlanshapeError, ShapeReward
from planshape.atoms import CanonicalCache, canonical_set
from planshape.envs import FlagMazeEnv, flag_maze_abstraction
from planshape.wrappers.shape_reward import EnvRewardError, ResetNeededError

CORRIDOR_ABS = Abstraction(corridor_atoms, predicates=["in", "has-key"], name="corridor_atoms")


def _corridor(env: gym.Env | None = None, **kwargs) -> ShapeReward:
    shaped = planshape.shape_env(env if env is not None else Corridor(), DOMAIN, PROBLEM, abstraction=CORRIDOR_ABS,
                                 gamma=0.99, planner="bfs", **kwargs)
    assert shaped.task.is_goal(shaped.plan.states[-1])  # the plan is replayed to the goal
    return shaped


def _flags(flags_task, fig5_plan, env: gym.Env, abstraction=flag_maze_abstraction) -> ShapeReward:
    assert flags_task.is_goal(fig5_plan.states[-1])
    pot = planshape.build_potential("plan", flags_task, fig5_plan, predicates=("robot-in", "taken"))
    return ShapeReward(env, pot, 0.99, abstraction=abstraction, task=flags_task, plan=fig5_plan)


# ------------------------------------------------------------------------ abstraction reports


@pytest.mark.parametrize("value", [None, 7, 2.5])
def test_an_abstraction_that_reports_no_iterable_is_an_abstraction_error(value, flags_task, fig5_plan):
    bad = Abstraction(lambda o, i: value, predicates=["robot-in", "taken"], name="reports_junk")
    env = _flags(flags_task, fig5_plan, FlagMazeEnv(), abstraction=bad)
    with pytest.raises(AbstractionError, match=rf"abstraction reports_junk returned {type(value).__name__}: "
                                               rf"{value!r}, not an iterable of atoms"):
        env.reset(seed=0)
    # Called on its own, the abstraction says the same.
    with pytest.raises(AbstractionError, match=r"abstraction reports_junk returned .* not an iterable of atoms"):
        bad(0, {})


def test_a_none_report_at_a_step_names_the_abstraction(flags_task, fig5_plan):
    calls = []

    def none_after_reset(observation, info):
        calls.append(1)
        return None if len(calls) > 1 else flag_maze_abstraction.fn(observation, info)

    env = _flags(flags_task, fig5_plan, FlagMazeEnv(),
                 abstraction=Abstraction(none_after_reset, predicates=["robot-in", "taken"]))
    env.reset(seed=0)
    # Reported at a step (the wrapper's inlined cache lookup), not at the reset.
    with pytest.raises(AbstractionError, match=r"abstraction none_after_reset returned NoneType: None"):
        env.step(0)


def test_canonical_set_of_a_non_iterable_is_a_planshape_error():
    with pytest.raises(ConfigurationError, match=r"iterable of atoms.*got NoneType: None"):
        canonical_set(None)
    with pytest.raises(AbstractionError, match=r"^my abstraction returned int: 3, not an iterable"):
        CanonicalCache(source="my abstraction")(3)
    # An error raised inside a generator is the generator's own, not hidden by the check.
    def gen():
        yield "a(b)"
        raise KeyError("inside")

    with pytest.raises(KeyError, match="inside"):
        CanonicalCache(source="g")(gen())


# ------------------------------------------------------------------------------ env rewards


@pytest.mark.parametrize("reward", [None, "1.0", np.array([1.0]), np.array([1.0, 2.0]), 1 + 2j])
def test_a_reward_that_is_not_a_real_number_is_refused(reward):
    env = _corridor(TransformReward(Corridor(), lambda r: reward))
    env.reset(seed=0)
    with pytest.raises(EnvRewardError, match=r"env .*Corridor.* returned reward .* which is not a real number"):
        env.step(1)
    assert isinstance(EnvRewardError("x"), PlanshapeError)


@pytest.mark.parametrize("reward", [np.float32(1.5), np.int64(-1), np.array(2.0), np.array(3), Fraction(1, 2), True])
def test_numpy_scalars_and_0d_arrays_are_rewards(reward):
    env = _corridor(TransformReward(Corridor(), lambda r: reward))
    env.reset(seed=0)
    for _ in range(2):  # the second step takes the remembered-type path
        _, shaped, _, _, info = env.step(1)
        assert info["planshape"]["env_reward"] == float(reward)
        assert type(info["planshape"]["env_reward"]) is float
        assert shaped == pytest.approx(float(reward) + info["planshape"]["shaping"])


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_nonfinite_reward_warns_once_per_wrapper(bad):
    env = _corridor(TransformReward(Corridor(), lambda r: bad))
    env.reset(seed=0)
    with pytest.warns(UserWarning, match=rf"returned a reward of {bad}.*shown once per wrapper") as record:
        for _ in range(3):
            _, shaped, _, _, _ = env.step(1)
    assert sum("returned a reward of" in str(w.message) for w in record) == 1
    assert not math.isfinite(shaped)  # passed through, not hidden
    # A second wrapper warns again.
    other = _corridor(TransformReward(Corridor(), lambda r: bad))
    other.reset(seed=0)
    with pytest.warns(UserWarning, match="returned a reward of"):
        other.step(1)


def test_finite_rewards_do_not_warn():
    env = _corridor()
    env.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for a in (1, 1, 1, 0, 0, 0, 0, 0):
            env.step(a)


# ------------------------------------------------------------------------- episode order


def test_step_before_reset_is_refused():
    env = _corridor()  # Corridor has no OrderEnforcing: without the check it would shape from Φ = 0
    with pytest.raises(ResetNeededError, match=r"call reset\(\) first"):
        env.step(1)
    # Also gymnasium's own error type, for code that catches that.
    with pytest.raises(gym.error.ResetNeeded):
        env.step(1)
    env.reset(seed=0)
    env.step(1)


def test_step_after_termination_needs_a_reset():
    env = _corridor()
    env.reset(seed=0)
    env.step(0)
    _, _, terminated, _, _ = env.step(0)  # cell 2 -> 1 -> 0: the episode ends
    assert terminated
    with pytest.raises(ResetNeededError, match=r"after each step that returned terminated or truncated"):
        env.step(1)
    _, info = env.reset(seed=0)
    phi0 = info["planshape"]["potential"]
    _, _, _, _, info = env.step(1)
    # The new episode shapes from the reset's Φ, not from the finished episode's.
    assert info["planshape"]["shaping"] == pytest.approx(0.99 * info["planshape"]["potential"] - phi0)


def test_step_after_truncation_needs_a_reset():
    env = _corridor(TimeLimit(Corridor(), max_episode_steps=2))
    env.reset(seed=0)
    env.step(1)
    _, _, terminated, truncated, _ = env.step(1)
    assert truncated and not terminated
    with pytest.raises(ResetNeededError):
        env.step(1)
    env.reset(seed=0)
    env.step(1)


def test_a_failed_reset_leaves_the_wrapper_needing_a_reset(flags_task, fig5_plan):
    calls = []

    def fails_second_reset(observation, info):
        calls.append(1)
        if len(calls) == 3:  # reset, step, then the second reset
            return None
        return flag_maze_abstraction.fn(observation, info)

    env = _flags(flags_task, fig5_plan, FlagMazeEnv(), abstraction=Abstraction(fails_second_reset,
                                                                                predicates=["robot-in", "taken"]))
    env.reset(seed=0)
    env.step(0)
    with pytest.raises(AbstractionError):
        env.reset(seed=0)
    with pytest.raises(ResetNeededError):
        env.step(0)


# ------------------------------------------------------------------------------------ gamma


@pytest.mark.parametrize("gamma", [np.float32(0.99), np.float64(0.9), Fraction(99, 100), 1, np.int64(1), 0.5])
def test_gamma_accepts_any_real_number_in_the_interval(gamma, flags_task, fig5_plan):
    pot = planshape.build_potential("plan", flags_task, fig5_plan, predicates=("robot-in", "taken"))
    env = ShapeReward(FlagMazeEnv(), pot, gamma, abstraction=flag_maze_abstraction, task=flags_task)
    assert type(env.gamma) is float and env.gamma == float(gamma)
    assert type(env._saved_kwargs["gamma"]) is float  # the recorded constructor argument too
    shaped = planshape.shape_env(FlagMazeEnv(), FLAGS_DOMAIN, FLAGS_PROBLEM, abstraction=flag_maze_abstraction,
                                 gamma=gamma, plan_file=FIG5)
    assert type(shaped.gamma) is float and shaped.gamma == float(gamma)
    assert shaped.task.is_goal(shaped.plan.states[-1])


@pytest.mark.parametrize("gamma", [True, np.bool_(True), 0, 0.0, 1.5, -0.5, math.nan, math.inf, "0.99", 0.9 + 0j, None])
def test_gamma_refuses_other_values(gamma, flags_task, fig5_plan):
    pot = planshape.build_potential("plan", flags_task, fig5_plan, predicates=("robot-in", "taken"))
    with pytest.raises(ConfigurationError, match=r"gamma must be the learner's discount, a real number in \(0, 1\]"):
        ShapeReward(FlagMazeEnv(), pot, gamma, abstraction=flag_maze_abstraction, task=flags_task)
    with pytest.raises(ConfigurationError, match=r"gamma must be"):
        planshape.prepare_shaping(FLAGS_DOMAIN, FLAGS_PROBLEM, abstraction=flag_maze_abstraction, gamma=gamma,
                                  plan_file=FIG5)


# ---------------------------------------------------------------------------------- pickling


def test_from_info_pickles_and_behaves_the_same():
    abstraction = planshape.from_info(robot_in="area", taken="flags")
    copy = pickle.loads(pickle.dumps(abstraction))
    assert repr(copy) == repr(abstraction) == "Abstraction(from_info(robot-in=area, taken=flags), " \
                                              "predicates=['robot-in', 'taken'])"
    assert copy.name == abstraction.name == "from_info(robot-in=area, taken=flags)"
    assert copy.predicates == abstraction.predicates and copy.takes_env is False
    info = {"area": "roomB", "flags": ["flagE", ("flagF",)]}
    assert copy(None, info) == abstraction(None, info) == {"robot-in(roomb)", "taken(flage)", "taken(flagf)"}
    with pytest.raises(ConfigurationError, match=r"from_info\(robot-in=area, taken=flags\): info has no key 'flags'"):
        copy(None, {"area": "roomB"})


def test_the_flag_maze_abstraction_pickles():
    copy = pickle.loads(pickle.dumps(flag_maze_abstraction))
    assert repr(copy) == repr(flag_maze_abstraction)
    env = FlagMazeEnv()
    obs, info = env.reset(seed=0)
    assert copy(obs, info) == flag_maze_abstraction(obs, info)


def test_shaping_prepared_with_from_info_pickles():
    prepared = planshape.prepare_shaping(FLAGS_DOMAIN, FLAGS_PROBLEM, abstraction=planshape.from_info(
        robot_in="area", taken="flags"), gamma=0.99, plan_file=FIG5)
    assert prepared.task.is_goal(prepared.plan.states[-1])
    copy = pickle.loads(pickle.dumps(prepared))
    a, b = prepared.wrap(FlagMazeEnv()), copy.wrap(FlagMazeEnv())
    assert a.reset(seed=0)[1]["planshape"] == b.reset(seed=0)[1]["planshape"]
    for action in (2, 2, 4, 4):
        assert a.step(action)[1] == b.step(action)[1]
