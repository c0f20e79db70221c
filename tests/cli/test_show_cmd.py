"""``planshape show flags`` and ``planshape show plan``: each writes a PNG that opens; bad inputs are one line."""

from __future__ import annotations

import pytest
from matplotlib.image import imread

from paths import FIG5, FLAGS_DOMAIN, FLAGS_PROBLEM
from planshape.cli.main import main


@pytest.mark.parametrize("extra", [[], ["--flags", "C,E"], ["--pair", "wrong-sequence"],
                                   ["--pair", "plan-too-long", "--planner", "bfs", "--potential", "mdp-vi"],
                                   ["--map", "correct", "--plan-file", str(FIG5)]])
def test_show_flags_writes_a_png(tmp_path, capsys, extra):
    out = tmp_path / "pic" / "maze.png"
    assert main(["show", "flags", *extra, "--out", str(out)]) == 0
    img = imread(out)
    assert img.shape[0] > 300 and img.shape[1] > 500
    assert f"wrote {out}" in capsys.readouterr().err


def test_show_plan_writes_a_png(tmp_path):
    out = tmp_path / "graph.png"
    argv = ["show", "plan", str(FLAGS_DOMAIN), str(FLAGS_PROBLEM), "--plan-file", str(FIG5), "--out", str(out)]
    assert main(argv) == 0
    img = imread(out)
    assert img.shape[1] > 1000 and img.shape[0] > 200


@pytest.mark.parametrize(("argv", "shown"), [
    (["show", "flags", "--flags", "A,Q"], "'Q'"),
    (["show", "flags", "--pair", "no-such-pair"], "'no-such-pair'"),
    (["show", "flags", "--map", "no-such-map"], "'no-such-map'"),
    (["show", "flags", "--potential", "no-such"], "'no-such'"),
    (["show", "flags", "--domain", str(FLAGS_DOMAIN)], "--map"),
])
def test_bad_values_are_named(tmp_path, capsys, argv, shown):
    out = tmp_path / "x.png"
    assert main([*argv, "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and shown in err
    assert not out.exists()


def test_unknown_flag_lists_the_valid_ones(tmp_path, capsys):
    assert main(["show", "flags", "--flags", "Z", "--out", str(tmp_path / "x.png")]) == 1
    assert "A, B, C, D, E, F" in capsys.readouterr().err


def test_output_must_be_png_and_given(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["show", "flags", "--out", str(tmp_path / "x.jpg")])
    assert "x.jpg" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["show", "flags"])
    assert "--out" in capsys.readouterr().err
