"""planshape reproduce: files, restart, determinism, verdict rules and the report."""

from __future__ import annotations

import zlib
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


def st(ret, flags, steps=80.0, n=10, auc=None) -> Stat:
    return Stat(
        np.full(n, ret, float), np.full(n, flags, float), np.full(n, steps, float), float(ret if auc is None else auc)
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
            np.array([600.0] * 8 + [300, 200]), np.array([6.0] * 8 + [3, 3]), np.full(10, 85.0), 400.0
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
    assert len(vs) == 16  # the paper's 12 claims and four rows beyond it
    got = {v.number: v.verdict for v in vs}
    expected = {**{i: AGREES for i in range(1, 13)}, **{i: "not run" for i in range(13, 17)}}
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


def test_raw_terminal_row_reuses_claims_1_to_3():
    d = paper_like()
    for s in ("none", "plan", "mdp", "flags", "composed"):
        d[("fig3-raw-terminal", s)] = d[("fig3", s)]
    v = verdicts(d)[13]
    assert v.number == 14 and v.verdict == AGREES, v
    d[("fig3-raw-terminal", "mdp")] = st(700, 6)  # mdp best: claims 2 and 3 fail
    assert verdicts(d)[13].verdict == "partly"


def test_verdicts_disagree_and_partly():
    d = paper_like()
    d[("fig3", "none")] = st(300, 3)  # no run at ~1 flag
    d[("fig3", "mdp")].returns[:] = 700.0  # mdp beats plan and flags
    d[("fig7", "none")] = st(300, 3)  # far from 5.4 (gap 2.4)
    d[("fig7", "none")].flags[:] = 4.8  # gap 0.6 -> partly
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
