"""planshape sweep: grid parsing and its errors, point names, an end-to-end run, resume and reuse."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from planshape.cli.main import main
from planshape.errors import ConfigurationError
from planshape.experiments.reproduction.configs import default_configs, run_seed
from planshape.experiments.sweep import (
    base_config,
    format_value,
    grid_points,
    parse_grid,
    parse_value,
    point_name,
)

ARGS = ["sweep", "fig3", "--grid", "alpha=0.1,0.2", "--grid", "offset=0,16", "--shapings", "plan", "none",
        "--runs", "2", "--episodes", "200", "--jobs", "1", "--no-progress"]


# ---------------------------------------------------------------------------------------------
# Parsing
# ---------------------------------------------------------------------------------------------


def test_parse_grid_types():
    grid = parse_grid(["alpha=0.1,0.2", "planning_steps=5,10", "scale=auto,2", "zero_terminal=true,false",
                       "offset=16,mdp-level", "tie_break=random,first"])
    assert grid == {"alpha": (0.1, 0.2), "planning_steps": (5, 10), "scale": ("auto", 2.0),
                    "zero_terminal": (True, False), "offset": (16.0, "mdp-level"),
                    "tie_break": ("random", "first")}
    assert isinstance(grid["planning_steps"][0], int)


def test_misspelt_field_suggests_the_closest():
    with pytest.raises(ConfigurationError, match=r"unknown parameter 'alhpa'; did you mean 'alpha'\?.*gamma"):
        parse_grid(["alhpa=0.1"])
    with pytest.raises(ConfigurationError, match="planning_steps"):
        parse_grid(["planning_step=5"])


def test_fixed_fields_point_to_their_option():
    with pytest.raises(ConfigurationError, match="use --runs"):
        parse_grid(["runs=1,2"])
    with pytest.raises(ConfigurationError, match="use --shapings"):
        parse_grid(["shapings=plan"])


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("planning_steps=5,ten", r"expected a whole number, got 'ten'"),
        ("alpha=0.1,fast", r"expected a number, got 'fast'"),
        ("alpha=nan", r"finite number"),
        ("zero_terminal=maybe", r"true or false, got 'maybe'"),
        ("scale=big", r"a number or 'auto', got 'big'"),
        ("alpha=0,0.1", r"in \(0, 1\], got '0'"),
        ("alpha=", r"empty value"),
        ("alpha=0.1,,0.2", r"empty value"),
        ("alpha", r"expected name=v1,v2"),
        ("alpha=0.1,0.10", r"'0.10' is given twice \(as '0.1'\)"),
        ("offset=16,16.0", r"'16.0' is given twice"),
        ("pair=../etc", r"characters"),
    ],
)
def test_bad_values(spec, message):
    with pytest.raises(ConfigurationError, match=message):
        parse_grid([spec])


def test_duplicate_parameter_and_no_grid():
    with pytest.raises(ConfigurationError, match="given twice"):
        parse_grid(["alpha=0.1", "alpha=0.2"])
    with pytest.raises(ConfigurationError, match="no --grid"):
        parse_grid([])


def test_values_rejected_by_the_config():
    base = base_config("fig3")
    with pytest.raises(ConfigurationError, match=r"fig3@offset=mdp-levle.*offset must be a number or one of"):
        grid_points(base, {"offset": (parse_value("offset", "mdp-levle"),)})
    with pytest.raises(ConfigurationError, match=r"fig3@tie_break=last.*tie_break must be one of random, first"):
        grid_points(base, parse_grid(["tie_break=last"]))
    with pytest.raises(ConfigurationError, match=r"learner must be 'sarsa' or 'dyna_q', got 'dqn'"):
        grid_points(base, parse_grid(["learner=dqn"]))
    with pytest.raises(ConfigurationError, match=r"unknown shaping 'plna'"):
        grid_points(base, parse_grid(["alpha=0.1"]), shapings=["plna"])
    with pytest.raises(ConfigurationError, match=r"unknown config 'fig33'; did you mean 'fig3'"):
        base_config("fig33")


# ---------------------------------------------------------------------------------------------
# Names and seeds
# ---------------------------------------------------------------------------------------------


def test_point_names_do_not_depend_on_grid_order():
    base = base_config("fig3")
    a = grid_points(base, parse_grid(["offset=0,16", "alpha=0.2,0.1"]), runs=1)
    b = grid_points(base, parse_grid(["alpha=0.1,0.2", "offset=16,0"]), runs=1)
    assert sorted(p.config.name for p in a) == sorted(p.config.name for p in b)
    assert "fig3@alpha=0.2,offset=16" in {p.config.name for p in a}
    by_name = {p.config.name: p.config for p in b}
    for p in a:
        other = by_name[p.config.name]
        assert p.config == other
        assert run_seed(1, p.config, "plan", 0) == run_seed(1, other, "plan", 0)


def test_value_formats_are_exact():
    assert point_name("fig3", {"offset": 16.0, "alpha": 0.2}) == "fig3@alpha=0.2,offset=16"
    assert format_value(0.1234567891) != format_value(0.1234567892)
    assert format_value(1e-5) == "1e-05" and format_value(True) == "true" and format_value("auto") == "auto"


def test_points_are_ordinary_configs():
    base = default_configs()["level-c0"]
    (p,) = grid_points(base, parse_grid(["offset=16"]), shapings=["plan"], runs=2, episodes=100)
    c = p.config
    assert (c.name, c.offset, c.shapings, c.runs, c.episodes) == ("level-c0@offset=16", 16.0, ("plan",), 2, 100)
    assert (c.pair, c.learner, c.alpha) == (base.pair, base.learner, base.alpha)


# ---------------------------------------------------------------------------------------------
# End to end through the CLI
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def swept(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("sweep") / "out"
    assert main([*ARGS, "--out", str(out), "--json", str(out.parent / "rows.json")]) == 0
    return out


def test_writes_table_plots_and_json(swept, capsys):
    rows = list(csv.DictReader((swept / "sweep.csv").open()))
    assert len(rows) == 2 * 2 * 2  # points x shapings
    assert {(r["alpha"], r["offset"], r["shaping"]) for r in rows} == {
        (a, o, s) for a in ("0.1", "0.2") for o in ("0", "16") for s in ("plan", "none")}
    for r in rows:
        assert r["runs"] == "2" and r["episodes"] == "200"
        assert float(r["final_flags_lo"]) <= float(r["final_flags"]) <= float(r["final_flags_hi"])
        assert float(r["final_return_lo"]) <= float(r["final_return"]) <= float(r["final_return_hi"])
        assert 0 <= int(r["six_flag_runs"]) <= 2 and int(r["capped_episodes"]) >= 0
    md = (swept / "sweep.md").read_text()
    assert "planshape sweep fig3" in md and "--grid" in md
    assert md.count("\n| 0.") == 8
    for p in ("alpha", "offset"):
        assert (swept / "plots" / f"{p}.png").stat().st_size > 1000
    doc = json.loads((swept / "sweep.json").read_text())
    assert doc["grid"] == {"alpha": [0.1, 0.2], "offset": [0.0, 16.0]}
    assert doc["settings"]["ran"] == 16 and doc["settings"]["base_seed"] == 20100
    assert "numpy" in doc["versions"] and len(doc["rows"]) == 8
    assert len(json.loads((swept.parent / "rows.json").read_text())["rows"]) == 8
    assert len(list((swept / "runs").rglob("run*.npz"))) == 16


def test_resume_runs_nothing(swept, capsys):
    files = sorted((swept / "runs").rglob("run*.npz"))
    mtimes = [f.stat().st_mtime_ns for f in files]
    before = (swept / "sweep.csv").read_text()
    capsys.readouterr()
    assert main([*ARGS, "--out", str(swept)]) == 0
    out = capsys.readouterr().out
    assert "sweep fig3: 2 x 2 = 4 points x 2 shapings x 2 runs = 16 runs" in out
    assert "16 runs (0 run, 16 already complete)" in out
    assert [f.stat().st_mtime_ns for f in files] == mtimes
    assert (swept / "sweep.csv").read_text() == before


def test_changed_values_are_not_reused(swept, tmp_path, capsys):
    out = tmp_path / "copy"
    import shutil

    shutil.copytree(swept, out)
    kept = out / "runs" / "fig3@alpha=0.1,offset=0" / "plan" / "run0.npz"
    original = np.load(kept)["env_return"].copy()
    args = [a if a != "alpha=0.1,0.2" else "alpha=0.1,0.3" for a in ARGS]
    capsys.readouterr()
    assert main([*args, "--out", str(out)]) == 0
    # The alpha = 0.1 points are reused; the alpha = 0.3 points are new configs and run.
    assert "16 runs (8 run, 8 already complete)" in capsys.readouterr().out
    np.testing.assert_array_equal(np.load(kept)["env_return"], original)
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert {r["alpha"] for r in rows} == {"0.1", "0.3"}  # the table describes this grid only
    # Same names, other settings (episodes): the fingerprints differ, so every run is redone.
    args = [a if a != "200" else "250" for a in args]
    assert main([*args, "--out", str(out)]) == 0
    assert "16 runs (16 run, 0 already complete)" in capsys.readouterr().out
    assert np.load(kept)["env_return"].shape == (250,)


def test_cli_errors_are_one_line(tmp_path, capsys):
    assert main(["sweep", "fig3", "--grid", "alhpa=0.1", "--out", str(tmp_path / "x")]) == 1
    err = capsys.readouterr().err
    assert "did you mean 'alpha'" in err and err.count("\n") == 1
    assert not (tmp_path / "x").exists()
    big = ["sweep", "fig3", "--grid", "alpha=" + ",".join(str(i / 1000) for i in range(1, 201)), "--grid",
           "gamma=0.9,0.99,0.999", "--out", str(tmp_path / "y")]
    assert main(big) == 1
    err = capsys.readouterr().err
    assert "30,000 runs, more than 10,000" in err and "--yes" in err
    assert not (tmp_path / "y").exists()


def test_ray_executor_gives_the_local_files(swept, tmp_path, capsys):
    pytest.importorskip("ray")
    out = tmp_path / "ray"
    # One point of the local sweep, on a Ray started here with one CPU.
    args = ["sweep", "fig3", "--grid", "alpha=0.1", "--grid", "offset=16", "--shapings", "plan", "--runs", "2",
            "--episodes", "200", "--no-progress", "--executor", "ray", "--jobs", "1", "--out", str(out)]
    assert main(args) == 0
    assert "2 runs (2 run, 0 already complete)" in capsys.readouterr().out
    for r in (0, 1):
        rel = Path("runs") / "fig3@alpha=0.1,offset=16" / "plan" / f"run{r}.npz"
        assert (out / rel).read_bytes() == (swept / rel).read_bytes()
    assert json.loads((out / "sweep.json").read_text())["settings"]["executor"] == "ray"
