"""The Taxi-v4 knowledge: the abstraction, the roads read from gymnasium's map, the problems."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from planshape import ConfigurationError, load_task, solve
from planshape.envs import taxi
from planshape.planning.plan import execute
from planshape.resources import pddl_path

MOVES = {(1, 0): 0, (-1, 0): 1, (0, 1): 2, (0, -1): 3}  # Taxi-v4: south, north, east, west


@pytest.fixture(scope="module")
def env():
    return gym.make("Taxi-v4").unwrapped


def _cell(name: str) -> tuple[int, int]:
    return int(name[1]), int(name[2])


def test_decode_is_gymnasiums(env):
    for s in range(taxi.N_STATES):
        assert taxi.decode(s) == tuple(env.decode(s))
    assert taxi.decode(np.int64(7)) == tuple(env.decode(7))


@pytest.mark.parametrize("bad", [-1, 500, 2.5, "3", None, True])
def test_decode_refuses_what_is_no_observation(bad):
    with pytest.raises(ConfigurationError, match="Taxi-v4 observation"):
        taxi.decode(bad)


def test_roads_are_the_moves_gymnasium_makes(env):
    roads = set(taxi.roads())
    for r in range(5):
        for c in range(5):
            state = env.encode(r, c, 0, 1)
            for (dr, dc), action in MOVES.items():
                (_, nxt, _, _), = env.P[state][action]
                nr, nc, _, _ = env.decode(nxt)
                road = (taxi.cell_name(r, c), taxi.cell_name(r + dr, c + dc))
                assert ((nr, nc) != (r, c)) == (road in roads)
    assert len(roads) == 2 * 40 - 2 * 6  # 40 neighbouring pairs in a 5x5 grid, 6 of them walled


def test_the_abstraction_reports_taxi_and_passenger(env):
    s = env.encode(2, 3, 1, 2)
    assert taxi.taxi_abstraction(s, {}) == {"taxi-at(c23)", "passenger-at(c04)"}
    assert taxi.taxi_abstraction(env.encode(0, 0, taxi.IN_TAXI, 3), {}) == {"taxi-at(c00)", "in-taxi()"}
    assert taxi.taxi_abstraction.predicates == taxi.TAXI_PREDICATES


def test_one_problem_per_start_case_gymnasium_draws(env):
    problems = taxi.taxi_problems()
    starts = [s for s in range(taxi.N_STATES) if env.initial_state_distrib[s] > 0]
    assert len(problems) == len(set(problems)) == len(starts) == 300
    assert set(problems) == {taxi.taxi_problem(s, {}) for s in starts}


def test_problem_spec_refuses_a_passenger_already_delivered():
    with pytest.raises(ConfigurationError, match="already at its destination"):
        taxi.taxi_problem_spec(0, 0, 2, 2)
    with pytest.raises(ConfigurationError, match="row must be"):
        taxi.taxi_problem_spec(5, 0, 0, 1)


def test_the_example_problem_file_is_the_spec_it_says(env):
    from_file = load_task(pddl_path(taxi.TAXI_DOMAIN_FILE), pddl_path(taxi.TAXI_PROBLEM_FILE))
    from_spec = load_task(taxi.taxi_domain_path(), taxi.taxi_problem_spec(2, 2, 0, 3))
    assert (from_file.init, from_file.goal, from_file.actions.keys()) == (
        from_spec.init, from_spec.goal, from_spec.actions.keys())


def _taxi_actions(plan) -> list[int]:
    out = []
    for name in plan.actions:
        schema, _, args = name.partition("(")
        if schema == "drive":
            a, b = (_cell(x) for x in args.rstrip(")").split(","))
            out.append(MOVES[(b[0] - a[0], b[1] - a[1])])
        else:
            out.append(4 if schema == "pickup" else 5)
    return out


@pytest.mark.parametrize("start", [(2, 2, 0, 3), (4, 4, 3, 0), (0, 0, 0, 1), (3, 1, 2, 1)])
def test_optimal_plans_deliver_in_gymnasium_with_the_fewest_steps(env, start):
    task = load_task(taxi.taxi_domain_path(), taxi.taxi_problem_spec(*start), reader="tarski")
    plan = solve(task, "bfs")
    assert task.is_goal(execute(task, [task.actions[a] for a in plan.actions])[-1])
    # Replayed in the real env: every abstract state the abstraction reports is the plan's.
    e = gym.make("Taxi-v4")
    obs, _ = e.reset(seed=0)
    e.unwrapped.s = obs = e.unwrapped.encode(*start)
    seen = [taxi.taxi_abstraction(obs, {})]
    total, terminated = 0.0, False
    for action in _taxi_actions(plan):
        obs, r, terminated, _, _ = e.step(action)
        total += r
        seen.append(taxi.taxi_abstraction(obs, {}))
    assert terminated and total == 20 - (plan.length - 1)
    assert seen == list(plan.states)  # the abstraction reports the plan's states, in order
    # The fewest steps: a breadth-first search over the env's own transitions agrees.
    frontier, depth, seen_states = {e.unwrapped.encode(*start)}, 0, set()
    while not any(env.P[s][5][0][3] for s in frontier):
        seen_states |= frontier
        frontier = {env.P[s][a][0][1] for s in frontier for a in range(6)} - seen_states
        depth += 1
    assert plan.length == depth + 1


def test_the_domain_ships_with_the_package():
    path = taxi.taxi_domain_path()
    assert path.is_file() and path.parts[-3:] == ("pddl", "taxi", "domain.pddl")


def test_episodes_to_threshold_reads_the_trailing_mean():
    from planshape.experiments.studies.taxi import episodes_to_threshold

    returns = np.array([[-3.0, -1.0, 1.0, 3.0, 3.0], [-5.0, -5.0, -5.0, -5.0, -5.0]])
    # Means of 2: (-2, 0, 2, 3) -> first reaches 0 after episode 3; the second run never does.
    assert episodes_to_threshold(returns, 0.0, window=2).tolist() == [3, -1]
    assert episodes_to_threshold(returns[0], 2.5, window=1) == 4
    with pytest.raises(ConfigurationError, match="window must be in"):
        episodes_to_threshold(returns, window=6)


def test_run_taxi_is_deterministic_and_plans_each_start_once():
    from planshape.experiments.studies.taxi import run_taxi

    kw = dict(seeds=(0, 1), episodes=15, precompute=False)
    a = run_taxi(("none", "fixed", "episode"), **kw)
    b = run_taxi(("episode",), **kw)
    np.testing.assert_array_equal(a.env_return["episode"], b.env_return["episode"])
    assert a.env_return["none"].shape == (2, 15) and a.plans_made["fixed"] == 1
    starts = {taxi.taxi_problem(s, {}) for s in _episode_starts(seeds=(0, 1), episodes=15)}
    assert a.plans_made["episode"] == len(starts) < 30  # one plan per distinct start, across both seeds
    # The shaping changes what the agent does, hence the returns.
    assert not np.array_equal(a.env_return["none"], a.env_return["episode"])


def _episode_starts(seeds, episodes):
    # Taxi-v4's starts do not depend on the agent: reset draws them from the env's own stream.
    out = []
    for seed in seeds:
        e = gym.make("Taxi-v4")
        out.append(e.reset(seed=seed)[0])
        out.extend(e.reset()[0] for _ in range(episodes - 1))
    return out
