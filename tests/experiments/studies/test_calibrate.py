"""The Dyna-Q calibration: the same rows on one process and on two, and its table."""

from planshape.experiments.studies.calibrate import calibrate, main


def _without_time(rows):
    return [{k: v for k, v in r.items() if k != "seconds_per_run"} for r in rows]


def test_same_rows_on_one_and_two_processes():
    one = calibrate([1, 5], runs=2, episodes=3000, jobs=1, seed=3)
    two = calibrate([1, 5], runs=2, episodes=3000, jobs=2, seed=3)
    assert _without_time(one) == _without_time(two)
    assert [r["n"] for r in one] == [1, 5]
    assert all(0 <= r["min_flags"] <= r["mean_flags"] <= r["max_flags"] <= 6 for r in one)
    assert _without_time(one) != _without_time(calibrate([1, 5], runs=2, episodes=3000, jobs=1, seed=4))


def test_main_prints_the_table_and_the_closest_n(capsys):
    assert main(["--ns", "1", "2", "--runs", "1", "--episodes", "200", "--jobs", "1"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("| n | mean flags |") and "closest to the paper's 5.4 flags: n = " in out
