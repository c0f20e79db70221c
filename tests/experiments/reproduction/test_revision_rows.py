"""The knowledge-revision rows (23-26) of the reproduction: expected facts from the data, rules, real runs."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from planshape.cli.main import main
from planshape.experiments.reproduction.configs import default_configs, select_configs
from planshape.experiments.reproduction.report import (
    AGREES,
    DISAGREES,
    PARTLY,
    Stat,
    expected_revision,
    verdicts,
)
from planshape.experiments.reproduction.runner import expand, job_fingerprint

BOTH = ("next-to(roomb,roome)", "next-to(roome,roomb)")


def _event(episode, added=(), removed=(), goals=(), applied=True):
    return {"episode": episode, "added": list(added), "removed": list(removed), "goals_added": list(goals),
            "evidence": {}, "plan_length": 14, "applied": applied}


def _stat(runs, ret=600.0, flags=6.0, uses=None, n=10):
    """A Stat of ``n`` runs, each with the revision events ``runs`` (one list per run, or one for all)."""
    events = runs if len(runs) == n and all(isinstance(r, list) for r in runs) else [runs] * n
    revisions = [{"events": e, "use": {"final_window": 1000, "facts": dict(uses or {})}} for e in events]
    return Stat(np.full(n, ret), np.full(n, flags), np.full(n, 80.0), ret, revisions=revisions, early=ret)


def _row(d, number):
    return {v.number: v for v in verdicts(d)}[number]


def test_the_expected_revisions_come_from_the_maps_and_the_pddl():
    assert expected_revision("impossible-transition") == (frozenset(), frozenset(BOTH), frozenset())
    assert expected_revision("plan-too-long") == (frozenset(BOTH), frozenset(), frozenset())
    assert expected_revision("missing-goal") == (frozenset(), frozenset(), frozenset({"taken(flagb)"}))
    assert expected_revision("wrong-sequence") == (frozenset(), frozenset(), frozenset())
    assert expected_revision("correct") == (frozenset(), frozenset(), frozenset())


def test_impossible_transition_row():
    right = [_event(5, removed=BOTH[:1]), _event(30, removed=BOTH[1:])]
    d = {("revise-impossible-transition-sarsa", "revised"): _stat(right, ret=590),
         ("revise-impossible-transition-dyna", "revised"): _stat(right),
         ("fig3", "plan"): _stat([], ret=600)}
    v = _row(d, 23)
    assert v.verdict == AGREES, v
    assert "in effect from episode 30 (median" in v.measured
    d[("revise-impossible-transition-sarsa", "revised")] = _stat(right, ret=560)  # more than 5 % below
    assert _row(d, 23).verdict == PARTLY
    # One run removed only one door, and a door removed then restored is no net change.
    runs = [right] * 9 + [[_event(5, removed=BOTH[:1]), _event(9, added=BOTH[:1])]]
    d[("revise-impossible-transition-dyna", "revised")] = _stat(runs)
    v = _row(d, 23)
    assert "exactly that in 9/10 runs" in v.measured


def test_plan_too_long_row_needs_the_route_to_use_the_door():
    add = [_event(2, added=BOTH)]
    d = {(f"revise-plan-too-long-{lr}", "revised"): _stat(add, uses={BOTH[0]: 1000, BOTH[1]: 1000})
         for lr in ("sarsa", "dyna")}
    assert _row(d, 24).verdict == AGREES
    d[("revise-plan-too-long-dyna", "revised")] = _stat(add, uses={BOTH[0]: 10})  # the door stays unused
    v = _row(d, 24)
    assert v.verdict == PARTLY and "in 0/10 runs" in v.measured


def test_missing_goal_row():
    d = {("revise-missing-goal-sarsa", "revised"): _stat([_event(4, goals=["taken(flagb)"])])}
    assert _row(d, 25).verdict == AGREES
    d[("revise-missing-goal-sarsa", "revised")] = _stat([])  # never added
    assert _row(d, 25).verdict == DISAGREES
    wrong = [_event(4, goals=["taken(flagb)"]), _event(9, removed=["next-to(halla,rooma)"])]  # a door too
    d[("revise-missing-goal-sarsa", "revised")] = _stat(wrong)
    v = _row(d, 25)
    assert v.verdict == DISAGREES and "other facts changed: next-to(halla,rooma)" in v.measured


def test_wrong_sequence_row_wants_no_revision():
    d = {(f"revise-wrong-sequence-{lr}", "revised"): _stat([]) for lr in ("sarsa", "dyna")}
    assert _row(d, 26).verdict == AGREES
    runs = [[]] * 9 + [[_event(1, removed=["next-to(hall,roomc)"], applied=False)]]
    d[("revise-wrong-sequence-dyna", "revised")] = _stat(runs)
    v = _row(d, 26)
    assert v.verdict == PARTLY and "tried, no plan: -next-to(hall,roomc)" in v.measured


def test_revision_settings_are_in_the_fingerprint():
    c = default_configs()["revise-impossible-transition-sarsa"]
    assert c.shapings == ("revised",) and c.revision().attempts == 2000 and not c.revision().goals
    assert default_configs()["revise-missing-goal-dyna"].revision().goals
    (a,) = expand([replace(c, runs=1)])
    (b,) = expand([replace(c, runs=1, revision_attempts=200)])
    assert a.fingerprint != b.fingerprint and b.revision.revision_attempts == 200
    assert a.fingerprint == job_fingerprint(c, "revised", a.seed, a.shaping, a.meta["shaping_info"], a.learner)


@pytest.mark.parametrize("bad", [dict(revision_attempts=0), dict(revision_chunk=0), dict(offset=5.0),
                                 dict(record_episodes=10)])
def test_bad_revision_settings_are_refused(bad):
    from planshape.errors import ConfigurationError

    with pytest.raises(ConfigurationError, match="revise-plan-too-long-sarsa"):
        replace(default_configs()["revise-plan-too-long-sarsa"], **bad)


def test_a_revised_run_writes_its_revisions_and_the_report_row(tmp_path):
    out = tmp_path / "out"
    args = ["reproduce", "--only", "revise-plan-too-long-sarsa", "--runs", "2", "--episodes", "300", "--jobs", "1",
            "--no-progress", "--out", str(out)]
    assert main(args) == 0
    with np.load(out / "runs" / "revise-plan-too-long-sarsa" / "revised" / "run0.npz") as a:
        events = [json.loads(str(e)) for e in a["revision_events"]]
        use = json.loads(str(a["revision_use"]))
        assert list(a["revision_episode"]) == [e["episode"] for e in events] and a["revision_applied"].all()
        assert set().union(*(e["added"] for e in events)) == set(BOTH)  # the door the knowledge lacks
        assert use["final_window"] == 60 and set(use["facts"]) == set(BOTH)
    text = (out / "report.md").read_text()
    assert "### 24. Knowledge revision, plan too long" in text and "exactly that in 2/2 runs" in text
    assert (out / "plots" / "revision-plan-too-long.png").exists()
    assert [c.name for c in select_configs(["revision"])] == [
        f"revise-{p}-{lr}" for p in ("impossible-transition", "plan-too-long", "missing-goal", "wrong-sequence")
        for lr in ("sarsa", "dyna")]
