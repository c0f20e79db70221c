"""planshape reproduce: files, restart, determinism, verdict rules and the report."""

from __future__ import annotations

import zlib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from planshape.cli.main import main
from planshape.experiments.reproduction import report as rep
from planshape.experiments.reproduction.configs import default_configs, run_seed, select_configs, stable_hash
from planshape.experiments.reproduction.report import AGREES, DISAGREES, PARTLY, Stat, verdicts

ARGS = ["reproduce", "--only", "fig3", "--runs", "2", "--episodes", "200", "--jobs", "1", "--no-progress"]


def run_files(out: Path) -> list[Path]:
    return sorted((out / "runs").rglob("run*.npz"))


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("repro") / "out"
    assert main([*ARGS, "--out", str(out)]) == 0
    return out


def test_writes_all_files(tiny, capsys):
    files = run_files(tiny)
    assert len(files) == 5 * 2
    for f in files:
        assert f.with_suffix(".json").exists()
        with np.load(f) as d:
            assert d["env_return"].dtype == np.float64 and d["env_return"].shape == (200,)
            assert d["flags"].dtype == np.int8 and d["steps"].dtype == np.int32
            assert "entries" in d.files  # fig3 records the Fig. 4 visits
    for name in ("config.json", "summary.csv", "report.md", "plots/fig3.png", "plots/fig6.png", "plots/fig4.png"):
        assert (tiny / name).exists(), name
    assert len((tiny / "summary.csv").read_text().splitlines()) == 1 + 10


def test_restart_skips_and_completes(tiny, tmp_path):
    files = run_files(tiny)
    mtimes = {f: f.stat().st_mtime_ns for f in files}
    victim = files[3]
    original = np.load(victim)["env_return"].copy()
    victim.unlink()
    (victim.parent / ".run9.npz.junk.tmp").write_bytes(b"stale partial write")
    assert main([*ARGS, "--out", str(tiny)]) == 0
    for f in files:
        assert f.exists()
        if f != victim:
            assert f.stat().st_mtime_ns == mtimes[f], f"{f} was rerun"
    # The re-run is the same run: same seed, bit-identical arrays.
    np.testing.assert_array_equal(np.load(victim)["env_return"], original)


def test_same_seed_bit_identical(tiny, tmp_path):
    other = tmp_path / "again"
    assert main([*ARGS, "--jobs", "2", "--out", str(other)]) == 0
    for f in run_files(tiny):
        g = other / f.relative_to(tiny)
        with np.load(f) as a, np.load(g) as b:
            for k in a.files:
                np.testing.assert_array_equal(a[k], b[k])


def test_report_lists_all_claims(tiny):
    text = (tiny / "report.md").read_text()
    for i in range(1, 13):
        assert f"### {i}. " in text
    assert "not run" in text  # claims needing experiments outside fig3
    assert "**A reduced run**" in text  # 2 runs x 200 episodes is not the paper's protocol


def test_seeds_are_stable():
    c = default_configs()["fig3"]
    assert stable_hash("a", "b") == zlib.crc32(b"a\x1fb")
    assert run_seed(1, c, "plan", 0) != run_seed(1, c, "plan", 1) != run_seed(1, c, "mdp", 1)
    assert [x.name for x in select_configs(["fig4", "fig3", "plan-too-long"])] == [
        "fig3",
        "plan-too-long-sarsa",
        "plan-too-long-dyna",
    ]


def st(ret, flags, steps=80.0, n=10, auc=None, early=None) -> Stat:
    auc = float(ret if auc is None else auc)
    return Stat(
        np.full(n, ret, float), np.full(n, flags, float), np.full(n, steps, float), auc,
        early=auc if early is None else float(early),
    )


def paper_like() -> dict:
    """Synthetic numbers that behave as the paper says."""
    d = {
        ("fig3", "none"): st(100, 1),
        ("fig3", "plan"): Stat(
            np.array([600.0] * 6 + [100.0] * 4),
            np.array([6.0] * 6 + [1.0] * 4),
            np.full(10, 90.0),
            300.0,
            [{"abstract": 106, "states": 3141}],
        ),
        ("fig3", "mdp"): Stat(
            np.full(10, 100.0), np.full(10, 1.0), np.full(10, 12.0), 100.0, [{"abstract": 202, "states": 6876}]
        ),
        ("fig3", "flags"): st(200, 2),
        ("fig3", "composed"): Stat(
            np.array([600.0] * 3 + [100.0] * 7), np.array([6.0] * 3 + [1.0] * 7), np.full(10, 90.0), 250.0
        ),
        ("fig7", "none"): Stat(
            np.array([600.0] * 8 + [300, 200]), np.array([6.0] * 8 + [5, 4]), np.full(10, 85.0), 400.0, early=400.0
        ),
        ("fig7", "plan"): st(600, 6, auc=580),
        ("fig7", "mdp"): st(590, 5.9, auc=570),
        ("fig7", "flags"): st(550, 5.5, auc=450),
        ("fig7", "composed"): st(600, 6, auc=585),
        ("plan-too-long-sarsa", "plan"): st(300, 3, steps=70),
        ("plan-too-long-dyna", "plan"): st(600, 6, steps=70),
        ("impossible-transition-sarsa", "plan"): st(100, 1),
        ("impossible-transition-dyna", "plan"): st(590, 5.9),
        ("impossible-transition-dyna", "none"): st(500, 5),
        ("impossible-transition-dyna", "flags"): st(400, 4),
        ("missing-goal-sarsa", "plan"): st(500, 5),
        ("missing-goal-dyna", "plan"): st(580, 5.8),
        ("missing-goal-dyna", "none"): st(500, 5),
        ("wrong-sequence-dyna", "composed"): st(600, 6, steps=75),
        ("wrong-sequence-dyna", "plan"): st(600, 6, steps=79),
        ("wrong-sequence-sarsa", "plan"): st(600, 6, steps=85),
        ("mdp-path-sarsa", "mdp-path"): st(290, 3),
    }
    d[("fig3", "plan")].returns[:] = 300.0  # mean return over runs, used by claims 3, 7, 12
    return d


def test_verdicts_paper_like():
    vs = verdicts(paper_like())
    assert len(vs) == 26  # the paper's 12 claims and 14 rows beyond it
    got = {v.number: v.verdict for v in vs}
    expected = {**{i: AGREES for i in range(1, 13)}, **{i: "not run" for i in range(13, 27)}}
    assert got == expected, {v.number: (v.verdict, v.explanation) for v in vs}


def test_cost_aware_row():
    d = paper_like()
    d[("wrong-sequence-cost-aware-sarsa", "cost-aware")] = st(600, 6, steps=76)
    d[("wrong-sequence-cost-aware-dyna", "cost-aware")] = st(600, 6, steps=75)
    d[("cost-aware-sarsa", "cost-aware")] = st(300, 3)
    d[("cost-aware-dyna", "cost-aware")] = st(600, 6)
    d[("fig7", "plan")] = st(600, 6)
    v = verdicts(d)[12]
    assert v.number == 13 and v.verdict == AGREES, v
    d[("wrong-sequence-cost-aware-sarsa", "cost-aware")] = st(600, 6, steps=90)  # longer than the given plan
    assert verdicts(d)[12].verdict == "partly"


def test_zero_terminal_row_reuses_claims_1_to_3_and_borrows_none():
    d = paper_like()
    for s in ("plan", "mdp", "flags", "composed"):  # the variant runs no none: fig3's is borrowed
        d[("fig3-zero-terminal", s)] = d[("fig3", s)]
    v = verdicts(d)[13]
    assert v.number == 14 and v.verdict == AGREES, v
    d[("fig3-zero-terminal", "mdp")] = st(700, 6)  # mdp best: claims 2 and 3 fail
    assert verdicts(d)[13].verdict == "partly"


def test_verdicts_disagree_and_partly():
    d = paper_like()
    d[("fig3", "none")] = st(300, 3)  # no run at ~1 flag
    d[("fig3", "mdp")].returns[:] = 700.0  # mdp beats plan and flags
    d[("fig7", "none")] = st(300, 3)  # far from 5.4 (gap 2.4)
    d[("fig7", "none")].flags[:] = 4.8  # gap 0.6, 5.4 outside the (zero-width) interval -> partly
    d[("missing-goal-dyna", "plan")] = st(500, 5)  # nobody beats the plan
    d[("wrong-sequence-sarsa", "plan")] = st(600, 6, steps=74)  # another config beats the plan too
    got = {v.number: v for v in verdicts(d)}
    assert got[1].verdict == DISAGREES and got[1].explanation
    assert got[3].verdict == DISAGREES and "mdp" in got[3].explanation
    assert got[5].verdict == PARTLY
    assert got[9].verdict == DISAGREES
    assert got[10].verdict == PARTLY and "wrong-sequence-sarsa/plan" in got[10].explanation
    assert {v.verdict for v in verdicts({})} == {rep.NOT_RUN}


def test_every_config_has_a_home():
    names = set(default_configs())
    assert {"fig3", "fig7", "plan-too-long-sarsa", "mdp-path-sarsa", "wrong-sequence-dyna"} <= names


def test_mdp_return_row_swaps_the_mdp_shaping():
    d = paper_like()
    d[("fig3-mdp-return", "mdp-return")] = d[("fig3", "mdp")]
    v = verdicts(d)[15]
    assert v.number == 16 and v.verdict == AGREES, v


# --- issue 10: levels, the step cap, fingerprints, notices ----------------------------------


def test_level_is_computed_from_mdp_vi():
    from planshape.experiments.reproduction.runner import resolve_level, shaping_for, start_abstract_id

    cfgs = default_configs()
    level = resolve_level(cfgs["level-control"], "mdp-level")
    assert level == pytest.approx(100 * 0.99**16)  # R * gamma_vi ** d(z0), d(z0) = 16 plan steps
    assert resolve_level(cfgs["fig3-q-init-minus-level"], "-mdp-level") == -level
    z0 = start_abstract_id("correct")
    control, _ = shaping_for(cfgs["level-control"], "plan")
    assert control.static_phi[z0] == pytest.approx(level)  # plan + level: the offset is the whole static part
    relative, info = shaping_for(cfgs["level-relative"], "mdp-relative")
    assert relative.static_phi[z0] == pytest.approx(0.0) and "relative" in info["repr"]
    literal, _ = shaping_for(cfgs["fig3"], "mdp")
    np.testing.assert_allclose(literal.static_phi - relative.static_phi, level)


def test_fingerprint_covers_offset_q_init_and_tie_break():
    from planshape.experiments.reproduction.runner import expand

    base = replace(default_configs()["fig3"], runs=1, shapings=("plan",))
    variants = [base, replace(base, offset=16.0), replace(base, q_init=1.0), replace(base, tie_break="first"),
                replace(base, q_init="mdp-level")]
    fps = [expand([c])[0].fingerprint for c in variants]
    assert len(set(fps)) == len(fps)
    job = expand([variants[-1]])[0]
    assert job.learner.q_init == pytest.approx(100 * 0.99**16) and job.meta["q_init"] == job.learner.q_init


def test_capped_episodes_are_saved_and_counted(tmp_path):
    import csv

    from planshape.experiments.reproduction.runner import run_configs

    # A 30-step cap that the untrained learner hits: the summary counts the truncated episodes.
    cfg = replace(default_configs()["fig3"], runs=1, episodes=40, shapings=("none",), max_episode_steps=30,
                  record_episodes=0)
    run_configs([cfg], tmp_path, jobs=1, progress=False)
    with np.load(tmp_path / "runs" / "fig3" / "none" / "run0.npz") as a:
        truncated, steps = a["truncated"], a["steps"]
    assert truncated.dtype == np.bool_ and truncated.sum() > 0
    assert np.all(steps[truncated] == 30)
    (row,) = list(csv.DictReader(open(tmp_path / "summary.csv")))
    assert int(row["capped"]) == int(truncated.sum())
    rep.write_report(tmp_path, [cfg])
    assert "| none | 1 |" in (tmp_path / "report.md").read_text()
    assert f"{int(truncated.sum())} episodes capped" in (tmp_path / "report.md").read_text()


def test_report_says_when_fewer_runs_are_loaded(tiny, tmp_path):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(tiny, out)
    cfg = select_configs(["fig3"], runs=3, episodes=200)  # configured 3, 2 on disk
    rep.write_report(out, cfg)
    head = (out / "report.md").read_text().split("## Claims")[0]
    assert "**Fewer runs than configured**" in head and "fig3 2 of 3" in head
    rep.write_report(out, select_configs(["fig3"], runs=2, episodes=200))
    assert "Fewer runs" not in (out / "report.md").read_text()


def test_flag_intervals_are_clipped():
    s = Stat(np.array([600.0, 100.0]), np.array([6.0, 1.0]), np.array([80.0, 12.0]))
    text = rep._fmt(s, "flags")
    lo, hi = (float(x) for x in text.split("[")[1].rstrip("]").split(", "))
    assert lo == 0.0 and hi == 6.0  # the raw t interval of two runs is far wider


def test_cost_aware_headline_is_in_low_level_steps():
    from planshape.envs.flag_costs import cost_aware_plan
    from planshape.experiments.reproduction.runner import shaping_for

    tables, info = shaping_for(default_configs()["cost-aware-sarsa"], "cost-aware")
    cap = cost_aware_plan("correct")
    # omega = 1: the table holds the low-level cost at each plan state (71 steps at the last one).
    assert tables.plan_weight == 1.0 and tables.plan_step.max() == int(cap.step_values[-1]) > 16


def test_level_plot(tmp_path):
    from planshape.experiments.reproduction.plots import make_plots
    from planshape.experiments.reproduction.runner import run_configs

    cfgs = select_configs(["level-control", "level-c0", "level-c600"], runs=2, episodes=60)
    run_configs(cfgs, tmp_path, jobs=1, progress=False)
    written = make_plots(tmp_path, cfgs)
    assert tmp_path / "plots" / "level.png" in written
    assert not any(p.name.startswith("level-c") for p in written)  # no curve plot per constant
