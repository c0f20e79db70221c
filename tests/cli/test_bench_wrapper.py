"""``planshape bench wrapper``: the three variants in one run, on a real shaped env (no timing asserted)."""

import warnings

import pytest

from planshape import ConfigurationError
from planshape.cli.main import main
from planshape.experiments.studies.bench import WRAPPER_BENCH_ENVS, _shaped, wrapper_overhead


@pytest.mark.parametrize("env_id", list(WRAPPER_BENCH_ENVS))
def test_the_benchmarked_wrapper_really_shapes(env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # Taxi's random starts need not match the tiny task's :init
        env = _shaped(env_id, 0.99)
    assert env.task.is_goal(env.plan.states[-1]) and env.plan.length >= 2  # solved and replayed to the goal
    _, info = env.reset(seed=0)
    assert env.start_matched is True and info["planshape"]["plan_step"] == 0  # seed 0 starts at the plan's z0


def test_bench_wrapper_prints_the_three_variants(capsys):
    assert main(["bench", "wrapper", "--steps", "400", "--block", "100"]) == 0
    out = capsys.readouterr().out
    assert "Taxi-v4: 400 steps per variant" in out and "over 4 blocks of 100 steps" in out
    rows = {line.split()[0]: line.split() for line in out.splitlines()[2:]}
    assert set(rows) == {"raw", "TransformReward", "ShapeReward"}
    assert all(float(v) > 0 for v in rows["ShapeReward"][1:2])  # µs/step is a positive number
    assert rows["raw"][-1] == "1.00"


def test_wrapper_overhead_fields_and_arguments():
    t = wrapper_overhead("FrozenLake-v1", 200, block=100)
    assert t.env_id == "FrozenLake-v1" and t.steps == 200 and t.block == 100
    assert t.ratio == pytest.approx(t.shape_us / t.raw_us)
    with pytest.raises(ConfigurationError, match=r"'Taxi-v3' \(did you mean 'Taxi-v4'\?\)"):
        wrapper_overhead("Taxi-v3")
    with pytest.raises(ConfigurationError, match="positive multiple of block=100, got 150"):
        wrapper_overhead("Taxi-v4", 150, block=100)


def test_bench_wrapper_reports_an_unknown_env(capsys):
    assert main(["bench", "wrapper", "--env", "CartPole-v1", "--steps", "100", "--block", "100"]) == 1
    assert "no wrapper benchmark for env 'CartPole-v1'" in capsys.readouterr().err
