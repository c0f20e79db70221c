"""The compiled engine on small random worlds, against a plain-Python reference.

``ArrayFlagMaze`` (the flag maze's dynamics over arrays) and ``ReferenceShaping`` (F over the
engine's own tables, ``r_env + (gamma * Phi(s') - Phi(s))`` in that float order) are written
here, independently of the package, so that random worlds and random shaping tables, which no
PDDL task produces, can be checked too. The real pipeline (gymnasium env, ShapeReward, the
potentials built from PDDL) against the engine is ``test_differential.py``.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.wrappers import TimeLimit

from planshape.agents import DynaQ, Sarsa, epsilon_array, linear_epsilon, train
from planshape.envs import FlagMazeEnv
from planshape.experiments.compiled.engine import (
    EngineState,
    Learner,
    Shaping,
    World,
    bench_engine,
    run_engine,
)

N_ACTIONS = 8
MOVES = ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))


# ---------------------------------------------------------------------------------------
# Test-only references (see the module docstring)
# ---------------------------------------------------------------------------------------


class ArrayFlagMaze(gym.Env):
    """The flag maze over arrays, the same dynamics as FlagMazeEnv."""

    def __init__(self, world: World) -> None:
        self.w = world
        self.observation_space = spaces.Discrete(world.n_states)
        self.action_space = spaces.Discrete(world.n_actions)

    def _obs(self) -> tuple[int, dict]:
        flags = tuple(i for i in range(self.w.n_flags) if self.mask >> i & 1)
        return (self.cell << self.w.n_flags) | self.mask, {"area": int(self.w.area_of_cell[self.cell]), "flags": flags}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.cell = self.w.start_cell
        f = int(self.w.flag_of_cell[self.cell])
        self.mask = 0 if f < 0 else 1 << f
        return self._obs()

    def step(self, action):
        self.cell = int(self.w.next_cell[self.cell, action])
        f = int(self.w.flag_of_cell[self.cell])
        if f >= 0:
            self.mask |= 1 << f
        terminated = self.cell == self.w.goal_cell
        reward = 100.0 * bin(self.mask).count("1") if terminated else 0.0
        obs, info = self._obs()
        return obs, reward, terminated, False, info


class ReferenceShaping(gym.Wrapper):
    """Fig. 1 plan potential + static table, potential-based shaping, in plain Python."""

    def __init__(self, env: gym.Env, world: World, shaping: Shaping) -> None:
        super().__init__(env)
        self.w = world
        self.s = shaping
        self.plan, self.static, self.use_plan = shaping.tables(world.n_abstract)
        self.max_table = [0.0] * world.n_abstract
        self.last = 0.0
        self.phi = 0.0

    def _z(self, obs: int) -> int:
        cell, mask = obs >> self.w.n_flags, obs & ((1 << self.w.n_flags) - 1)
        return (int(self.w.area_of_cell[cell]) << self.w.n_flags) | mask

    def _potential(self, obs: int) -> float:
        z = self._z(obs)
        value = 0.0
        if self.use_plan:
            step = int(self.plan[z])
            if step >= 0:
                self.last = float(step)
                value = self.last
            elif not self.s.strict:
                if self.last > self.max_table[z]:
                    self.max_table[z] = self.last
                    value = self.last
                else:
                    self.last = self.max_table[z]
                    value = self.max_table[z]
        return self.s.plan_weight * value + float(self.static[z])

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.last = 0.0
        self.phi = self._potential(obs)
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        phi2 = self._potential(obs)
        phi_f = 0.0 if (terminated and self.s.zero_terminal) else phi2
        f = self.s.gamma * phi_f - self.phi
        self.phi = phi2
        info = dict(info, env_reward=reward, shaping=f, potential=phi2)
        return obs, reward + f, terminated, truncated, info


# ---------------------------------------------------------------------------------------
# Worlds and potentials
# ---------------------------------------------------------------------------------------


def random_world(seed: int, rows: int = 5, cols: int = 6, n_flags: int = 2, max_steps: int = 10_000) -> World:
    rng = np.random.default_rng(seed)
    n = rows * cols
    next_cell = np.empty((n, N_ACTIONS), dtype=np.int32)
    for r in range(rows):
        for c in range(cols):
            for a, (dr, dc) in enumerate(MOVES):
                r2, c2 = r + dr, c + dc
                ok = 0 <= r2 < rows and 0 <= c2 < cols and rng.random() > 0.25
                next_cell[r * cols + c, a] = r2 * cols + c2 if ok else r * cols + c
    # areas: a 2x2 split of the grid into rooms
    area = np.array([(r >= rows // 2) * 2 + (c >= cols // 2) for r in range(rows) for c in range(cols)], np.int32)
    cells = rng.permutation(n)
    start, goal = int(cells[0]), int(cells[1])
    flag_of_cell = np.full(n, -1, dtype=np.int32)
    flag_of_cell[cells[2 : 2 + n_flags]] = np.arange(n_flags)
    flag_of_cell[start] = 0 if n_flags else -1  # a flag on the start cell is taken at reset
    if n_flags:
        flag_of_cell[cells[2]] = -1
    return World(next_cell, flag_of_cell, area, start, goal, n_flags, max_episode_steps=max_steps)


def potentials(world: World, seed: int) -> dict[str, Shaping | None]:
    rng = np.random.default_rng(seed)
    za = world.n_abstract
    plan = np.full(za, -1, dtype=np.int32)
    chosen = rng.choice(za, size=za // 3, replace=False)
    plan[chosen] = rng.integers(0, 6, size=chosen.size)
    static = rng.normal(0.0, 3.0, size=za)
    return {
        "none": None,
        "plan": Shaping(plan_step=plan, plan_weight=1.5),
        "strict": Shaping(plan_step=plan, plan_weight=1.0, strict=True),
        "static": Shaping(static_phi=static),
        "plan+static": Shaping(plan_step=plan, plan_weight=0.7, static_phi=static, zero_terminal=False),
    }


def generic_run(world: World, shaping: Shaping | None, kind: str, episodes: int, seed: int, planning_steps: int = 5):
    env: gym.Env = TimeLimit(ArrayFlagMaze(world), max_episode_steps=world.max_episode_steps)
    env = ReferenceShaping(env, world, shaping if shaping is not None else Shaping(plan_weight=0.0))
    rng = np.random.default_rng(seed)
    if kind == "sarsa":
        agent = Sarsa(world.n_states, world.n_actions, rng=rng)
    else:
        agent = DynaQ(world.n_states, world.n_actions, planning_steps=planning_steps, rng=rng)
    res = train(env, agent, episodes, seed=seed)
    return res, agent, rng


# ---------------------------------------------------------------------------------------
# Tests
# ---------------------------------------------------------------------------------------

KINDS = ("sarsa", "dyna_q")
POTENTIALS = ("none", "plan", "strict", "static", "plan+static")


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("pot", POTENTIALS)
@pytest.mark.parametrize("max_steps", [10_000, 12])
def test_engine_matches_generic_path(kind: str, pot: str, max_steps: int) -> None:
    world = random_world(3, max_steps=max_steps)
    shaping = potentials(world, 4)[pot]
    episodes = 300
    ref, agent, ref_rng = generic_run(world, shaping, kind, episodes, seed=11)
    rng = np.random.default_rng(11)
    res = run_engine(world, shaping, Learner(kind=kind, planning_steps=5), episodes, rng)
    np.testing.assert_array_equal(res.steps, ref.steps)
    np.testing.assert_array_equal(res.env_return, ref.env_return)
    np.testing.assert_array_equal(res.shaped_return, ref.shaped_return)
    np.testing.assert_array_equal(res.flags, ref.flags)
    np.testing.assert_array_equal(res.q, agent.q)
    # both paths consumed exactly the same number of draws
    assert rng.random() == ref_rng.random()
    if max_steps == 12:
        assert (res.steps == 12).any() and (res.steps < 12).any()  # truncation is exercised
    if kind == "dyna_q":
        assert res.state.n_seen == agent.n_seen


def test_fig1_max_table_matches_reference() -> None:
    world = random_world(5)
    shaping = potentials(world, 6)["plan"]
    env = ReferenceShaping(TimeLimit(ArrayFlagMaze(world), world.max_episode_steps), world, shaping)
    agent = Sarsa(world.n_states, world.n_actions, rng=np.random.default_rng(1))
    train(env, agent, 100)
    res = run_engine(world, shaping, Learner("sarsa"), 100, np.random.default_rng(1))
    np.testing.assert_array_equal(res.state.max_table, np.array(env.max_table))
    assert res.state.max_table.max() > 0  # the non-plan branch was exercised


def test_determinism_and_chunking() -> None:
    world = random_world(7, rows=6, cols=7, n_flags=3)
    shaping = potentials(world, 8)["plan+static"]
    for kind in KINDS:
        learner = Learner(kind=kind)
        a = run_engine(world, shaping, learner, 200, np.random.default_rng(5))
        b = run_engine(world, shaping, learner, 200, np.random.default_rng(5))
        np.testing.assert_array_equal(a.q, b.q)
        np.testing.assert_array_equal(a.shaped_return, b.shaped_return)
        # a run split in two chunks equals the whole run
        eps = epsilon_array(200)
        rng = np.random.default_rng(5)
        c1 = run_engine(world, shaping, learner, eps[:80], rng)
        c2 = run_engine(world, shaping, learner, eps[80:], rng, state=c1.state)
        np.testing.assert_array_equal(np.concatenate([c1.steps, c2.steps]), a.steps)
        np.testing.assert_array_equal(c2.q, a.q)


def test_visit_recorder() -> None:
    world = random_world(9)
    env = TimeLimit(ArrayFlagMaze(world), world.max_episode_steps)
    rng = np.random.default_rng(2)
    res = run_engine(world, None, Learner("sarsa"), 60, np.random.default_rng(2), record_episodes=20)
    # replay the engine's first 20 episodes in Python with the same draws
    agent = Sarsa(world.n_states, world.n_actions, rng=rng)
    entries = np.zeros(world.n_abstract, dtype=np.int64)
    states, abstract = set(), set()
    eps = epsilon_array(60)

    def z_of(o: int) -> int:
        return world.abstract_index(o >> world.n_flags, o & ((1 << world.n_flags) - 1))

    for ep in range(20):
        obs, _ = env.reset()
        z = z_of(obs)
        entries[z] += 1
        states.add(obs)
        abstract.add(z)
        a = agent.begin_episode(obs, eps[ep])
        while a is not None:
            obs, r, term, trunc, _ = env.step(a)
            z2 = z_of(obs)
            if z2 != z:
                entries[z2] += 1
            z = z2
            states.add(obs)
            abstract.add(z)
            a = agent.update(float(r), obs, term, trunc)
    v = res.visits
    assert v is not None and v.episodes == 20
    np.testing.assert_array_equal(v.entries, entries)
    assert v.n_states_visited == len(states)
    assert v.n_abstract_visited == len(abstract)
    assert set(np.flatnonzero(v.visited_states)) == states


def test_paper_epsilon_schedule() -> None:
    eps = epsilon_array(100_000)
    assert eps[0] == 0.3 and eps[-1] == pytest.approx(0.01, abs=1e-15)
    assert linear_epsilon(0, 1) == 0.3
    assert np.all(np.diff(eps) < 0)


def test_engine_state_shapes() -> None:
    world = random_world(1)
    st = EngineState.fresh(world, with_model=False)
    with pytest.raises(Exception, match="model"):
        run_engine(world, None, Learner("dyna_q"), 2, 0, state=st)


def test_bench_engine_runs() -> None:
    world = random_world(3)
    out = bench_engine(world, episodes=20, repeats=1)
    assert set(out) == {"sarsa", "dyna_q"} and all(v > 0 for v in out.values())


def test_real_env() -> None:
    base = FlagMazeEnv("correct")
    world = World.from_env(base, max_episode_steps=300)
    shaping = potentials(world, 12)["plan+static"]
    env = ReferenceShaping(TimeLimit(base, max_episode_steps=300), world, shaping)
    for kind in KINDS:
        rng = np.random.default_rng(21)
        agent = (
            Sarsa(world.n_states, 8, rng=rng)
            if kind == "sarsa"
            else DynaQ(world.n_states, 8, planning_steps=3, rng=rng)
        )
        env.max_table = [0.0] * world.n_abstract
        ref = train(env, agent, 20, seed=0)
        res = run_engine(world, shaping, Learner(kind, planning_steps=3), 20, np.random.default_rng(21))
        np.testing.assert_array_equal(res.steps, ref.steps)
        np.testing.assert_array_equal(res.shaped_return, ref.shaped_return)
        np.testing.assert_array_equal(res.flags, ref.flags)
        np.testing.assert_array_equal(res.q, agent.q)
