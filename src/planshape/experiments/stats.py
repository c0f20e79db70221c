"""The statistics every experiment reports: the final window, means, intervals and proportions.

One definition each, used by the reproduction, ``compare``, the scaling study and the
studies to come, so that "final performance" means the same thing everywhere:

* **final window**: the last :data:`FINAL_WINDOW` (1,000) episodes of a run, or the last
  fifth of a shorter run (:func:`final_window`);
* **final performance** of a run: the mean of a per-episode quantity over its final window
  (:func:`final_mean`);
* **interval**: the two-sided Student-t confidence interval of a mean over runs
  (:func:`t_interval`, :func:`mean_ci`); degenerate (zero width) for a single run;
* **proportions**: how many runs reach a level, compared between two groups by Fisher's
  exact test (:func:`proportion_test`), since ten runs cannot tell 8/10 from 10/10 by eye.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

#: Final performance is the mean over the last this-many episodes of a run.
FINAL_WINDOW = 1000


def final_window(episodes: int) -> int:
    """The final-performance window of a run of ``episodes`` episodes.

    Returns:
        ``min(1000, max(1, episodes // 5))``: 1,000 episodes, or a fifth of a shorter run.
    """
    return min(FINAL_WINDOW, max(1, int(episodes) // 5))


def final_mean(values: np.ndarray, window: int | None = None) -> np.ndarray | float:
    """The mean of the last ``window`` entries along the last axis (episodes).

    Args:
        values: ``[episodes]`` for one run or ``[runs, episodes]``.
        window: the window; default :func:`final_window` of the number of episodes.

    Returns:
        A float for one run, an array of one value per run otherwise.
    """
    x = np.asarray(values)
    w = final_window(x.shape[-1]) if window is None else int(window)
    if x.ndim == 1:
        return float(x[-w:].mean())
    return x[..., -w:].mean(axis=-1)


def _t_halfwidth(x: np.ndarray, level: float) -> float:
    from scipy import stats

    return float(stats.t.ppf(0.5 + level / 2, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size))


def mean_ci(values: Sequence[float] | np.ndarray, level: float = 0.95) -> tuple[float, float]:
    """``(mean, half-width)`` of the Student-t interval of the mean; half-width 0 for one value."""
    x = np.asarray(values, dtype=np.float64).ravel()
    m = float(x.mean())
    if x.size < 2:
        return m, 0.0
    return m, _t_halfwidth(x, level)


def t_interval(
    values: Sequence[float] | np.ndarray,
    level: float = 0.95,
    bounds: tuple[float, float] | None = None,
) -> tuple[float, float]:
    """``(low, high)`` of the Student-t interval of the mean (``(m, m)`` for one value).

    Args:
        values: one value per run.
        level: the confidence level.
        bounds: clip the interval to these, e.g. ``(0, 6)`` for flags.
    """
    m, h = mean_ci(values, level)
    lo, hi = m - h, m + h
    if bounds is not None:
        lo, hi = max(lo, bounds[0]), min(hi, bounds[1])
    return lo, hi


def first_reach(values: Sequence[float] | np.ndarray, threshold: float, window: int) -> int | None:
    """The first episode (1-based) after which the mean of the last ``window`` values reaches ``threshold``.

    Means are counted only once ``window`` episodes exist; ``None`` when fewer ran or the
    mean never reaches the threshold.
    """
    x = np.asarray(values, dtype=np.float64)
    if x.size < window:
        return None
    c = np.concatenate([[0.0], np.cumsum(x)])
    hit = np.flatnonzero((c[window:] - c[:-window]) / window >= threshold)
    return None if hit.size == 0 else int(hit[0] + window)


def format_ci(values: Sequence[float], digits: int = 2) -> str:
    """``"m ± h"`` (mean and Student-t half-width), ``"m"`` for one value, ``"–"`` for none."""
    if len(values) == 0:
        return "–"
    m, h = mean_ci(values)
    return f"{m:.{digits}f} ± {h:.{digits}f}" if len(values) > 1 else f"{m:.{digits}f}"


def proportion(hits: int, n: int) -> float:
    """``hits / n`` (0 for ``n == 0``)."""
    return hits / n if n else 0.0


def proportion_test(hits_a: int, n_a: int, hits_b: int, n_b: int) -> float:
    """Two-sided p-value of Fisher's exact test that two proportions are equal.

    Args:
        hits_a: runs of group a that reached the level.
        n_a: runs of group a.
        hits_b: runs of group b that reached the level.
        n_b: runs of group b.
    """
    from scipy import stats

    table = [[hits_a, n_a - hits_a], [hits_b, n_b - hits_b]]
    return float(stats.fisher_exact(table, alternative="two-sided").pvalue)


__all__ = [
    "FINAL_WINDOW",
    "final_mean",
    "final_window",
    "first_reach",
    "format_ci",
    "mean_ci",
    "proportion",
    "proportion_test",
    "t_interval",
]
