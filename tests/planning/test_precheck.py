"""planshape's name pre-check is advisory: it never rejects a file a reader accepts.

Checked on every domain/problem pair of unified-planning's own test PDDL that unified-planning
reads, and on every task of the IPC corpus (../shared/pddl-corpus; required in CI).
"""

import warnings
from pathlib import Path

import pytest

from paths import CORPUS, CORPUS_REQUIRED, FLAGS_PROBLEM
from planshape import load_task
from planshape.planning.names import check_files
from planshape.planning.readers import _read_up


def _up_test_pairs():
    import unified_planning

    root = Path(unified_planning.__file__).parent / "test" / "pddl"
    pairs = []
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        files = sorted(folder.glob("*.pddl"))
        domains = [f for f in files if "(domain" in f.read_text().lower()]
        if len(domains) != 1:
            continue
        pairs += [(domains[0], f) for f in files if f != domains[0]]
    return pairs


UP_PAIRS = _up_test_pairs()


def _up_reads(domain, problem):
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            _read_up(str(domain), str(problem))
    except Exception:
        return False
    return True


def test_up_ships_its_test_pddl():
    assert len(UP_PAIRS) >= 12, UP_PAIRS


@pytest.mark.parametrize("domain,problem", UP_PAIRS, ids=lambda p: f"{Path(p).parent.name}/{Path(p).name}")
def test_pre_check_accepts_what_unified_planning_reads(domain, problem):
    if not _up_reads(domain, problem):
        pytest.skip("unified-planning does not read this pair")
    # The check finds nothing wrong (so it could not reject the pair even if it ran first); the
    # pairs are not ground here: some (numeric, large) take planshape's grounding minutes.
    check_files(str(domain), str(problem))


def _corpus_pairs():
    if not CORPUS.is_dir():
        return []
    return [(d / "domain.pddl", p) for d in sorted(CORPUS.iterdir()) if d.is_dir()
            for p in sorted(d.glob("task*.pddl"))]


def test_corpus_runs_where_required():
    if CORPUS_REQUIRED:
        assert len(_corpus_pairs()) == 42
    elif not CORPUS.is_dir():
        pytest.skip("../shared/pddl-corpus is absent (CI sets PLANSHAPE_REQUIRE_CORPUS)")


@pytest.mark.skipif(not CORPUS.is_dir() and not CORPUS_REQUIRED, reason="../shared/pddl-corpus is absent")
@pytest.mark.parametrize("domain,problem", _corpus_pairs(), ids=lambda p: f"{Path(p).parent.name}/{Path(p).name}")
def test_every_corpus_task_loads(domain, problem):
    check_files(str(domain), str(problem))
    task = load_task(domain, problem)
    assert task.actions and task.goal


def test_type_glued_to_its_dash_is_read_as_unified_planning_reads_it(tmp_path):
    # "(at ?x -t)": unified-planning reads '-t' as the type marker and the type, so does the pre-check.
    domain = tmp_path / "d.pddl"
    from paths import FLAGS_DOMAIN

    domain.write_text(FLAGS_DOMAIN.read_text().replace("(robot-in ?a - area)", "(robot-in ?a -area)"))
    check_files(str(domain), str(FLAGS_PROBLEM))
    task = load_task(domain, FLAGS_PROBLEM)
    assert task.goal == load_task(FLAGS_DOMAIN, FLAGS_PROBLEM).goal
