"""Abstractions that read the env: fn(observation, info, env) gets the env the wrapper is bound to."""

import copy

import gymnasium as gym
import pytest

import planshape
from paths import FIG5, FLAGS_DOMAIN, FLAGS_PROBLEM
from planshape import Abstraction, AbstractionError, ConfigurationError, ShapeReward
from planshape.abstraction import as_abstraction, takes_env
from planshape.envs import abstract_state, flag_maze_abstraction


def maze_state(obs, info, env):
    """The flag maze's f_abs read from the env's own state (its cell and flag mask), not from info."""
    area = env.area_names[int(env.area_of_cell[env.cell])]
    return abstract_state(area, [env.flag_names[i] for i in range(env.n_flags) if env.flagmask >> i & 1])


READS_ENV = Abstraction(maze_state, predicates=["robot-in", "taken"])


def _shaped(abstraction=READS_ENV):
    return planshape.shape_env(gym.make("planshape/FlagMaze-v0"), FLAGS_DOMAIN, FLAGS_PROBLEM,
                               abstraction=abstraction, gamma=0.99, plan_file=FIG5)


def _facts(info):
    return info["planshape"]


def test_the_abstraction_gets_the_unwrapped_env_of_its_wrapper():
    seen = []

    def spy(obs, info, env):
        seen.append(env)
        return maze_state(obs, info, env)

    env = _shaped(Abstraction(spy, predicates=["robot-in", "taken"]))
    env.reset(seed=0)
    env.step(2)
    assert seen and all(e is env.unwrapped for e in seen)
    assert isinstance(seen[0], planshape.envs.FlagMazeEnv)


def test_a_deep_copy_reads_its_own_env():
    env = _shaped()
    env.reset(seed=0)
    twin = copy.deepcopy(env)
    assert twin.unwrapped is not env.unwrapped
    # The copy walks E, E from (5,4) through the door into hallB (plan step 1); the original goes N, staying in hallA.
    for a in (2, 2):
        _, _, _, _, info_twin = twin.step(a)
    _, _, _, _, info = env.step(0)
    assert info_twin["area"] == "hallB" and _facts(info_twin)["abstract_state"] == {"robot-in(hallb)"}
    assert _facts(info_twin)["plan_step"] == 1 and _facts(info_twin)["potential"] == 1
    assert info["area"] == "hallA" and _facts(info)["abstract_state"] == {"robot-in(halla)"}
    assert _facts(info)["plan_step"] == 0


def test_a_closure_over_one_env_is_what_the_env_parameter_fixes():
    # Guard for the test above: an abstraction closed over the original env makes the copy read the original.
    base = gym.make("planshape/FlagMaze-v0")
    closure = Abstraction(lambda obs, info: maze_state(obs, info, base.unwrapped), predicates=["robot-in", "taken"])
    env = planshape.shape_env(base, FLAGS_DOMAIN, FLAGS_PROBLEM, abstraction=closure, gamma=0.99, plan_file=FIG5)
    env.reset(seed=0)
    twin = copy.deepcopy(env)
    for a in (2, 2):
        _, _, _, _, info_twin = twin.step(a)
    assert info_twin["area"] == "hallB" and _facts(info_twin)["abstract_state"] == {"robot-in(halla)"}


def test_gym_make_of_the_spec_reads_the_new_env():
    env = _shaped()
    remade = gym.make(env.spec)
    shaper = remade
    while not isinstance(shaper, ShapeReward):
        shaper = shaper.env
    assert shaper.unwrapped is not env.unwrapped
    remade.reset(seed=0)
    env.reset(seed=0)
    for a in (2, 2):
        _, _, _, _, info = remade.step(a)
    assert info["area"] == "hallB" and _facts(info)["abstract_state"] == {"robot-in(hallb)"}
    assert env.unwrapped.cell == env.unwrapped.start_cell  # the original did not move


def test_two_argument_callables_keep_working():
    env = _shaped(flag_maze_abstraction)
    assert not env.abstraction.takes_env
    env.reset(seed=0)
    env.step(2)
    _, _, _, _, info = env.step(2)
    assert _facts(info)["abstract_state"] == {"robot-in(hallb)"}
    plain = as_abstraction(lambda obs, info: [("robot-in", info["area"])])
    assert not plain.takes_env and plain(None, {"area": "roomB"}) == {"robot-in(roomb)"}


def test_env_aware_and_two_argument_abstractions_give_the_same_run():
    runs = []
    for abstraction in (READS_ENV, flag_maze_abstraction):
        env = _shaped(abstraction)
        _, info = env.reset(seed=0)
        rewards = []
        for a in [2, 2, 0, 0, 6, 4, 4, 2]:
            _, r, _, _, info = env.step(a)
            rewards.append((r, _facts(info)["abstract_state"]))
        runs.append(rewards)
    assert runs[0] == runs[1]
    assert len({z for _, z in runs[0]}) > 1  # the walk visits several abstract states


def _three(obs, info, env):
    return []


def _three_with_default(obs, info, env=None):
    return []


def _star(*args):
    return []


def _one(obs):
    return []


def _four(obs, info, env, extra):
    return []


def _keyword_only(obs, info, *, env):
    return []


@pytest.mark.parametrize("fn,expected", [(_three, True), (_three_with_default, True), (_star, False),
                                         (lambda o, i: [], False), (max, False)])
def test_takes_env_is_read_from_the_signature(fn, expected):
    assert takes_env(fn) is expected


@pytest.mark.parametrize("fn", [_one, _four, _keyword_only])
def test_functions_that_take_neither_form_are_refused(fn):
    with pytest.raises(ConfigurationError, match=r"fn\(observation, info\) or fn\(observation, info, env\)"):
        Abstraction(fn, predicates=["robot-in"])


def test_an_env_aware_abstraction_called_without_env_says_so():
    with pytest.raises(AbstractionError, match="reads the env"):
        READS_ENV(0, {})
