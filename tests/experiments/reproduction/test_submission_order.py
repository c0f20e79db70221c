"""The runner submits the longest jobs first; results and the summary do not depend on that order."""

from __future__ import annotations

import csv
from dataclasses import replace

import numpy as np

from planshape.experiments.executors import LocalExecutor
from planshape.experiments.reproduction.configs import select_configs
from planshape.experiments.reproduction.runner import expand, job_cost, run_configs, submission_order


def _configs():
    # A SARSA config, then a Dyna-Q one with fewer episodes whose planning makes it the longest.
    (fig3,) = select_configs(["fig3"], runs=2, episodes=40)
    (fig7,) = select_configs(["fig7"], runs=2, episodes=20)
    assert fig3.learner == "sarsa" and fig7.learner == "dyna_q" and fig7.planning_steps > 1
    return [replace(fig3, shapings=("none", "plan")), replace(fig7, shapings=("none", "plan"))]


def test_submission_order_is_longest_first_and_stable():
    jobs = expand(_configs())
    order = submission_order(jobs)
    costs = [job_cost(j) for j in order]
    assert costs == sorted(costs, reverse=True)
    assert order[0].learner.kind == "dyna_q" and order[-1].learner.kind == "sarsa"
    # equal costs keep their original order
    index = {id(j): i for i, j in enumerate(jobs)}
    for a, b in zip(order, order[1:], strict=False):
        if job_cost(a) == job_cost(b):
            assert index[id(a)] < index[id(b)]
    assert sorted(index[id(j)] for j in order) == list(range(len(jobs)))


class RecordingPool(LocalExecutor):
    """The real local process pool, noting the order of the jobs given to it."""

    def map_unordered(self, fn, items):
        items = list(items)
        self.submitted = [args[0] for args in items]
        return super().map_unordered(fn, items)


def test_pool_gets_the_longest_jobs_first_and_summary_keeps_its_order(tmp_path):
    configs = _configs()
    with RecordingPool(2) as pool:
        run_configs(configs, tmp_path / "pool", progress=False, executor=pool)
    sent = pool.submitted
    assert [j.fingerprint for j in sent] == [j.fingerprint for j in submission_order(expand(configs))]
    assert sent[0].learner.kind == "dyna_q" and sent[-1].learner.kind == "sarsa"
    # One worker runs the jobs in their own order: the same numbers and the same summary rows.
    run_configs(configs, tmp_path / "serial", jobs=1, progress=False)
    with open(tmp_path / "pool" / "summary.csv", newline="") as f:
        pool_rows = list(csv.DictReader(f))
    with open(tmp_path / "serial" / "summary.csv", newline="") as f:
        serial_rows = list(csv.DictReader(f))
    keys = [(r["config"], r["shaping"], r["run"]) for r in pool_rows]
    expected = [(j.config, j.meta["shaping"], str(j.run)) for j in expand(configs)]
    assert keys == expected
    assert keys == [(r["config"], r["shaping"], r["run"]) for r in serial_rows]
    for job in expand(configs):
        a = np.load(job.path(tmp_path / "pool"))
        b = np.load(job.path(tmp_path / "serial"))
        np.testing.assert_array_equal(a["env_return"], b["env_return"])
        np.testing.assert_array_equal(a["steps"], b["steps"])
