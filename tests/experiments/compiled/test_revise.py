"""Knowledge revision in the compiled engine: the transition counter, chunked runs, run_with_revision."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from planshape import ShapeReward, build_potential
from planshape.agents import Sarsa, epsilon_array, train
from planshape.envs import ABSTRACT_PREDICATES, flag_maze_abstraction, get_pair, load_map
from planshape.errors import ConfigurationError
from planshape.experiments.compiled.engine import Learner, World, run_engine
from planshape.experiments.compiled.revise import (
    log_ends,
    log_from_counts,
    pair_knowledge,
    plan_shaping,
    run_with_revision,
)
from planshape.experiments.compiled.tabulate import abstract_atoms, tabulate
from planshape.planning.revision import EndStats, Revision, TransitionLog, observe_info

GAMMA = 0.99
KINDS = ("sarsa", "dyna_q")


def _setup(pair: str, max_steps: int = 400):
    p = get_pair(pair)
    flag_map = load_map(p.map_name)
    world = World.from_env(flag_map, max_episode_steps=max_steps)
    task, plan = pair_knowledge(pair)
    shaping = plan_shaping(task, plan, flag_map, gamma=GAMMA)
    atoms = abstract_atoms(tuple(a.lower() for a in flag_map.area_names), tuple(f.lower() for f in flag_map.flag_names))
    return world, shaping, atoms, task, plan


def _assert_same_run(a, b):
    for name in ("env_return", "shaped_return", "flags", "steps", "truncated"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.state.max_table, b.state.max_table)
    assert a.state.n_seen == b.state.n_seen


@pytest.mark.parametrize("kind", KINDS)
def test_counting_changes_nothing_and_counts_every_step(kind):
    world, shaping, _, _, _ = _setup("plan-too-long")
    learner = Learner(kind, planning_steps=3)
    r1, r2 = np.random.default_rng(3), np.random.default_rng(3)
    off = run_engine(world, shaping, learner, 40, r1)
    on = run_engine(world, shaping, learner, 40, r2, count_transitions=True)
    _assert_same_run(off, on)
    assert r1.random() == r2.random()
    assert off.transitions is None and off.z_steps is None and off.end_z is None
    assert on.end_z.shape == (40,) and on.end_z.dtype == np.int64
    n_z = world.n_abstract
    assert on.transitions.shape == (n_z, n_z) and on.z_steps.shape == (n_z,)
    assert on.z_steps.sum() == on.steps.sum()  # one count per step
    assert not np.diagonal(on.transitions).any() and on.transitions.sum() > 0
    assert (on.transitions.sum(axis=1) <= on.z_steps).all()


class _Observe(gym.Wrapper):
    """Feeds every step's abstract transition to a TransitionLog (the generic path's counter)."""

    def __init__(self, env, log):
        super().__init__(env)
        self.log, self.episode, self.prev = log, -1, None
        self.ends: list[frozenset[str]] = []  # each episode's last abstract state

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.episode += 1
        self.prev = info
        return obs, info

    def step(self, action):
        out = self.env.step(action)
        assert observe_info(self.log, self.episode, self.prev, out[-1])
        self.prev = out[-1]
        if out[2] or out[3]:
            self.ends.append(out[-1]["planshape"]["abstract_state"])
        return out


def test_counts_equal_the_generic_paths_log():
    pair = get_pair("plan-too-long")
    task, plan = pair_knowledge("plan-too-long")
    pot = build_potential("plan", task, plan, scale=1.0, predicates=ABSTRACT_PREDICATES)
    env = gym.make(pair.env_id, max_episode_steps=300)
    base = env.unwrapped
    generic = TransitionLog(ABSTRACT_PREDICATES)
    shaped = _Observe(ShapeReward(env, pot, GAMMA, abstraction=flag_maze_abstraction, task=task,
                                  zero_terminal=False), generic)
    rng = np.random.default_rng(5)
    agent = Sarsa(base.observation_space.n, base.action_space.n, rng=rng)
    episodes = 30
    ref = train(shaped, agent, episodes, seed=0)
    world = World.from_env(base, max_episode_steps=300)
    res = run_engine(world, tabulate(pot, base, GAMMA, zero_terminal=False), Learner("sarsa"), episodes,
                     np.random.default_rng(5), count_transitions=True)
    np.testing.assert_array_equal(res.steps, ref.steps)
    atoms = abstract_atoms(base.map.area_names, base.map.flag_names)
    log = log_from_counts(res.transitions, res.z_steps, atoms, episodes - 1)
    assert log.transitions(changes_only=False) == generic.transitions(changes_only=False)
    assert len(log) == len(generic) == int(res.steps.sum())
    for z in {a for a, _ in generic.transitions(changes_only=False)}:
        assert log.visits(z) == generic.visits(z)
    assert [atoms[i] for i in res.end_z] == shaped.ends


@pytest.mark.parametrize("kind", KINDS)
def test_chunks_continue_one_schedule(kind):
    world, shaping, _, _, _ = _setup("impossible-transition")
    learner = Learner(kind, planning_steps=3)
    whole = run_engine(world, shaping, learner, 80, np.random.default_rng(9))
    rng = np.random.default_rng(9)
    state, parts = None, []
    for start in range(0, 80, 20):
        part = run_engine(world, shaping, learner, 20, rng, state=state, episode_offset=start, total_episodes=80,
                          count_transitions=start % 40 == 0)
        state = part.state
        parts.append(part)
    for name in ("env_return", "shaped_return", "flags", "steps", "truncated"):
        np.testing.assert_array_equal(np.concatenate([getattr(p, name) for p in parts]), getattr(whole, name))
    np.testing.assert_array_equal(state.q, whole.q)
    np.testing.assert_array_equal(state.max_table, whole.state.max_table)
    # The same schedule as the explicit slices of the whole run's.
    eps = epsilon_array(80)
    rng = np.random.default_rng(9)
    a = run_engine(world, shaping, learner, eps[:30], rng)
    b = run_engine(world, shaping, learner, eps[30:], rng, state=a.state)
    np.testing.assert_array_equal(b.q, whole.q)


def test_schedule_arguments_are_checked():
    world, shaping, _, _, _ = _setup("impossible-transition", max_steps=5)
    learner = Learner("sarsa")
    with pytest.raises(ConfigurationError, match="total_episodes"):
        run_engine(world, shaping, learner, 10, 0, episode_offset=5, total_episodes=12)
    with pytest.raises(ConfigurationError, match="episode_offset"):
        run_engine(world, shaping, learner, 10, 0, episode_offset=-1)
    with pytest.raises(ConfigurationError, match="schedule"):
        run_engine(world, shaping, learner, epsilon_array(10), 0, episode_offset=2)
    # The defaults are today's schedule.
    a = run_engine(world, shaping, learner, 10, 4)
    b = run_engine(world, shaping, learner, 10, 4, episode_offset=0, total_episodes=10)
    np.testing.assert_array_equal(a.q, b.q)


@pytest.mark.parametrize("kind", KINDS)
def test_run_without_revision_is_one_engine_call(kind):
    learner = Learner(kind, planning_steps=3)
    world, shaping, _, _, _ = _setup("plan-too-long", max_steps=300)
    whole = run_engine(world, shaping, learner, 60, np.random.default_rng(2), count_transitions=True)
    run = run_with_revision("plan-too-long", learner, 60, np.random.default_rng(2), chunk=17, revision=None,
                            max_episode_steps=300)
    _assert_same_run(run.result, whole)
    np.testing.assert_array_equal(run.result.transitions, whole.transitions)
    np.testing.assert_array_equal(run.result.z_steps, whole.z_steps)
    assert run.events == []


def test_log_from_counts_rejects_inconsistent_counts():
    atoms = [frozenset({"robot-in(a)"}), frozenset({"robot-in(b)"})]
    trans = np.array([[0, 3], [1, 0]], dtype=np.int64)
    log = log_from_counts(trans, np.array([5, 1], dtype=np.int64), atoms, 7)
    assert log.count(atoms[0], atoms[1]) == 3 and log.count(atoms[0], atoms[0]) == 2 and log.visits(atoms[1]) == 1
    assert log.episodes == [7]
    with pytest.raises(ConfigurationError, match="inconsistent"):
        log_from_counts(trans, np.array([2, 1], dtype=np.int64), atoms, 0)


def test_plan_too_long_revision_adds_the_shortcut():
    run = run_with_revision("plan-too-long", Learner("sarsa"), 3000, np.random.default_rng(0), chunk=500)
    assert run.events, "no revision"
    first = run.events[0]
    assert first.applied and first.episode % 500 == 0
    assert "next-to(roome,roomb)" in first.added and not first.removed
    assert "next-to(roome,roomb)" in run.task.init
    assert len(run.plan) < 16
    assert run.result.steps.shape == (3000,)


def test_impossible_transition_revision_removes_the_door():
    run = run_with_revision("impossible-transition", Learner("sarsa"), 3000, np.random.default_rng(0), chunk=500,
                            revision=Revision(attempts=2000))
    removed = frozenset().union(*(e.removed for e in run.events))
    assert removed & {"next-to(roomb,roome)", "next-to(roome,roomb)"}
    assert not any(e.added for e in run.events)


# ----------------------------------------------------------------------------- goal revision


def test_log_ends_records_the_terminated_episodes_only():
    atoms = [frozenset({"robot-in(a)"}), frozenset({"robot-in(a)", "taken(f)"})]
    log = TransitionLog(ABSTRACT_PREDICATES)
    end_z = np.array([0, 1, 1, 0, 1], dtype=np.int64)
    ret = np.array([0.0, 1.0, 1.0, 0.0, 0.5])
    cut = np.array([False, True, False, False, False])
    log_ends(end_z, ret, cut, atoms, 10, log)
    assert log.ends() == {atoms[0]: EndStats(2, 0.0, 0.0, 10), atoms[1]: EndStats(2, 0.5, 1.0, 12)}
    assert len(log) == 0
    with pytest.raises(ConfigurationError, match="one value per episode"):
        log_ends(end_z, ret[:4], cut, atoms, 0, log)
    with pytest.raises(ConfigurationError, match="outside"):
        log_ends(end_z + 1, ret, cut, atoms, 0, log)


def test_missing_goal_revision_adds_the_flag_the_reward_asks_for():
    revision = Revision(goals=True)
    run = run_with_revision("missing-goal", Learner("sarsa"), 300, np.random.default_rng(0), chunk=50,
                            revision=revision)
    assert run.events, "no revision"
    [first] = run.events
    assert first.applied and first.episode == 50
    assert first.goals_added == {"taken(flagb)"} and not first.added and not first.removed
    assert first.plan_length == 16  # 13 steps before: into roomB, take flag B, out again
    assert "taken(flagb)" in run.task.goal and "take(flagb,roomb)" in run.plan.actions
    assert run.result.end_z.shape == (300,)
    # The log's terminal states are the run's terminated episodes.
    assert sum(e.count for e in run.log.ends().values()) == int((~run.result.truncated).sum())
    # Goal revision off (the default): the same run revises nothing, and is the same run up to the first event.
    off = run_with_revision("missing-goal", Learner("sarsa"), 300, np.random.default_rng(0), chunk=50)
    assert off.events == [] and len(off.plan) == 13
    np.testing.assert_array_equal(off.result.env_return[:50], run.result.env_return[:50])
    np.testing.assert_array_equal(off.result.end_z, run_with_revision(
        "missing-goal", Learner("sarsa"), 300, np.random.default_rng(0), chunk=50, revision=None).result.end_z)


def test_correct_knowledge_has_no_goal_to_add():
    run = run_with_revision("correct", Learner("sarsa"), 300, np.random.default_rng(1), chunk=50,
                            revision=Revision(goals=True))
    assert run.events == [] and len(run.log.ends()) > 1
