"""Issue 10's claim rules on synthetic numbers (Data built directly), and its configs.

Each test sets up the numbers a rule must judge, including the cases the old rules got wrong:
ties at the 600 ceiling, 8/10 against 10/10 six-flag runs, learning speed over the plateau,
the variants counted by claim 11.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from experiments.reproduction.test_reproduce import paper_like, st
from planshape.errors import ConfigurationError
from planshape.experiments.reproduction import report as rep
from planshape.experiments.reproduction.configs import (
    ALIASES,
    LEVEL_CONFIGS,
    PAPER_EXPERIMENTS,
    QUICK,
    SHAPING_POTENTIALS,
    ExperimentConfig,
    default_configs,
    select_configs,
)
from planshape.experiments.reproduction.report import AGREES, DISAGREES, NOT_RUN, PARTLY, Stat, verdicts


def by_number(d) -> dict[int, rep.Verdict]:
    return {v.number: v for v in verdicts(d)}


def runs(returns, flags, early=None, steps=80.0) -> Stat:
    r, f = np.asarray(returns, float), np.asarray(flags, float)
    return Stat(r, f, np.full(r.size, steps), float(r.mean()), early=float(r.mean() if early is None else early))


# --- claim 2: "(though not in all runs)" ----------------------------------------------------


def test_claim2_checks_not_in_all_runs():
    d = paper_like()
    assert by_number(d)[2].verdict == AGREES  # plan 6/10, composed 3/10: not in all runs
    d[("fig3", "plan")] = st(600, 6)
    d[("fig3", "composed")] = st(600, 6)
    v = by_number(d)[2]
    assert v.verdict == PARTLY and "not in all" in v.explanation, v


# --- claims 3 and 8: ties at the 600 ceiling ----------------------------------------------


def test_claim3_tie_at_600_is_decided_by_learning_speed():
    d = paper_like()
    d[("fig3", "plan")] = runs([600.0, 598.0, 599.0], [6, 6, 6], early=300.0)
    d[("fig3", "flags")] = runs([599.0, 600.0, 598.5], [6, 6, 6], early=250.0)
    # mdp's mean is the highest, but the three tie at the optimum: mdp learns more slowly.
    d[("fig3", "mdp")] = runs([600.0, 599.5, 600.0], [6, 6, 6], early=100.0)
    v = by_number(d)[3]
    assert v.verdict == AGREES and "tie at 600" in v.measured, v
    # The old rule (mean final return) would say mdp is not worse than either.
    assert d[("fig3", "mdp")].ret > d[("fig3", "plan")].ret
    d[("fig3", "mdp")] = runs([600.0, 599.5, 600.0], [6, 6, 6], early=400.0)  # faster: not worse
    assert by_number(d)[3].verdict == DISAGREES


def test_tie_needs_overlapping_intervals_near_the_optimum():
    a = runs([600.0, 599.0, 598.0], [6, 6, 6])
    assert rep.tie_at_optimum(a, runs([599.0, 600.0, 598.5], [6, 6, 6]))
    assert not rep.tie_at_optimum(a, runs([560.0, 561.0, 559.0], [6, 6, 6]))  # below 570
    assert not rep.tie_at_optimum(a, runs([580.0, 581.0, 580.5], [6, 6, 6]))  # intervals apart
    worse, how = rep.worse(runs([580.0, 581.0, 580.5], [6, 6, 6]), a)
    assert worse and "final return" in how


def test_claim8_tie_at_600_uses_learning_speed():
    d = paper_like()
    d[("impossible-transition-dyna", "plan")] = runs([600.0, 599.0, 598.0], [6, 6, 6], early=500.0)
    d[("impossible-transition-dyna", "none")] = runs([599.0, 600.0, 599.5], [6, 6, 6], early=200.0)
    d[("impossible-transition-dyna", "flags")] = runs([600.0, 600.0, 599.0], [6, 6, 6], early=300.0)
    assert by_number(d)[8].verdict == AGREES
    d[("impossible-transition-dyna", "none")] = runs([599.0, 600.0, 599.5], [6, 6, 6], early=550.0)
    v = by_number(d)[8]
    assert v.verdict == PARTLY and "none" in v.explanation, v


# --- claims 4 and 5 -----------------------------------------------------------------------


def test_claim4_shows_the_range_over_runs():
    d = paper_like()
    d[("fig3", "mdp")].visits = [{"abstract": 190, "states": 6000}, {"abstract": 214, "states": 7000}]
    d[("fig3", "plan")].visits = [{"abstract": 100, "states": 3000}, {"abstract": 112, "states": 3300}]
    v = by_number(d)[4]
    assert v.verdict == AGREES and "mdp 190-214, plan 100-112" in v.measured, v


def test_claim5_agrees_when_5_4_is_in_the_interval():
    d = paper_like()
    d[("fig7", "none")] = runs([600.0] * 5 + [300.0] * 5, [6.0] * 5 + [3.0] * 5)  # mean 4.5, wide interval
    v = by_number(d)[5]
    assert v.verdict == AGREES and "calibrated" in v.rule, v  # |4.5 - 5.4| = 0.9, but 5.4 is inside
    d[("fig7", "none")] = runs([500.0] * 10, [5.0] * 10)  # zero width, 5.4 outside, gap 0.4
    assert by_number(d)[5].verdict == PARTLY


# --- claim 6: proportions and the early window --------------------------------------------


def test_claim6a_is_a_proportion_test():
    d = paper_like()
    d[("fig7", "plan")] = runs([600.0] * 8 + [300.0] * 2, [6.0] * 8 + [3.0] * 2, early=580)
    v = by_number(d)[6]
    assert v.verdict == AGREES and "Fisher p = 0.474" in v.measured, v  # 8/10 vs 10/10: not rejected
    d[("fig7", "plan")] = runs([600.0] * 3 + [300.0] * 7, [6.0] * 3 + [3.0] * 7, early=580)
    v = by_number(d)[6]
    assert v.verdict == PARTLY and "p < 0.05" in v.explanation, v


def test_claim6b_uses_the_early_window_not_the_whole_run():
    d = paper_like()
    # flags learns slowly but has the larger whole-run area (plateau): the early window decides.
    d[("fig7", "flags")] = st(600, 6, auc=590, early=100)
    assert by_number(d)[6].verdict == AGREES
    d[("fig7", "flags")] = st(600, 6, auc=100, early=590)
    assert by_number(d)[6].verdict == PARTLY


def test_early_window_is_the_first_tenth():
    assert rep.early_window(100_000) == 10_000 and rep.early_window(5) == 1


# --- claims 7 and 11 ----------------------------------------------------------------------


def test_claim7_judges_harm_and_reports_the_shortcut():
    d = paper_like()
    d[("plan-too-long-sarsa", "plan")] = st(300, 3, steps=90)  # longer route than fig3's plan (90 vs 90)
    v = by_number(d)[7]
    assert v.verdict == AGREES and "does not use the shortcut" in v.measured, v
    d[("plan-too-long-sarsa", "plan")] = st(200, 2, steps=60)  # harmed: 100 below the correct world
    assert by_number(d)[7].verdict == PARTLY


def test_claim11_counts_only_the_papers_experiments_and_credits_ties():
    d = paper_like()
    for name in PAPER_EXPERIMENTS:
        d[(name, "none")] = st(100, 1)
        d[(name, "plan")] = st(600, 6)
    d[("fig3", "mdp")] = runs([600.0, 600.0, 599.0], [6, 6, 6])
    d[("fig3", "plan")] = runs([598.0, 599.0, 600.0], [6, 6, 6])  # ties with mdp at the optimum
    # A variant where flags wins outright must not count.
    d[("fig3-scaled", "plan")] = st(100, 1)
    d[("fig3-scaled", "none")] = st(100, 1)
    d[("fig3-scaled", "flags")] = st(600, 6)
    v = by_number(d)[11]
    assert v.verdict == AGREES, v
    assert "fig3-scaled" not in v.measured and "fig3: plan (" in v.measured and "ties with mdp" in v.measured
    assert v.measured.count("; ") == len(PAPER_EXPERIMENTS) - 1
    assert "wrong-sequence-dyna: composed (600.0)" in v.measured  # best and plan-based: shown as it is


# --- the level effect (row 19) --------------------------------------------------------------


def level_data(control_flags: float, relative_flags: float, mdp_flags: float = 1.0):
    d = paper_like()
    d[("fig3", "plan")] = st(590, 5.9)
    d[("fig3", "mdp")] = st(100, mdp_flags)
    d[("level-control", "plan")] = st(100 * control_flags, control_flags)
    d[("level-relative", "mdp-relative")] = st(100 * relative_flags, relative_flags)
    return d


def test_level_effect_rule():
    v = by_number(level_data(1.0, 6.0))[19]
    assert v.verdict == AGREES and "midpoint 3.45" in v.measured, v
    assert by_number(level_data(5.0, 6.0))[19].verdict == PARTLY  # plan + level does not fail
    assert by_number(level_data(5.0, 1.5))[19].verdict == DISAGREES
    v = by_number(level_data(1.0, 6.0, mdp_flags=5.5))[19]  # mdp-vi does not fail: nothing to explain
    assert v.verdict == DISAGREES and "does not fail" in v.explanation
    assert by_number(paper_like())[19].verdict == NOT_RUN


def test_level_row_reports_the_sweep():
    d = level_data(1.0, 6.0)
    d[("level-c0", "plan")] = st(590, 5.9, n=5)
    d[("level-c600", "plan")] = st(100, 1.0, n=5)
    d[("level-c0", "mdp-shifted")] = st(590, 5.9, n=5)
    assert "sweep plan: c=0 5.90, c=600 1.00" in by_number(d)[19].measured


# --- the map row (22) and the tie-break row (21) --------------------------------------------


def test_map_row_rechecks_claims_1_to_4_per_map():
    d = paper_like()
    for alt in ("alt1", "alt2"):
        for s in ("none", "plan", "mdp", "flags", "composed"):
            d[(f"fig3-{alt}", s)] = d[("fig3", s)]
    v = by_number(d)[22]
    assert v.verdict == AGREES and "alt1:" in v.measured and "claim-4 ratio 1.91" in v.measured, v
    d[("fig3-alt2", "mdp")] = st(600, 6)
    assert by_number(d)[22].verdict == PARTLY


def test_tie_first_row_runs_without_none():
    d = paper_like()
    for s in ("plan", "mdp", "flags", "composed"):
        d[("fig3-tie-first", s)] = d[("fig3", s)]
    v = by_number(d)[21]
    assert v.verdict == AGREES, v


# --- configs ---------------------------------------------------------------------------------


def test_headline_is_paper_faithful():
    cfgs = default_configs()
    assert SHAPING_POTENTIALS["mdp"] == "mdp-vi" and SHAPING_POTENTIALS["mdp-shifted"] == "mdp"
    for name in (*PAPER_EXPERIMENTS, "mdp-path-sarsa", "mdp-path-dyna"):
        c = cfgs[name]
        assert c.scale == 1.0 and c.zero_terminal is False and c.offset == 0.0 and c.q_init == 0.0, name
    assert cfgs["fig3-scaled"].scale == "auto" and cfgs["fig3-zero-terminal"].zero_terminal is True
    assert cfgs["fig7-scaled"].learner == "dyna_q" and cfgs["fig7-scaled"].scale == "auto"


@pytest.mark.parametrize(
    ("field", "value"),
    [("offset", float("nan")), ("offset", "level"), ("q_init", True), ("q_init", "mdp"), ("tie_break", "last")],
)
def test_new_fields_are_validated(field, value):
    with pytest.raises(ConfigurationError, match=repr(value) if isinstance(value, str) else field):
        ExperimentConfig("x", "x", "correct", "sarsa", **{field: value})


def test_offset_is_refused_for_cost_aware():
    with pytest.raises(ConfigurationError, match="cost-aware"):
        ExperimentConfig("x", "x", "correct", "sarsa", shapings=("cost-aware",), offset=5.0)


def test_aliases_and_quick_cover_every_family():
    names = set(default_configs())
    for alias in ("paper", "variants", "level", "sensitivity", "maps", "quick"):
        assert set(ALIASES[alias]) <= names, alias
    assert len([c for c in select_configs(["paper"]) for _ in range(c.runs * len(c.shapings))]) == 520
    quick = set(QUICK)
    for family in ("paper", "variants", "sensitivity", "maps", "cost-aware"):
        assert set(ALIASES[family]) <= quick, family
    level = [n for n in LEVEL_CONFIGS if n in quick]
    assert {"level-control", "level-relative", "level-c0", "level-c84", "level-c600"} == set(level)


def test_to_json_holds_the_new_fields():
    c = replace(default_configs()["level-control"], q_init=2.5, tie_break="first")
    d = c.to_json()
    assert d["offset"] == "mdp-level" and d["q_init"] == 2.5 and d["tie_break"] == "first"


# --- rows that re-check claims --------------------------------------------------------------


def test_a_recheck_row_whose_claim_partly_holds_is_partly_not_disagrees():
    # Row 17 re-checks claim 6 alone: when claim 6 partly holds, the row said "disagrees" before.
    d = paper_like()
    for s in ("plan", "mdp", "flags", "composed"):
        d[("fig7-scaled", s)] = d[("fig7", s)]
    assert by_number(d)[6].verdict == AGREES and by_number(d)[17].verdict == AGREES
    slow = replace(d[("fig7", "plan")], early=0.0)  # plan learns slower than none: claim 6 (b) fails
    d[("fig7-scaled", "plan")] = slow
    d[("fig7", "plan")] = slow
    assert by_number(d)[6].verdict == PARTLY
    assert by_number(d)[17].verdict == PARTLY


@pytest.mark.parametrize(
    ("parts", "expected"),
    [
        ([AGREES, AGREES], AGREES),
        ([AGREES, PARTLY], PARTLY),
        ([PARTLY], PARTLY),
        ([DISAGREES, PARTLY], PARTLY),
        ([DISAGREES, DISAGREES], DISAGREES),
    ],
)
def test_combined_verdict(parts, expected):
    assert rep._combine(parts) == expected
