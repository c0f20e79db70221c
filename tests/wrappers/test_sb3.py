"""ShapingLogger with real Stable-Baselines3 PPO on the shaped flag maze."""

import csv
import math
import subprocess
import sys
import textwrap
import warnings

import gymnasium as gym
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.callbacks import BaseCallback, CallbackList  # noqa: E402
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402
from stable_baselines3.common.logger import configure  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize  # noqa: E402

from paths import FIG5, FLAGS_DOMAIN, FLAGS_PROBLEM  # noqa: E402
from planshape import ConfigurationError, shape_env  # noqa: E402
from planshape.envs import flag_maze_abstraction  # noqa: E402
from planshape.errors import MissingDependencyError  # noqa: E402
from planshape.wrappers.sb3 import INFO_KEY, ShapingLogger, shaping_facts, shaping_gammas  # noqa: E402

STEPS = 50  # a short time limit, so that 128 steps per env finish episodes
KEYS = ["planshape/shaping_mean", "planshape/ep_env_return_mean", "planshape/ep_shaped_return_mean",
        "planshape/ep_plan_step_max_mean", "planshape/episodes"]


@pytest.fixture(autouse=True, scope="module")
def _one_torch_thread():
    # On the project's shared 2-core machine torch's default threads make these short runs ~10x slower.
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def _shape(env, gamma=0.99):
    # The plan file (Fig. 5's 16-step plan) instead of a planner: the planners are tested elsewhere.
    return shape_env(env, FLAGS_DOMAIN, FLAGS_PROBLEM, abstraction=flag_maze_abstraction, gamma=gamma,
                     plan_file=FIG5)


def _shaped_env(gamma=0.99):
    return _shape(gym.make("planshape/FlagMaze-v0", max_episode_steps=STEPS), gamma)


def _outside_monitor(gamma=0.99):
    # wrapper_class= is applied by make_vec_env outside its Monitor: ShapeReward(Monitor(env)).
    return make_vec_env("planshape/FlagMaze-v0", n_envs=2, seed=0, env_kwargs={"max_episode_steps": STEPS},
                        wrapper_class=lambda env: _shape(env, gamma))


def _learn(venv, tmp_path, callback=None, gamma=0.99):
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, gamma=gamma, seed=0, device="cpu")
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(256, callback=callback or ShapingLogger())
    with open(tmp_path / "progress.csv", newline="") as f:
        return model, list(csv.DictReader(f))


def _value(row, key):
    return float(row[key]) if row.get(key) not in (None, "") else None


def test_logger_receives_the_shaping_keys_with_plausible_values(tmp_path):
    _, rows = _learn(_outside_monitor(), tmp_path)
    assert len(rows) == 2  # two rollouts of 2 x 64 steps
    for row in rows:
        for key in KEYS:
            assert _value(row, key) is not None, f"{key} missing in {row}"
        # Monitor is inside ShapeReward here, so SB3's ep_rew_mean is the env's own return: the same episodes.
        assert _value(row, "planshape/ep_env_return_mean") == pytest.approx(_value(row, "rollout/ep_rew_mean"),
                                                                            abs=1e-5)
        assert 0 <= _value(row, "planshape/ep_plan_step_max_mean") <= 16
        assert math.isfinite(_value(row, "planshape/shaping_mean"))
        # |F| = |γΦ(s') − Φ(s)| <= (1 + γ) max Φ = 1.99 * 16 with the plan potential at scale 1.
        assert abs(_value(row, "planshape/shaping_mean")) <= 1.99 * 16
    # 128 steps per env, episodes of 50: two episodes per env.
    assert [_value(r, "planshape/episodes") for r in rows] == [2, 4]


class _Recorder(BaseCallback):
    """Keeps every step's infos and dones, to recompute what ShapingLogger logged."""

    def __init__(self):
        super().__init__()
        self.steps = []

    def _on_step(self):
        self.steps.append(([dict(i) for i in self.locals["infos"]], list(self.locals["dones"])))
        return True


def test_logged_values_are_the_means_of_the_raw_infos(tmp_path):
    recorder = _Recorder()
    _, rows = _learn(_outside_monitor(), tmp_path, callback=CallbackList([ShapingLogger(), recorder]))
    shaping, env_ret, shaped_ret, plan_max = [], [], [], []
    acc = [[0.0, 0.0, 0] for _ in range(2)]
    for infos, dones in recorder.steps:
        for i, info in enumerate(infos):
            facts = info[INFO_KEY]
            shaping.append(facts["shaping"])
            acc[i][0] += facts["env_reward"]
            acc[i][1] += facts["env_reward"] + facts["shaping"]
            acc[i][2] = max(acc[i][2], facts["plan_step"] or 0)
            if dones[i]:
                env_ret.append(acc[i][0])
                shaped_ret.append(acc[i][1])
                plan_max.append(acc[i][2])
                acc[i] = [0.0, 0.0, 0]
    last = rows[-1]
    assert _value(last, "planshape/ep_env_return_mean") == pytest.approx(sum(env_ret) / len(env_ret))
    assert _value(last, "planshape/ep_shaped_return_mean") == pytest.approx(sum(shaped_ret) / len(shaped_ret))
    assert _value(last, "planshape/ep_plan_step_max_mean") == pytest.approx(sum(plan_max) / len(plan_max))
    # The first dump covers the first rollout (128 env steps), the second the second one.
    assert _value(rows[0], "planshape/shaping_mean") == pytest.approx(sum(shaping[:128]) / 128)
    assert _value(last, "planshape/shaping_mean") == pytest.approx(sum(shaping[128:]) / 128)
    assert len(shaping) == 256


def test_with_monitor_outside_ep_rew_mean_is_the_shaped_return(tmp_path):
    # An env function that returns a shaped env: make_vec_env puts its Monitor outside, Monitor(ShapeReward(env)).
    venv = make_vec_env(_shaped_env, n_envs=2, seed=0)
    _, rows = _learn(venv, tmp_path)
    for row in rows:
        assert _value(row, "planshape/ep_shaped_return_mean") == pytest.approx(_value(row, "rollout/ep_rew_mean"),
                                                                               abs=1e-5)
    # The shaping did something: F summed over an episode is not 0 (−Φ(s0) = 0, but truncation stops mid-plan).
    assert any(_value(r, "planshape/ep_shaped_return_mean") != _value(r, "planshape/ep_env_return_mean")
               for r in rows)


class _FlatInfo(gym.Wrapper):
    """ShapeReward's earlier info layout: its facts as top-level keys."""

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        info = dict(info)
        info.update(info.pop(INFO_KEY))
        return obs, reward, terminated, truncated, info


def test_flat_info_keys_give_the_same_numbers(tmp_path):
    _, nested = _learn(_outside_monitor(), tmp_path / "nested")
    flat_env = make_vec_env("planshape/FlagMaze-v0", n_envs=2, seed=0, env_kwargs={"max_episode_steps": STEPS},
                            wrapper_class=lambda env: _FlatInfo(_shape(env)))
    _, flat = _learn(flat_env, tmp_path / "flat")
    assert [[r[k] for k in KEYS] for r in flat] == [[r[k] for k in KEYS] for r in nested]


def test_shaping_facts_reads_both_layouts():
    facts = {"env_reward": 1.0, "shaping": 0.5, "plan_step": 3}
    assert shaping_facts({INFO_KEY: facts, "area": "roomA"}) is facts
    flat = {"env_reward": 1.0, "shaping": 0.5, "area": "roomA"}
    assert shaping_facts(flat) is flat
    assert shaping_facts({"area": "roomA"}) is None
    assert shaping_facts(None) is None


def test_gamma_mismatch_warns_once(tmp_path):
    callback = ShapingLogger()
    venv = _outside_monitor(gamma=0.9)
    with pytest.warns(UserWarning, match=r"gamma=0\.99 but ShapeReward shapes with gamma=0\.9\b") as record:
        model, _ = _learn(venv, tmp_path, callback=callback)
        model.learn(64, callback=callback, reset_num_timesteps=False)
    assert sum("ShapeReward shapes with gamma" in str(w.message) for w in record) == 1


def test_matching_gamma_does_not_warn(tmp_path):
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        _learn(_outside_monitor(gamma=0.95), tmp_path, gamma=0.95)
    assert not [w for w in record if "ShapeReward shapes with gamma" in str(w.message)]


def test_no_shaped_env_is_an_error(tmp_path):
    venv = make_vec_env("planshape/FlagMaze-v0", n_envs=2, seed=0, env_kwargs={"max_episode_steps": STEPS})
    with pytest.raises(ConfigurationError, match="found no ShapeReward in any of the 2 env"):
        _learn(venv, tmp_path)


def test_shaping_gammas_unwraps_vec_wrappers_and_asks_workers():
    local = VecNormalize(DummyVecEnv([lambda: _shaped_env(0.9), lambda: gym.make("planshape/FlagMaze-v0")]),
                         norm_obs=False)
    assert shaping_gammas(local) == [0.9, None]
    remote = SubprocVecEnv([lambda: _shaped_env(0.8), lambda: gym.make("planshape/FlagMaze-v0")],
                           start_method="fork")
    try:
        assert shaping_gammas(remote) == [0.8, None]
    finally:
        remote.close()


@pytest.mark.parametrize("bad", [0, -3, 2.5, True, "100"])
def test_stats_window_size_is_checked(bad):
    with pytest.raises(ConfigurationError, match=repr(bad).replace("(", r"\(")):
        ShapingLogger(stats_window_size=bad)


def test_missing_sb3_says_what_to_install():
    code = textwrap.dedent("""
        import sys
        sys.modules["stable_baselines3"] = None  # as if it were not installed
        try:
            import planshape.wrappers.sb3
        except ImportError as exc:
            from planshape.errors import MissingDependencyError
            print(type(exc).__name__, isinstance(exc, MissingDependencyError), exc)
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.startswith("MissingDependencyError True ")
    assert 'pip install "planshape[envs]"' in out
    assert issubclass(MissingDependencyError, ImportError)
