from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

from planshape.agents import (
    DEFAULT_PLANNING_STEPS,
    DynaQ,
    Sarsa,
    epsilon_array,
    epsilon_greedy,
    greedy_action,
    linear_epsilon,
    train,
)
from planshape.errors import ConfigurationError


class Chain(gym.Env):
    """States 0..n-1; action 1 moves right, action 0 stays; reaching n-1 terminates with reward 1."""

    def __init__(self, n: int = 4, with_flags: bool = False) -> None:
        self.n = n
        self.with_flags = with_flags
        self.observation_space = spaces.Discrete(n)
        self.action_space = spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.s = 0
        return 0, ({"flags": ()} if self.with_flags else {})

    def step(self, action):
        if action == 1:
            self.s += 1
        term = self.s == self.n - 1
        info = {"flags": ("a", "b")} if self.with_flags else {}
        return self.s, 1.0 if term else 0.0, term, False, info


class RecordingRng:
    """A stand-in Generator that returns scripted draws and counts them."""

    def __init__(self, draws):
        self.draws = list(draws)
        self.used = 0

    def random(self):
        self.used += 1
        return self.draws.pop(0)


def test_epsilon_schedule_is_the_papers() -> None:
    assert linear_epsilon(0, 100_000) == 0.3
    assert linear_epsilon(99_999, 100_000) == pytest.approx(0.01)
    eps = epsilon_array(11)
    np.testing.assert_allclose(eps, np.linspace(0.3, 0.01, 11))
    assert [linear_epsilon(i, 11) for i in range(11)] == eps.tolist()
    assert linear_epsilon(0, 1) == 0.3


def test_tie_breaking_draws_only_on_ties() -> None:
    rng = RecordingRng([0.99])
    assert greedy_action(np.array([0.0, 2.0, 1.0]), rng) == 1 and rng.used == 0
    # ties at actions 0, 2, 3 -> index int(0.99 * 3) = 2 -> action 3
    assert greedy_action(np.array([1.0, 0.0, 1.0, 1.0]), rng) == 3 and rng.used == 1


def test_epsilon_greedy_draw_order() -> None:
    # explore: first draw < eps, second picks int(0.5 * 4) = 2
    rng = RecordingRng([0.1, 0.5])
    assert epsilon_greedy(np.array([5.0, 0.0, 0.0, 0.0]), 0.2, rng) == 2 and rng.used == 2
    # exploit, no tie: one draw only
    rng = RecordingRng([0.3])
    assert epsilon_greedy(np.array([5.0, 0.0, 0.0, 0.0]), 0.2, rng) == 0 and rng.used == 1


def test_sarsa_update_rule_and_terminal() -> None:
    ag = Sarsa(3, 2, alpha=0.5, gamma=0.9, rng=np.random.default_rng(0))
    ag.q[:] = [[0.0, 1.0], [2.0, 4.0], [7.0, 7.0]]
    a = ag.begin_episode(0, 0.0)
    assert a == 1
    a2 = ag.update(1.0, 1, False, False)  # a' = 1 (greedy), target = 1 + 0.9 * 4
    assert a2 == 1
    assert ag.q[0, 1] == pytest.approx(1.0 + 0.5 * (1.0 + 0.9 * 4.0 - 1.0))
    assert ag.update(10.0, 2, True, False) is None  # terminal: no bootstrap from Q(2, .)
    assert ag.q[1, 1] == pytest.approx(4.0 + 0.5 * (10.0 - 4.0))


def test_sarsa_truncation_bootstraps() -> None:
    ag = Sarsa(2, 1, alpha=1.0, gamma=0.5, rng=np.random.default_rng(0))
    ag.q[1, 0] = 8.0
    ag.begin_episode(0, 0.0)
    assert ag.update(0.0, 1, False, True) is None
    assert ag.q[0, 0] == 4.0


def test_dyna_model_and_planning() -> None:
    ag = DynaQ(3, 2, alpha=1.0, gamma=0.5, planning_steps=0, rng=np.random.default_rng(0))
    assert DynaQ(2, 2).planning_steps == DEFAULT_PLANNING_STEPS
    ag.q[1] = [3.0, 6.0]
    ag.begin_episode(0, 0.0)
    ag._a = 1  # force the action for a hand-checked update
    ag.update(1.0, 1, False, False)
    assert ag.q[0, 1] == 1.0 + 0.5 * 6.0  # Q-learning target, max over Q(1, .)
    assert ag.n_seen == 1 and tuple(ag.seen[0]) == (0, 1)
    assert (ag.model_reward[0, 1], ag.model_next[0, 1], ag.model_terminal[0, 1]) == (1.0, 1, False)
    # planning replays the stored (shaped) reward after Q(1, .) changes
    ag.q[1] = [0.0, 0.0]
    ag.planning_steps = 1
    ag._s, ag._a = 1, 0
    ag.update(2.0, 2, True, False)
    assert ag.n_seen == 2 and ag.q[1, 0] == 2.0  # terminal: no bootstrap
    # the single planning draw replayed one of the two seen pairs
    assert ag.q[0, 1] in (1.0 + 0.5 * 2.0, 4.0)


def test_dyna_uses_exactly_the_documented_draws() -> None:
    env = Chain(5)
    a = DynaQ(5, 2, planning_steps=3, rng=np.random.default_rng(4))
    res = train(env, a, 3, epsilon_schedule=[1.0, 1.0, 1.0])  # always explore: 2 draws per action
    n_actions_chosen = int(res.steps.sum())  # one per step (none after the last step of an episode)
    expected = 2 * n_actions_chosen + 3 * int(res.steps.sum())
    ref = np.random.default_rng(4)
    ref.random(expected)
    assert a.rng.random() == ref.random()


def test_train_result_fields() -> None:
    env = Chain(4)
    res = train(env, Sarsa(4, 2, rng=np.random.default_rng(1)), 30, seed=0)
    assert res.steps.shape == (30,) and (res.steps >= 3).all()
    np.testing.assert_array_equal(res.env_return, np.ones(30))
    np.testing.assert_array_equal(res.shaped_return, res.env_return)
    assert np.isnan(res.flags).all()
    np.testing.assert_array_equal(res.epsilon, epsilon_array(30))
    res = train(Chain(4, with_flags=True), Sarsa(4, 2, rng=np.random.default_rng(1)), 5)
    np.testing.assert_array_equal(res.flags, np.full(5, 2.0))


def test_train_uses_env_reward_from_info() -> None:
    class Shaped(gym.Wrapper):
        def step(self, action):
            obs, r, term, trunc, info = self.env.step(action)
            return obs, r + 0.5, term, trunc, dict(info, env_reward=r)

    res = train(Shaped(Chain(3)), Sarsa(3, 2, rng=np.random.default_rng(0)), 4)
    np.testing.assert_array_equal(res.env_return, np.ones(4))
    np.testing.assert_array_equal(res.shaped_return, 1.0 + 0.5 * res.steps)


def test_learners_solve_frozenlake_deterministic() -> None:
    env = gym.make("FrozenLake-v1", is_slippery=False, map_name="4x4")
    for agent in (Sarsa(16, 4, rng=np.random.default_rng(0)), DynaQ(16, 4, rng=np.random.default_rng(0))):
        res = train(env, agent, 400, seed=0)
        assert res.env_return[-50:].mean() > 0.8


def test_same_seed_same_run() -> None:
    runs = [train(Chain(6), DynaQ(6, 2, rng=np.random.default_rng(9)), 20) for _ in range(2)]
    np.testing.assert_array_equal(runs[0].steps, runs[1].steps)


def test_bad_arguments() -> None:
    with pytest.raises(ConfigurationError):
        Sarsa(0, 2)
    with pytest.raises(ConfigurationError):
        DynaQ(2, 2, planning_steps=-1)
    with pytest.raises(ConfigurationError):
        train(Chain(3), Sarsa(3, 2), 0)
    with pytest.raises(ConfigurationError):
        train(Chain(3), Sarsa(3, 2), 3, epsilon_schedule=[0.1, 0.2])


def test_q_init_fills_the_table() -> None:
    for agent in (Sarsa(3, 2, q_init=2.5), DynaQ(3, 2, q_init=-1.0)):
        assert (agent.q == agent.q_init).all() and agent.q.shape == (3, 2)
    assert (Sarsa(3, 2).q == 0.0).all()


def test_first_tie_break_takes_the_lowest_action_without_a_draw() -> None:
    row = np.array([0.0, 2.0, 2.0, 1.0])
    rng = RecordingRng([0.9])
    assert greedy_action(row, rng, "first") == 1 and rng.used == 0
    rng = RecordingRng([0.9, 0.9])
    assert epsilon_greedy(row, 0.5, rng, "first") == 1 and rng.used == 1  # only the exploration test
    rng = RecordingRng([0.9, 0.9])
    assert epsilon_greedy(row, 0.5, rng) == 2 and rng.used == 2  # "random": one more draw for the tie
    agent = Sarsa(2, 4, tie_break="first", rng=np.random.default_rng(0))
    agent.q[0] = row
    assert agent.act(0, 0.0) == 1


@pytest.mark.parametrize("kwargs", [{"q_init": float("nan")}, {"q_init": "1"}, {"tie_break": "lowest"}])
def test_learner_options_are_validated(kwargs) -> None:
    (key, value), = kwargs.items()
    for cls in (Sarsa, DynaQ):
        with pytest.raises(ConfigurationError, match=f"{key} must be .*got {value!r}"):
            cls(2, 2, **kwargs)
