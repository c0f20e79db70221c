"""Knowledge revision while learning: ``shape_env(..., revise=...)`` on real envs and real PDDL, no mocks."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env

import planshape
from paths import FLAGS_DOMAIN, FLAGS_PROBLEM, PDDL
from planning.test_revision_env import _area_cells, _walk_to
from planshape.abstraction import Abstraction
from planshape.envs import flag_maze_abstraction, get_pair
from planshape.errors import ConfigurationError
from planshape.planning.revision import Revision
from planshape.potentials.plan import PlanPotential

ROOT = Path(__file__).resolve().parents[2]
CORRIDOR_DOMAIN = ROOT / "tests" / "data" / "revision" / "domain.pddl"
CORRIDOR_WRONG = ROOT / "tests" / "data" / "revision" / "problem-wrong.pddl"
FLAG_PREDICATES = flag_maze_abstraction.predicates
LEFT, RIGHT = 0, 1


# ----------------------------------------------------------------------------- a 1-D corridor world


class Cells(gym.Env):
    """The world of tests/data/revision: cells c0-c1-c2-c3-c4 in a line, start c0, the episode ends in c4.

    Actions: 0 left, 1 right (a move off either end stays). Reward 1 on reaching c4.
    """

    metadata = {"render_modes": []}

    def __init__(self) -> None:
        self.observation_space = spaces.Discrete(5)
        self.action_space = spaces.Discrete(2)
        self.cell = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.cell = 0
        return self.cell, {"cell": self.cell}

    def step(self, action):
        self.cell = max(0, min(4, self.cell + (1 if int(action) == RIGHT else -1)))
        done = self.cell == 4
        return self.cell, float(done), done, False, {"cell": self.cell}


def _cell_atoms(observation, info):
    return [f"at(c{info['cell']})"]


cells_abstraction = Abstraction(_cell_atoms, predicates=["at"], name="cells")


def _corridor(revise=True, **kw):
    return planshape.shape_env(Cells(), CORRIDOR_DOMAIN, CORRIDOR_WRONG, abstraction=cells_abstraction, gamma=0.9,
                               planner="bfs", revise=revise, **kw)


def _run(env, actions):
    """Step ``actions``; the infos of the steps."""
    infos = []
    for a in actions:
        _, _, terminated, truncated, info = env.step(a)
        infos.append(info)
        if terminated or truncated:
            break
    return infos


# ----------------------------------------------------------------------------- the flag maze pairs


def _flag_env(pair_name, revise, max_steps=10_000, **kw):
    pair = get_pair(pair_name)
    return planshape.shape_env(gym.make(pair.env_id, max_episode_steps=max_steps), PDDL / pair.domain,
                               PDDL / pair.problem, abstraction=flag_maze_abstraction, gamma=0.99, planner="bfs",
                               revise=revise, **kw)


def _through_the_unknown_door(env):
    """Walk to roomE by way of roomC, then through the door into roomB that the knowledge lacks."""
    base = env.unwrapped
    room_e, room_b = _area_cells(base, "roome"), _area_cells(base, "roomb")
    doors = {(c, a) for c in room_e for a, n in enumerate(base.next_cell[c].tolist()) if n in room_b}
    path, _ = _walk_to(env, {c for c, _ in doors}, blocked=(room_b, room_e))
    cell = int(base.start_cell)
    for a in path:  # where the walk ends
        cell = int(base.next_cell[cell][a])
    return [*path, next(a for c, a in sorted(doors) if c == cell)]


def test_plan_too_long_adds_the_door_and_shapes_with_the_14_step_plan():
    assert get_pair("plan-too-long").env_id == "planshape/FlagMaze-PlanTooLong-v0"
    env = _flag_env("plan-too-long", True)
    assert len(env.plan) == 16 and env.revisions == ()
    old_potential = env.potential
    _, info = env.reset(seed=0)
    assert "revision" not in info["planshape"]
    infos = _run(env, _through_the_unknown_door(env))
    assert "robot-in(roomb)" in infos[-1]["planshape"]["abstract_state"]
    assert "revision" not in infos[-1]["planshape"]  # switch="episode": nothing changes mid-episode
    assert env.potential is old_potential
    _, info = env.reset(seed=0)
    rev = info["planshape"]["revision"]
    assert rev["added"] == ["next-to(roome,roomb)"] and rev["removed"] == [] and rev["restored"] == []
    assert rev["episode"] == 0 and rev["plan_length"] == 14 and rev["kept_plan"] is False
    assert "14 step(s)" in rev["message"]
    json.dumps(rev)
    [event] = env.revisions
    assert len(env.plan) == 14 and env.plan is event.plan and env.task is event.task
    assert "next-to(roome,roomb)" in env.task.init
    # The new potential is the revised plan's: Φ of every plan state as a PlanPotential on that plan gives it.
    assert env.potential is not old_potential
    reference = PlanPotential(event.plan.states, predicates=FLAG_PREDICATES)
    z = event.plan.states[7]  # the state after the new door
    fresh = _flag_env("plan-too-long", None)
    assert env.potential(z) == reference(z) == 7.0
    assert fresh.potential(z) != 7.0  # the 16-step plan never holds that state at step 7
    # The potential was rebuilt with the same options (a scale and an offset the user asked for).
    scaled = _flag_env("plan-too-long", True, scale=0.5, offset=-1.0)
    scaled.reset(seed=0)
    _run(scaled, _through_the_unknown_door(scaled))
    scaled.reset(seed=0)
    assert len(scaled.plan) == 14
    assert scaled.potential(event.plan.states[0]) == pytest.approx(-1.0)
    assert scaled.potential(z) == pytest.approx(0.5 * 7 - 1.0)


def _bfs(base, start, is_target, ends=lambda cell: False):
    """Actions from ``start = (cell, mask)`` to the nearest ``(cell, mask)`` with ``is_target`` (BFS in the world).

    Returns the actions and the state reached; a cell where ``ends`` is true is not walked through.
    """
    parents = {start: None}
    queue = [start]
    bits = base._flag_bit
    for node in queue:
        if is_target(*node):
            reached, path = node, []
            while parents[node] is not None:
                node, a = parents[node]
                path.append(a)
            return path[::-1], reached
        if ends(node[0]):
            continue
        for a, n in enumerate(base.next_cell[node[0]].tolist()):
            nxt = (n, node[1] | bits[n])
            if nxt not in parents:
                parents[nxt] = (node, a)
                queue.append(nxt)
    raise AssertionError("no route")


def _walk_in_abstract(base, cell, mask, target_area, target_mask):
    """Actions from ``(cell, mask)`` to a cell of ``target_area`` with exactly ``target_mask``; the state reached."""
    area = [a.lower() for a in base.area_names].index(target_area)
    return _bfs(base, (cell, mask), lambda c, m: int(base.area_of_cell[c]) == area and m == target_mask)


def _mask_of(base, state):
    flags = [a[len("taken("):-1] for a in state if a.startswith("taken(")]
    names = [f.lower() for f in base.flag_names]
    return sum(1 << names.index(f) for f in flags)


def _area_of(state):
    return next(a[len("robot-in("):-1] for a in state if a.startswith("robot-in("))


def test_impossible_transition_removes_the_door_after_the_budget():
    pair = get_pair("impossible-transition")
    attempts = 200
    env = _flag_env("impossible-transition", Revision(attempts=attempts), max_steps=20_000)
    base = env.unwrapped
    plan = env.plan
    door = next(i for i, a in enumerate(plan.actions) if a in ("move(roomb,roome)", "move(roome,roomb)"))
    here = plan.states[door]
    fact = "next-to(" + ",".join(env.task.actions[plan.actions[door]].args) + ")"
    env.reset(seed=0)
    # To the plan's state before the door (the world's own route), out of the room once and back,
    # then bump around inside it: the door is never there.
    path, (cell, mask) = _walk_in_abstract(base, base.start_cell, base.flagmask, _area_of(here), _mask_of(base, here))
    _run(env, path)
    out, (c2, m2) = _walk_in_abstract(base, cell, mask, "hallb", mask)
    back, (cell, mask) = _walk_in_abstract(base, c2, m2, _area_of(here), mask)
    _run(env, out + back)
    room = int(base.area_of_cell[cell])
    rng = np.random.default_rng(0)
    stays = 0
    while env.revision.log.visits(here) < attempts - 1:
        moves = [a for a, n in enumerate(base.next_cell[int(base.cell)].tolist())
                 if int(base.area_of_cell[n]) == room and not base._flag_bit[n] & ~base.flagmask]
        env.step(int(rng.choice(moves)))
        stays += 1
    assert env.revision.log.visits(here) == attempts - 1
    env.reset(seed=0)
    assert env.revisions == ()  # one step short of the budget
    # The next episode walks back and spends one more step there: the budget is reached.
    env_path, _ = _walk_in_abstract(base, base.start_cell, base.flagmask, _area_of(here), _mask_of(base, here))
    _run(env, env_path)
    env.step(next(a for a, n in enumerate(base.next_cell[int(base.cell)].tolist())
                  if int(base.area_of_cell[n]) == room and not base._flag_bit[n] & ~base.flagmask))
    visits = env.revision.log.visits(here)
    assert visits >= attempts
    _, info = env.reset(seed=0)
    rev = info["planshape"]["revision"]
    assert rev is not None and rev["removed"] == [fact] and rev["added"] == [] and rev["episode"] == 1
    assert fact not in env.task.init and plan.actions[door] not in env.plan.actions
    assert pair.problem.endswith("problem-impossible-transition.pddl") and stays > 0


# ----------------------------------------------------------------------------- the corridor: both revisions


def test_corridor_adds_the_missing_link_and_removes_the_invented_one():
    env = _corridor(Revision(attempts=20))
    assert env.plan.actions == ("step(c0,c4)",)
    env.reset(seed=0)
    _run(env, [RIGHT, LEFT] + [LEFT] * 18 + [RIGHT] * 4)  # 20 steps in c0, then the real corridor to c4
    assert env.revision.log.visits(["at(c0)"]) == 20
    _, info = env.reset()
    rev = info["planshape"]["revision"]
    assert rev["added"] == ["adj(c2,c3)"] and rev["removed"] == ["adj(c0,c4)"] and rev["plan_length"] == 4
    assert env.plan.actions == ("step(c0,c1)", "step(c1,c2)", "step(c2,c3)", "step(c3,c4)")
    # The new plan's potential shapes the next episode: one step per cell.
    infos = _run(env, [RIGHT] * 4)
    assert [i["planshape"]["potential"] for i in infos] == [1.0, 2.0, 3.0, 4.0]
    assert [i["planshape"]["plan_step"] for i in infos] == [1, 2, 3, 4]


def test_k_and_min_episodes_are_respected():
    walk_back = [RIGHT, RIGHT, RIGHT, LEFT, RIGHT, RIGHT]  # c3 -> c2: needs adj(c3,c2), which the knowledge lacks
    # K = 1: the second piece of evidence is never used.
    env = _corridor(Revision(max_revisions=1))
    env.reset(seed=0)
    _run(env, [RIGHT] * 4)
    for _ in range(3):
        env.reset()
        _run(env, walk_back)
    env.reset()
    assert [sorted(e.added) for e in env.revisions] == [["adj(c2,c3)"]]
    # min_episodes = 2: evidence of episode 1 waits until the boundary after episode 2.
    env = _corridor(Revision(min_episodes=2, max_revisions=5))
    env.reset(seed=0)
    _run(env, [RIGHT] * 4)
    env.reset()  # the boundary after episode 0: the first revision
    _run(env, walk_back)
    _, info = env.reset()  # after episode 1: too soon
    assert len(env.revisions) == 1 and info["planshape"]["revision"]["episode"] == 0
    _run(env, [RIGHT] * 4)
    _, info = env.reset()  # after episode 2
    assert [e.episode for e in env.revisions] == [0, 2] and sorted(env.revisions[1].added) == ["adj(c3,c2)"]
    assert info["planshape"]["revision"]["added"] == ["adj(c3,c2)"]
    # Nothing new: no more events, however many episodes pass.
    for _ in range(4):
        _run(env, [RIGHT] * 4)
        env.reset()
    assert len(env.revisions) == 2


def test_an_unsolvable_revision_keeps_the_potential_and_warns_once():
    env = _corridor(Revision(attempts=20))
    potential, plan = env.potential, env.plan
    env.reset(seed=0)
    _run(env, [RIGHT, LEFT] + [LEFT] * 19)  # 20 steps in c0: adj(c0,c4) refuted, and unreachable goal
    with pytest.warns(UserWarning, match="last solvable plan"):
        _, info = env.reset()
    rev = info["planshape"]["revision"]
    assert rev["removed"] == ["adj(c0,c4)"] and rev["plan_length"] == len(plan) and rev["kept_plan"] is True
    assert env.potential is potential and env.plan is plan and "adj(c0,c4)" in env.task.init
    _run(env, [RIGHT, LEFT] * 20)  # at(c1) reaches its budget too: new evidence, but the same dead end
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.reset()
    assert len(env.revisions) == 1 and env.potential is potential  # not tried again


def test_switch_step_shapes_the_switching_step_with_both_potentials():
    env = _corridor(Revision(attempts=20, min_episodes=0), switch="step")
    old = env.potential
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="last solvable plan"):
        infos = _run(env, [RIGHT, LEFT] + [LEFT] * 19)  # the removal alone is unsolvable: kept, mid-episode
    assert infos[-1]["planshape"]["revision"]["kept_plan"] and env.potential is old
    infos = _run(env, [RIGHT, RIGHT, RIGHT])  # c2 -> c3: the missing link is seen, and revised at this step
    before, at_switch = infos[-2]["planshape"], infos[-1]["planshape"]
    rev = at_switch["revision"]
    assert rev["added"] == ["adj(c2,c3)"] and rev["removed"] == ["adj(c0,c4)"] and rev["plan_length"] == 4
    assert env.potential is not old and len(env.plan) == 4
    # F at the switch is γ Φ_new(s') − Φ_old(s): Φ_old(s) is the old potential's value of c2 in this episode
    # (replayed on a copy of the old plan's potential), Φ_new(s') a fresh potential of the new plan at c3.
    replay = PlanPotential(planshape.solve(planshape.load_task(CORRIDOR_DOMAIN, CORRIDOR_WRONG), "bfs").states,
                           predicates=["at"])
    replay.reset()
    for cell in [0, 1, 0] + [0] * 19 + [1, 2]:
        phi_old = replay(frozenset([f"at(c{cell})"]))
    new = PlanPotential(env.plan.states, predicates=["at"])
    phi_new = new(frozenset(["at(c3)"]))
    assert before["potential"] == phi_old and at_switch["potential"] == phi_new == 3.0
    assert at_switch["shaping"] == 0.9 * phi_new - phi_old
    assert at_switch["shaping"] != 0.9 * old(frozenset(["at(c3)"])) - phi_old  # not the old potential's F
    infos = _run(env, [RIGHT])
    assert infos[-1]["planshape"]["shaping"] == 0.9 * 0.0 - 3.0  # terminal: Φ = 0; from the new potential's 3


# ----------------------------------------------------------------------------- off, checks, files


def _rewards(env, seed=0, steps=600):
    rng = np.random.default_rng(seed)
    out = []
    env.reset(seed=seed)
    for _ in range(steps):
        _, r, terminated, truncated, info = env.step(int(rng.integers(env.action_space.n)))
        out.append((r, info["planshape"]["shaping"], info["planshape"]["potential"]))
        if terminated or truncated:
            env.reset()
    return out


def test_revise_none_is_bit_identical_and_adds_no_info_key():
    def make(**kw):
        return planshape.shape_env(gym.make("planshape/FlagMaze-v0", max_episode_steps=100), FLAGS_DOMAIN,
                                   FLAGS_PROBLEM, abstraction=flag_maze_abstraction, gamma=0.99, planner="bfs", **kw)

    today, off, on = make(), make(revise=None), make(revise=True)
    assert off.revision is None and off.revisions == ()
    base = _rewards(today)
    assert _rewards(off) == base
    # Correct knowledge, a short run: revision on never revises, and the shaping is the same too.
    assert _rewards(on) == base and on.revisions == () and len(on.revision.log) == 600
    _, info = off.reset(seed=1)
    assert "revision" not in info["planshape"]
    with pytest.raises(ConfigurationError, match="revise=True"):
        off.revision_log("x.jsonl")


@pytest.mark.parametrize("bad", [1, "yes", {"attempts": 3}, 0.5])
def test_bad_revise_is_refused_up_front(bad):
    with pytest.raises(ConfigurationError, match="revise must be") as err:
        _corridor(bad)
    assert repr(bad) in str(err.value)


def test_bad_switch_and_revision_log_are_refused():
    with pytest.raises(ConfigurationError, match="switch must be"):
        _corridor(True, switch="now")
    with pytest.raises(ConfigurationError, match="options of revise"):
        _corridor(None, switch="step")
    with pytest.raises(ConfigurationError, match="revision_log must be"):
        _corridor(True, revision_log=3)
    with pytest.raises(ConfigurationError, match="Potential object"):
        _corridor(True, potential=PlanPotential([["at(c0)"]], predicates=["at"]))


@pytest.mark.filterwarnings("ignore:.*different from the unwrapped:UserWarning")
def test_check_env_passes_with_revision():
    env = _flag_env("plan-too-long", True, max_steps=200)
    check_env(env, skip_render_check=True)
    assert env.revision is not None


def test_log_and_revised_problem_are_written_where_asked(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    env = _corridor(Revision(attempts=20), revision_log=out / "auto.jsonl")
    env.reset(seed=0)
    _run(env, [RIGHT, LEFT] + [LEFT] * 18 + [RIGHT] * 4)
    env.reset()
    auto = [json.loads(line) for line in (out / "auto.jsonl").read_text().splitlines()]
    assert len(auto) == 1 and auto[0]["added"] == ["adj(c2,c3)"] and auto[0]["removed"] == ["adj(c0,c4)"]
    path = env.revision_log(out / "events.jsonl")
    assert path == out / "events.jsonl" and path.read_text() == (out / "auto.jsonl").read_text()
    problem = env.write_revised_problem(out / "revised.pddl")
    task = planshape.load_task(CORRIDOR_DOMAIN, problem)
    assert "adj(c2,c3)" in task.init and "adj(c0,c4)" not in task.init and task.init == env.task.init
    assert planshape.solve(task, "bfs").actions == env.plan.actions
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # nothing in the cwd
    with pytest.raises(ConfigurationError):
        env.revision_log("")


def test_a_combination_is_rebuilt_and_the_spec_keeps_revise():
    env = _corridor(Revision(attempts=20), potential={"plan": 1.0, "goal-count": 0.5})
    env.reset(seed=0)
    _run(env, [RIGHT, LEFT] + [LEFT] * 18 + [RIGHT] * 4)
    env.reset()
    assert len(env.plan) == 4 and type(env.potential).__name__ == "WeightedSum"
    assert env.potential(frozenset(["at(c3)"])) == 3.0  # the new plan's step 3, and no goal reached (0.5 * 0)
    # Files and revise=True have a JSON form: the spec re-makes a revising env.
    flag = _flag_env("plan-too-long", True, max_steps=50)
    spec = flag.spec.to_json()
    assert '"revise": true' in spec
    again = gym.make(flag.spec)
    assert again.revision is not None and again.revision.params == Revision()


# ----------------------------------------------------------------------------- goal revision (missing goal)


def _to_goal_with(base, target_mask):
    """Actions from the start to the goal cell arriving with exactly ``target_mask`` (the goal cell ends episodes)."""
    start = (int(base.start_cell), base._flag_bit[int(base.start_cell)])
    goal = base.goal_cell
    return _bfs(base, start, lambda c, m: c == goal and m == target_mask, ends=lambda c: c == goal)[0]


def _flag_bit(base, flag):
    return 1 << [f.lower() for f in base.flag_names].index(flag)


def test_missing_goal_adds_the_flag_the_reward_asks_for():
    env = _flag_env("missing-goal", Revision(goals=True))
    base = env.unwrapped
    assert len(env.plan) == 13 and "taken(flagb)" not in env.task.goal
    without = _flag_bit(base, "flaga")  # ends with flag A only, then with flags A and B: a pair
    for episode, mask in enumerate((without, without | _flag_bit(base, "flagb"))):
        _, info = env.reset(seed=episode)
        assert "revision" not in info["planshape"]
        infos = _run(env, _to_goal_with(base, mask))
        assert infos[-1]["planshape"]["env_reward"] > 0 and "revision" not in infos[-1]["planshape"]
    ends = env.revision.log.ends()
    assert [e.count for e in ends.values()] == [1, 1] and len(env.revision.log.episodes) == 2
    _, info = env.reset(seed=2)
    rev = info["planshape"]["revision"]
    assert rev["goals_added"] == ["taken(flagb)"] and rev["added"] == rev["removed"] == []
    assert rev["episode"] == 1 and rev["plan_length"] == 16 and "added to the goal taken(flagb)" in rev["message"]
    json.dumps(rev)
    assert "taken(flagb)" in env.task.goal and "take(flagb,roomb)" in env.plan.actions
    # The same episodes with goal revision off (the default) revise nothing.
    off = _flag_env("missing-goal", True)
    for episode, mask in enumerate((without, without | _flag_bit(base, "flagb"))):
        off.reset(seed=episode)
        _run(off, _to_goal_with(base, mask))
    off.reset(seed=2)
    assert off.revisions == () and len(off.plan) == 13 and len(off.revision.log.ends()) == 2


def test_a_truncated_episode_is_no_terminal_state():
    env = _flag_env("missing-goal", Revision(goals=True), max_steps=5)
    env.reset(seed=0)
    infos = _run(env, [0] * 10)
    assert len(infos) == 5
    env.reset(seed=1)
    assert env.revision.log.ends() == {} and len(env.revision.log) == 5
