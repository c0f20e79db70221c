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


# ----------------------------------------------------------------------------- show knowledge

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
ROOM_EB = {"next-to(roomb,roome)", "next-to(roome,roomb)"}


@pytest.fixture
def drawn(monkeypatch):
    # What the command draws: the real draw_knowledge, its arguments recorded.
    import planshape.envs.draw as draw

    calls = []
    real = draw.draw_knowledge

    def record(fmap, before, after=None, **kw):
        calls.append((fmap, before, after, kw))
        return real(fmap, before, after, **kw)

    monkeypatch.setattr(draw, "draw_knowledge", record)
    return calls


def _revised_file(tmp_path, add=(), remove=()):
    from planshape.planning import load_task
    from planshape.planning.revision import revised_task, write_problem

    task = load_task(str(FLAGS_DOMAIN), str(FLAGS_PROBLEM))
    return write_problem(revised_task(task, add=add, remove=remove), tmp_path / "revised.pddl")


def test_show_knowledge_writes_a_png(tmp_path, capsys, drawn):
    out = tmp_path / "pic" / "knowledge.png"
    assert main(["show", "knowledge", "--pair", "impossible-transition", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == PNG_SIGNATURE
    assert f"wrote {out}" in capsys.readouterr().err
    (fmap, before, after, kw), = drawn
    assert after is None and kw["plan"].length == 14  # the plan through the door the world lacks
    assert "pair impossible-transition" in kw["title"]


def test_show_knowledge_of_a_revised_problem(tmp_path, drawn):
    revised = _revised_file(tmp_path, add=ROOM_EB)
    out = tmp_path / "k.png"
    argv = ["show", "knowledge", "--pair", "plan-too-long", "--revised", str(revised), "--out", str(out)]
    assert main(argv) == 0
    assert out.read_bytes()[:8] == PNG_SIGNATURE
    (_, before, after, kw), = drawn
    assert after.init - before.init == ROOM_EB and before.init <= after.init
    assert kw["plan"].length == 14 and "added next-to(roomb,roome), next-to(roome,roomb)" in kw["title"]
    # The same with --map and the knowledge's files, and no route.
    argv = ["show", "knowledge", "--map", "plan-too-long", "--domain", str(FLAGS_DOMAIN), "--problem",
            str(FLAGS_PROBLEM), "--revised", str(revised), "--no-route", "--out", str(out)]
    assert main(argv) == 0
    assert drawn[1][3]["plan"] is None


def test_show_knowledge_revise_adds_the_door_the_world_has(tmp_path, capsys, drawn):
    out = tmp_path / "k.png"
    argv = ["show", "knowledge", "--pair", "plan-too-long", "--revise", "--episodes", "300", "--seed", "0",
            "--out", str(out)]
    assert main(argv) == 0
    assert out.read_bytes()[:8] == PNG_SIGNATURE
    (_, before, after, kw), = drawn
    assert after.init - before.init == ROOM_EB and before.init <= after.init
    assert kw["plan"].length == 14  # the revised knowledge's plan, through the new door
    err = capsys.readouterr().err
    # In effect from the episode after the one that saw the door (the generic path's boundary).
    assert "added next-to(roomb,roome), next-to(roome,roomb)" in err and "in effect from episode 1)" in err


@pytest.mark.parametrize(("argv", "shown"), [
    (["--revised", "no-such-file.pddl"], "no-such-file.pddl"),
    (["--map", "correct", "--problem", "missing.pddl"], "missing.pddl"),
    (["--revised", str(FLAGS_PROBLEM.parent.parent / "taxi" / "problem.pddl")], "'taxi'"),
    (["--map", "correct", "--domain", str(FLAGS_PROBLEM.parent.parent / "taxi" / "domain.pddl"), "--problem",
      str(FLAGS_PROBLEM.parent.parent / "taxi" / "problem.pddl")], "next-to/2"),
    (["--revised", str(FLAGS_PROBLEM.parent / "problem-merged-hall.pddl")], "objects it adds: hall"),
    (["--revised", str(FLAGS_PROBLEM.parent / "problem-missing-goal.pddl")], "another goal"),
    (["--map", "correct", "--revise"], "--pair"),
    (["--episodes", "10"], "--revise"),
    (["--pair", "no-such-pair"], "'no-such-pair'"),
    (["--revise", "--planner", "no-such-planner"], "'no-such-planner'"),
])
def test_show_knowledge_bad_inputs_are_named(tmp_path, capsys, argv, shown):
    out = tmp_path / "x.png"
    assert main(["show", "knowledge", *argv, "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and shown in err, err
    assert not out.exists()


def test_show_knowledge_revised_file_must_keep_the_fluent_facts(tmp_path, capsys):
    text = FLAGS_PROBLEM.read_text().replace("(robot-in hallA)", "(robot-in hallB)")
    moved = tmp_path / "moved.pddl"
    moved.write_text(text)
    assert main(["show", "knowledge", "--revised", str(moved), "--out", str(tmp_path / "x.png")]) == 1
    assert "robot-in(halla), robot-in(hallb)" in capsys.readouterr().err


@pytest.mark.parametrize(("argv", "shown"), [
    (["--out", "x.jpg"], "x.jpg"),
    ([], "--out"),
    (["--revise", "--revised", str(FLAGS_PROBLEM), "--out", "x.png"], "--revised"),
])
def test_show_knowledge_usage_errors(tmp_path, capsys, monkeypatch, argv, shown):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit):
        main(["show", "knowledge", *argv])
    assert shown in capsys.readouterr().err
    assert not list(tmp_path.iterdir())
