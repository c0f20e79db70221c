"""The one statistics module: final window, means, Student-t intervals, proportions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planshape.experiments.stats import (
    FINAL_WINDOW,
    final_mean,
    final_window,
    mean_ci,
    proportion,
    proportion_test,
    t_interval,
)


@pytest.mark.parametrize(
    "episodes,window", [(1, 1), (4, 1), (10, 2), (3000, 600), (5000, 1000), (100_000, FINAL_WINDOW)]
)
def test_final_window_is_a_fifth_capped_at_1000(episodes, window):
    assert final_window(episodes) == window


def test_final_mean_uses_the_last_window_per_run():
    runs = np.vstack([np.arange(10.0), np.arange(10.0) * 2])
    # 10 episodes: window 2, the last two episodes of each run.
    np.testing.assert_array_equal(final_mean(runs), [8.5, 17.0])
    assert final_mean(np.arange(10.0)) == 8.5
    assert final_mean(np.arange(10.0), window=5) == 7.0


def test_mean_ci_is_the_student_t_interval():
    x = [1.0, 2.0, 3.0, 4.0]
    m, h = mean_ci(x)
    # t(0.975, 3) = 3.182446305284263; s = sqrt(5/3)
    assert m == 2.5
    assert h == pytest.approx(3.182446305284263 * math.sqrt(5 / 3) / 2, rel=1e-12)
    assert mean_ci([7.0]) == (7.0, 0.0)
    assert mean_ci([3.0, 3.0, 3.0]) == (3.0, 0.0)


def test_t_interval_clips_to_bounds():
    lo, hi = t_interval([5.0, 6.0, 6.0])
    assert lo < 5.67 < hi and hi > 6
    lo_b, hi_b = t_interval([5.0, 6.0, 6.0], bounds=(0.0, 6.0))
    assert (lo_b, hi_b) == (lo, 6.0)


def test_proportions():
    assert proportion(3, 4) == 0.75 and proportion(0, 0) == 0.0
    assert proportion_test(5, 5, 5, 5) == 1.0
    # 10 of 10 against 0 of 10: Fisher's exact two-sided p = 2 / C(20, 10)
    assert proportion_test(10, 10, 0, 10) == pytest.approx(2 / math.comb(20, 10))
