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
from numba import njit

from planshape.agents import DynaQ, Sarsa, epsilon_array, linear_epsilon, train
from planshape.envs import FlagMazeEnv
from planshape.experiments.compiled import engine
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


def random_world(
    seed: int, rows: int = 5, cols: int = 6, n_flags: int = 2, max_steps: int = 10_000, moves: tuple = MOVES
) -> World:
    rng = np.random.default_rng(seed)
    n = rows * cols
    next_cell = np.empty((n, len(moves)), dtype=np.int32)
    for r in range(rows):
        for c in range(cols):
            for a, (dr, dc) in enumerate(moves):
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


# Numbers of the kernel before issue 10 (the old [s, a] model tables), computed with that kernel:
# the compact model and the learner options must leave them unchanged.
GOLDEN = {
    ("sarsa", False): (68432, "df539c891e8a7137"),
    ("sarsa", True): (599377, "afcaf0ff4bfeeb18"),
    ("dyna_q", False): (14450, "1837a78c42c58a6a"),
    ("dyna_q", True): (80597, "898771af16609afd"),
}


@pytest.mark.parametrize("kind,shaped", list(GOLDEN))
def test_default_numbers_are_the_old_kernels(kind: str, shaped: bool) -> None:
    import hashlib

    world = World.from_env(FlagMazeEnv("correct"), max_episode_steps=2000)
    static = np.random.default_rng(3).normal(0.0, 5.0, world.n_abstract)
    shaping = Shaping(static_phi=static, zero_terminal=False) if shaped else None
    res = run_engine(world, shaping, Learner(kind=kind), 300, np.random.default_rng(42))
    digest = hashlib.sha256(res.q.tobytes() + res.steps.tobytes() + res.env_return.tobytes()).hexdigest()[:16]
    assert (int(res.steps.sum()), digest) == GOLDEN[kind, shaped]


OPTIONS = [{"q_init": 3.5}, {"q_init": -2.0, "tie_break": "first"}, {"tie_break": "first"}]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("options", OPTIONS, ids=str)
def test_learner_options_match_generic_path(kind: str, options: dict) -> None:
    world = random_world(3, max_steps=40)
    shaping = potentials(world, 4)["plan+static"]
    env: gym.Env = TimeLimit(ArrayFlagMaze(world), max_episode_steps=world.max_episode_steps)
    env = ReferenceShaping(env, world, shaping)
    ref_rng = np.random.default_rng(11)
    agent = (
        Sarsa(world.n_states, world.n_actions, rng=ref_rng, **options)
        if kind == "sarsa"
        else DynaQ(world.n_states, world.n_actions, planning_steps=5, rng=ref_rng, **options)
    )
    ref = train(env, agent, 200, seed=11)
    rng = np.random.default_rng(11)
    res = run_engine(world, shaping, Learner(kind=kind, planning_steps=5, **options), 200, rng)
    np.testing.assert_array_equal(res.steps, ref.steps)
    np.testing.assert_array_equal(res.shaped_return, ref.shaped_return)
    np.testing.assert_array_equal(res.q, agent.q)
    assert rng.random() == ref_rng.random()
    # the options changed the run: against the defaults, some number differs
    default = run_engine(world, shaping, Learner(kind=kind, planning_steps=5), 200, np.random.default_rng(11))
    assert not np.array_equal(default.q, res.q)


def test_q_init_fills_a_fresh_q_and_first_tie_break_draws_nothing() -> None:
    world = random_world(5)
    st = EngineState.fresh(world, with_model=False, q_init=7.25)
    assert (st.q == 7.25).all()
    # Greedy everywhere (eps = 0), Q starts tied: each selection draws only its exploration
    # test with "first" (one draw), and more with "random" (the ties of a fresh row).
    for tie_break, extra in (("first", False), ("random", True)):
        rng = np.random.default_rng(0)
        res = run_engine(world, None, Learner("sarsa", q_init=1.0, tie_break=tie_break), np.zeros(1), rng)
        terminated = not res.truncated[0]
        selections = 1 + int(res.steps[0]) - int(terminated)  # no action is drawn after a terminal step
        ref = np.random.default_rng(0)
        ref.random(selections)
        assert (rng.random() != ref.random()) == extra


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"q_init": float("nan")}, "q_init must be a finite number, got nan"),
        ({"q_init": float("inf")}, "got inf"),
        ({"q_init": "0"}, "got '0'"),
        ({"q_init": True}, "got True"),
        ({"tie_break": "last"}, "tie_break must be 'random' or 'first', got 'last'"),
        ({"tie_break": None}, "got None"),
    ],
)
def test_learner_options_are_validated(kwargs: dict, match: str) -> None:
    from planshape.errors import ConfigurationError

    with pytest.raises(ConfigurationError, match=match):
        Learner("dyna_q", **kwargs)


def _line_world(goal_reachable: bool, max_steps: int) -> World:
    # Cell 0 (start) -> 1 -> 2 (goal) whatever the action; without the goal, cell 1 loops on itself.
    nxt = np.array([[1, 1], [2, 2] if goal_reachable else [1, 1], [2, 2]], dtype=np.int32)
    return World(next_cell=nxt, flag_of_cell=np.array([-1, 0, -1]), area_of_cell=np.array([0, 0, 1]),
                 start_cell=0, goal_cell=2, n_flags=1, max_episode_steps=max_steps)


@pytest.mark.parametrize("kind", KINDS)
def test_truncated_marks_episodes_cut_at_the_cap(kind: str) -> None:
    # The goal reached on exactly the last allowed step: steps == cap, yet terminated, not truncated.
    res = run_engine(_line_world(True, 2), None, Learner(kind), 5, np.random.default_rng(0))
    assert (res.steps == 2).all() and (res.env_return == 100.0).all()
    assert res.truncated.dtype == np.bool_ and not res.truncated.any()
    # No way to the goal: every episode is cut at the cap.
    res = run_engine(_line_world(False, 3), None, Learner(kind), 5, np.random.default_rng(0))
    assert (res.steps == 3).all() and res.truncated.all() and (res.env_return == 0).all()


def test_truncated_agrees_with_the_generic_path() -> None:
    world = random_world(2, max_steps=4)
    env = TimeLimit(ArrayFlagMaze(world), max_episode_steps=4)
    agent = Sarsa(world.n_states, world.n_actions, rng=np.random.default_rng(4))
    cut = []
    eps = epsilon_array(100)
    for ep in range(100):
        obs, _ = env.reset()
        a = agent.begin_episode(obs, eps[ep])
        while a is not None:
            obs, r, term, trunc, _ = env.step(a)
            a = agent.update(float(r), obs, term, trunc)
        cut.append(trunc and not term)
    res = run_engine(world, None, Learner("sarsa"), 100, np.random.default_rng(4))
    np.testing.assert_array_equal(res.truncated, np.array(cut))
    assert res.truncated.any() and not res.truncated.all()
    # some episode reached the goal on the cap's own step: steps alone would count it as cut
    assert ((res.steps == 4) & ~res.truncated).any()


def test_model_arrays_list_the_seen_pairs_as_the_python_agent() -> None:
    world = random_world(3)
    rng = np.random.default_rng(2)
    agent = DynaQ(world.n_states, world.n_actions, planning_steps=5, rng=rng)
    train(TimeLimit(ArrayFlagMaze(world), world.max_episode_steps), agent, 30)
    res = run_engine(world, None, Learner("dyna_q", planning_steps=5), 30, np.random.default_rng(2))
    m = res.state.model_arrays(world.n_actions)
    seen = agent.seen[: agent.n_seen]
    np.testing.assert_array_equal(m["state"], seen[:, 0])
    np.testing.assert_array_equal(m["action"], seen[:, 1])
    np.testing.assert_array_equal(m["reward"], agent.model_reward[seen[:, 0], seen[:, 1]])
    np.testing.assert_array_equal(m["terminal"], agent.model_terminal[seen[:, 0], seen[:, 1]])
    live = ~m["terminal"]
    np.testing.assert_array_equal(m["next"][live], agent.model_next[seen[live, 0], seen[live, 1]])
    assert m["terminal"].any() and live.any()


# ---------------------------------------------------------------------------------------
# The kernel's own PCG64 and the other bit generators
# ---------------------------------------------------------------------------------------


@njit
def _draw_with_engine_pcg(other: np.random.Generator, pcg: np.ndarray, n: int) -> np.ndarray:
    out = np.empty(n)
    for i in range(n):
        out[i] = engine._random(other, pcg)  # with a state in pcg, `other` is not drawn from
    return out


def _pcg64_generators() -> list[np.random.Generator]:
    jumped = np.random.Generator(np.random.PCG64(7).jumped(3))
    used = np.random.default_rng(11)
    used.integers(0, 10, size=5, dtype=np.uint32)  # leaves a buffered uint32 in the state
    return [np.random.default_rng(0), np.random.default_rng(2**100 + 1), jumped, used]


@pytest.mark.parametrize("index", range(4))
def test_engine_pcg64_is_numpys_stream_and_state(index: int) -> None:
    rng, ref = _pcg64_generators()[index], _pcg64_generators()[index]
    pcg = engine._pcg_state(rng)
    assert pcg.shape == (4,)
    other = np.random.default_rng(99)
    np.testing.assert_array_equal(_draw_with_engine_pcg(other, pcg, 100_000), ref.random(100_000))
    assert other.random() == np.random.default_rng(99).random()
    engine._pcg_write_back(rng, pcg)
    assert rng.bit_generator.state == ref.bit_generator.state
    u32 = {"size": 3, "dtype": np.uint32}
    assert rng.integers(0, 2**32, **u32).tolist() == ref.integers(0, 2**32, **u32).tolist()


def test_run_leaves_the_whole_generator_state_as_the_generic_path() -> None:
    # A buffered uint32 (has_uint32/uinteger) must survive the engine's write-back.
    world = random_world(3, max_steps=60)
    shaping = potentials(world, 4)["plan+static"]
    rng, ref_rng = np.random.default_rng(8), np.random.default_rng(8)
    for g in (rng, ref_rng):
        g.integers(0, 10, size=3, dtype=np.uint32)
    env = ReferenceShaping(TimeLimit(ArrayFlagMaze(world), world.max_episode_steps), world, shaping)
    agent = DynaQ(world.n_states, world.n_actions, planning_steps=5, rng=ref_rng)
    ref = train(env, agent, 40)
    res = run_engine(world, shaping, Learner("dyna_q", planning_steps=5), 40, rng)
    np.testing.assert_array_equal(res.steps, ref.steps)
    np.testing.assert_array_equal(res.q, agent.q)
    assert rng.bit_generator.state == ref_rng.bit_generator.state
    assert rng.bit_generator.state["has_uint32"] == 1


def _same_state(a: object, b: object) -> bool:
    # bit_generator.state dicts; MT19937's holds an array
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same_state(a[k], b[k]) for k in a)
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(a, b)
    return a == b


@pytest.mark.parametrize("bit_generator", [np.random.PCG64DXSM, np.random.MT19937, np.random.Philox])
@pytest.mark.parametrize("kind", KINDS)
def test_other_bit_generators_match_generic_path(bit_generator: type, kind: str) -> None:
    # Not PCG64: the kernel draws through numba's Generator.random, NumPy's own code.
    world = random_world(3, max_steps=200)
    shaping = potentials(world, 4)["plan"]
    rng, ref_rng = np.random.Generator(bit_generator(5)), np.random.Generator(bit_generator(5))
    assert engine._pcg_state(rng).size == 0
    env = ReferenceShaping(TimeLimit(ArrayFlagMaze(world), world.max_episode_steps), world, shaping)
    agent = (
        Sarsa(world.n_states, world.n_actions, rng=ref_rng)
        if kind == "sarsa"
        else DynaQ(world.n_states, world.n_actions, planning_steps=5, rng=ref_rng)
    )
    ref = train(env, agent, 60)
    res = run_engine(world, shaping, Learner(kind, planning_steps=5), 60, rng)
    np.testing.assert_array_equal(res.steps, ref.steps)
    np.testing.assert_array_equal(res.shaped_return, ref.shaped_return)
    np.testing.assert_array_equal(res.q, agent.q)
    assert _same_state(rng.bit_generator.state, ref_rng.bit_generator.state)
    # the stream really is the other generator's: PCG64 with the same seed runs differently
    pcg_run = run_engine(world, shaping, Learner(kind, planning_steps=5), 60, np.random.default_rng(5))
    assert not np.array_equal(pcg_run.q, res.q)


@pytest.mark.parametrize("n_actions", [4, 5])
@pytest.mark.parametrize("kind", KINDS)
def test_engine_matches_generic_path_with_other_action_counts(n_actions: int, kind: str) -> None:
    # The kernel has a path unrolled for 8 actions and a general one: this is the general one.
    moves = MOVES[::2] + MOVES[1:2] * (n_actions - 4)  # the four straight moves (+ one diagonal)
    world = random_world(6, max_steps=300, moves=moves)
    assert world.n_actions == n_actions
    shaping = potentials(world, 2)["plan+static"]
    ref, agent, ref_rng = generic_run(world, shaping, kind, 150, seed=3)
    rng = np.random.default_rng(3)
    res = run_engine(world, shaping, Learner(kind=kind, planning_steps=5), 150, rng)
    np.testing.assert_array_equal(res.steps, ref.steps)
    np.testing.assert_array_equal(res.shaped_return, ref.shaped_return)
    np.testing.assert_array_equal(res.q, agent.q)
    assert rng.random() == ref_rng.random()
    assert (~res.truncated).any()  # some episode reached the goal
    if kind == "dyna_q":
        m = res.state.model_arrays(n_actions)
        seen = agent.seen[: agent.n_seen]
        np.testing.assert_array_equal(m["state"], seen[:, 0])
        np.testing.assert_array_equal(m["action"], seen[:, 1])


@pytest.mark.parametrize(
    "q,match",
    [
        (lambda q: np.asfortranarray(q), "C-contiguous=False"),
        (lambda q: q.astype(np.float32), "got dtype float32"),
    ],
)
def test_a_carried_over_q_the_kernel_cannot_write_in_place_is_rejected(q, match: str) -> None:
    from planshape.errors import ConfigurationError

    world = random_world(5)
    state = EngineState.fresh(world, with_model=True)
    state.q = q(state.q)
    with pytest.raises(ConfigurationError, match=match):
        run_engine(world, None, Learner("dyna_q"), 2, np.random.default_rng(0), state=state)
