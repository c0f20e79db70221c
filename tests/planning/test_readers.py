import glob
from pathlib import Path

import pytest

import planshape
from paths import CORPUS, CORPUS_REQUIRED, FLAGS_DOMAIN, FLAGS_PROBLEM, PDDL
from planshape import PDDLError, PlanshapeError, UnsupportedPDDLError, load_task
from planshape.planning.names import check_files


def _pairs_in_pddl():
    for domain in sorted(PDDL.glob("*/domain.pddl")):
        for problem in sorted(domain.parent.glob("*.pddl")):
            if problem.name != "domain.pddl":
                yield domain, problem


def _corpus_pairs():
    if not CORPUS.is_dir():
        return []
    return [(Path(d) / "domain.pddl", Path(p)) for d in sorted(glob.glob(str(CORPUS / "*")))
            for p in sorted(glob.glob(str(Path(d) / "task*.pddl")))]


def _same(a, b):
    assert a.fluents == b.fluents
    assert a.init == b.init
    assert a.goal == b.goal
    assert set(a.actions) == set(b.actions)


@pytest.mark.parametrize("domain,problem", list(_pairs_in_pddl()), ids=lambda p: Path(p).name)
def test_readers_agree_on_project_pddl(domain, problem):
    up = load_task(domain, problem)
    if up.uses_costs:
        # tarski drops action costs; planshape refuses rather than plan with wrong costs.
        with pytest.raises(UnsupportedPDDLError, match="use reader='up'"):
            load_task(domain, problem, reader="tarski")
        return
    _same(up, load_task(domain, problem, reader="tarski"))


def test_corpus_is_there_where_required():
    # Without this, a CI machine missing the corpus would skip its tests and pass.
    if not CORPUS_REQUIRED:
        pytest.skip("PLANSHAPE_REQUIRE_CORPUS is not set (CI sets it)")
    assert CORPUS.is_dir(), f"the IPC corpus is required here but {CORPUS} is absent (set PLANSHAPE_CORPUS)"
    assert len(_corpus_pairs()) >= 10


@pytest.mark.skipif(not CORPUS.is_dir(), reason="../shared/pddl-corpus is absent")
@pytest.mark.parametrize("domain,problem", _corpus_pairs(), ids=lambda p: f"{Path(p).parent.name}/{Path(p).name}")
def test_readers_agree_on_corpus_where_both_accept(domain, problem):
    results = {}
    for reader in ("up", "tarski"):
        try:
            results[reader] = load_task(domain, problem, reader=reader)
        except PDDLError as exc:
            results[reader] = exc
    up, ta = results["up"], results["tarski"]
    if isinstance(up, Exception) or isinstance(ta, Exception):
        # The error must say which reader rejects the file and whether the other accepts it.
        for reader, res in results.items():
            if isinstance(res, Exception):
                other = "tarski" if reader == "up" else "up"
                msg = str(res)
                assert "rejects" in msg
                if not isinstance(results[other], Exception):
                    assert f"use reader={other!r}" in msg
                else:
                    assert "rejects it too" in msg
        return
    _same(up, ta)


def test_flag_task_contents(flags_task):
    assert flags_task.init_abstract == frozenset(
        {"robot-in(halla)"} | {f"flag-in(flag{x},room{x})" for x in "abcd"} | {"flag-in(flage,roome)",
                                                                             "flag-in(flagf,roome)"}
    )
    assert "next-to(halla,hallb)" in flags_task.static
    assert len([a for a in flags_task.actions if a.startswith("move")]) == 14
    assert flags_task.goal == frozenset({"robot-in(roomd)"} | {f"taken(flag{x})" for x in "abcdef"})
    assert flags_task.fluent_predicates == {"robot-in", "taken", "flag-in"}


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    "old,new,where,expect",
    [
        ("(robot-in hallA)", "(robot-inn hallA)", "problem",
         ("undefined predicate 'robot-inn'", "did you mean 'robot-in'")),
        ("flagF - flag", "flagF - flg", "problem", ("undefined type 'flg'", "did you mean 'flag'")),
        ("(flag-in flagA roomA)", "(flag-in flagA roomZ)", "problem", ("undefined object 'roomz'", "did you mean")),
        ("(taken ?f)))", "(taken ?g)))", "domain", ("undefined variable '?g'", "did you mean '?f'")),
        ("(robot-in ?from)", "(robot-in ?from ?to)", "domain", ("takes 1 argument(s), found 2",)),
    ],
)
def test_undefined_names_are_named_with_position(tmp_path, old, new, where, expect):
    # The reader rejects these; planshape's own name check then says why, with the position and the
    # closest known name, so the reader does not matter: the error is the check's (the same from
    # check_files alone), and it names no reader.
    src = FLAGS_PROBLEM if where == "problem" else FLAGS_DOMAIN
    text = src.read_text()
    assert old in text
    bad = _write(tmp_path, f"bad-{where}.pddl", text.replace(old, new, 1))
    d, p = (FLAGS_DOMAIN, bad) if where == "problem" else (bad, FLAGS_PROBLEM)
    with pytest.raises(PDDLError) as info:
        load_task(d, p)
    err = info.value
    assert err.path == str(bad)
    line = text.replace(old, new, 1)[: text.index(old)].count("\n") + 1
    assert err.line == line
    assert err.column is not None
    for e in expect:
        assert e in str(err)
    assert "reader" not in err.reason
    with pytest.raises(PDDLError) as pre:
        check_files(str(d), str(p))
    assert str(pre.value) == str(err)


# Files planshape's name check accepts but one reader rejects (seen with unified-planning 1.3 and tarski 0.9).
READER_ONLY = {
    # unified-planning's grammar wants at least one requirement in (:requirements ...).
    "up": ("domain", "(:requirements :strips :typing)", "(:requirements)"),
    # tarski wants every parent type declared itself; here 'area' is only a parent.
    "tarski": ("domain", "(:types area flag)", "(:types hall room - area flag)"),
}
LABEL = {"up": "unified-planning's reader", "tarski": "tarski's reader"}


@pytest.mark.parametrize("reader", ["up", "tarski"])
def test_reader_rejection_names_that_reader(tmp_path, reader):
    where, old, new = READER_ONLY[reader]
    text = FLAGS_DOMAIN.read_text()
    assert old in text
    bad = _write(tmp_path, "d.pddl", text.replace(old, new, 1))
    check_files(str(bad), str(FLAGS_PROBLEM))  # the name check lets it through: the reader is what rejects it
    with pytest.raises(PDDLError) as info:
        load_task(bad, FLAGS_PROBLEM, reader=reader)
    msg = info.value.reason
    other = "tarski" if reader == "up" else "up"
    assert msg.startswith(f"{LABEL[reader]} rejects")
    assert f"{LABEL[other]} accepts it: use reader={other!r}" in msg
    assert info.value.path == str(bad)
    task = load_task(bad, FLAGS_PROBLEM, reader=other)
    assert len(task.actions) == len(load_task(FLAGS_DOMAIN, FLAGS_PROBLEM, reader=other).actions)


def test_unbalanced_parenthesis(tmp_path):
    text = FLAGS_PROBLEM.read_text().rstrip()
    bad = _write(tmp_path, "p.pddl", text[:-1])
    with pytest.raises(PDDLError, match=r"p\.pddl:\d+:\d+: expected '\)'"):
        load_task(FLAGS_DOMAIN, bad)
    bad2 = _write(tmp_path, "q.pddl", text + ")")
    with pytest.raises(PDDLError, match="unexpected '\\)'"):
        load_task(FLAGS_DOMAIN, bad2)


def test_swapped_files_and_missing_file(tmp_path):
    with pytest.raises(PDDLError, match="swapped"):
        load_task(FLAGS_PROBLEM, FLAGS_DOMAIN)
    with pytest.raises(PDDLError, match="file not found"):
        load_task(tmp_path / "nope.pddl", FLAGS_PROBLEM)


def test_misspelt_action_keyword(tmp_path):
    bad = _write(tmp_path, "d.pddl", FLAGS_DOMAIN.read_text().replace(":parameters (?f - flag ?a - area)",
                                                                     ":parameterz (?f - flag ?a - area)"))
    with pytest.raises(PDDLError, match=r"d\.pddl:13:5: expected one of .* found ':parameterz'"):
        load_task(bad, FLAGS_PROBLEM)


@pytest.mark.parametrize("reader", ["up", "tarski"])
def test_rejection_by_both_readers_names_the_chosen_one_first(tmp_path, reader):
    # A number among the effects passes the name check; neither reader accepts it, and
    # unified-planning's message has no position: the error still names the file and a line.
    text = FLAGS_DOMAIN.read_text()
    bad = _write(tmp_path, "d.pddl", text.replace("(taken ?f)))", "(taken ?f) 3))", 1))
    check_files(str(bad), str(FLAGS_PROBLEM))
    other = "tarski" if reader == "up" else "up"
    with pytest.raises(PDDLError) as info:
        load_task(bad, FLAGS_PROBLEM, reader=reader)
    assert info.value.reason.startswith(f"{LABEL[reader]} rejects")
    assert f"{LABEL[other]} rejects it too" in info.value.reason
    assert info.value.path == str(bad)
    assert info.value.line is not None
    if reader == "tarski":
        assert info.value.line == text[: text.index("(taken ?f)))")].count("\n") + 1


def test_errors_share_one_root():
    for name in ["PDDLError", "UnsolvableError", "PlannerTimeoutError", "PlannerNotInstalledError",
                 "PlanValidationError", "PlanFileError", "AbstractionError", "StateLimitError"]:
        assert issubclass(getattr(planshape, name), PlanshapeError)


def test_unknown_reader():
    with pytest.raises(planshape.ConfigurationError, match="'pddl4j'"):
        load_task(FLAGS_DOMAIN, FLAGS_PROBLEM, reader="pddl4j")
