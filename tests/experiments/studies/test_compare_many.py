"""Comparing backends on many problems: problem lists, the competition's summary, disagreements.

Every plan in these tests comes from a real planner (or the Fig. 5 plan file) and is replayed to the
goal again here. The two "lying" backends are real solvers that run real planners and then make a
wrong claim, so that the marking of disagreements is tested on claims known to be wrong.
"""

import shutil

import pytest

from paths import CORPUS, CORPUS_REQUIRED, FLAGS_DOMAIN, FLAGS_PROBLEM, PDDL
from planshape import ConfigurationError, PDDLError, UnsolvableError, execute, load_task, solve
from planshape.envs.generate import generate_flags_problem
from planshape.experiments.studies.compare import (
    STATUS_NOT_READ,
    STATUS_TIMEOUT,
    compare_problems,
    corpus_problems,
    format_disagreements,
    format_problem_table,
    format_summary,
    problem_label,
    problems_in,
)
from planshape.planning import planners
from planshape.planning.backends import Backend, register_backend, unregister_backend
from planshape.planning.plan import OPTIMAL, make_plan

FLAG_PROBLEMS = sorted(p for p in (PDDL / "flags").glob("*.pddl") if p.name != "domain.pddl")
# Small tasks of the IPC corpus that every complete backend solves in well under a second.
SMALL_CORPUS = [("blocks", "task01"), ("gripper", "task01")]


def _replays(domain, problem, actions):
    task = load_task(domain, problem)
    return task.is_goal(execute(task, [task.actions[a] for a in actions])[-1])


def _need_corpus():
    if not CORPUS.is_dir():
        if CORPUS_REQUIRED:
            pytest.fail(f"the IPC corpus is required here but {CORPUS} is absent (set PLANSHAPE_CORPUS)")
        pytest.skip("../shared/pddl-corpus is absent")


# ----------------------------------------------------------------------------- which problems


def test_folder_gives_its_problems_without_domain_files(tmp_path):
    assert problems_in(FLAGS_DOMAIN, [PDDL / "flags"]) == [(FLAGS_DOMAIN, p) for p in FLAG_PROBLEMS]
    # A domain file of another name in the folder is not a problem either.
    shutil.copy(FLAGS_DOMAIN, tmp_path / "flags-domain.pddl")
    shutil.copy(FLAGS_PROBLEM, tmp_path / "p1.pddl")
    assert problems_in(tmp_path / "flags-domain.pddl", [tmp_path]) == [
        (tmp_path / "flags-domain.pddl", tmp_path / "p1.pddl")
    ]
    # Shipped relative paths resolve from anywhere, as load_task's do.
    assert len(problems_in("pddl/flags/domain.pddl", ["pddl/flags"])) == len(FLAG_PROBLEMS)


def test_bad_problem_lists_are_refused_with_the_value(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(ConfigurationError, match="empty has no problem files"):
        problems_in(FLAGS_DOMAIN, [tmp_path / "empty"])
    with pytest.raises(PDDLError, match="nope.pddl: problem file or folder not found"):
        problems_in(FLAGS_DOMAIN, [tmp_path / "nope.pddl"])
    with pytest.raises(PDDLError, match="missing-domain.pddl: domain file not found"):
        problems_in(tmp_path / "missing-domain.pddl", [FLAGS_PROBLEM])
    with pytest.raises(ConfigurationError, match="given more than once"):
        problems_in(FLAGS_DOMAIN, [FLAGS_PROBLEM, PDDL / "flags"])
    with pytest.raises(ConfigurationError, match="no problems given"):
        problems_in(FLAGS_DOMAIN, [])
    with pytest.raises(ConfigurationError, match="is not a folder"):
        corpus_problems(tmp_path / "nope")
    with pytest.raises(ConfigurationError, match="has no <domain>/domain.pddl"):
        corpus_problems(tmp_path)


def test_corpus_layout_is_walked():
    _need_corpus()
    pairs = corpus_problems(CORPUS)
    domains = sorted(d.name for d in CORPUS.iterdir() if (d / "domain.pddl").is_file())
    assert len(domains) >= 10
    assert sorted({d.parent.name for d, _ in pairs}) == domains
    assert all(d.name == "domain.pddl" and p.parent == d.parent and p.name != "domain.pddl" for d, p in pairs)
    assert problem_label(*pairs[0]) == f"{domains[0]}/{pairs[0][1].stem}"


# ----------------------------------------------------------------------------- the summary


@pytest.fixture(scope="module")
def big_flags(tmp_path_factory):
    # 40 areas, 20 flags: about 42 million abstract states. Blind breadth-first search needs far more
    # than the time-out below (it timed out at 30 s in docs/planners.md); LAMA-first takes a fraction of a second.
    path = tmp_path_factory.mktemp("big") / "flags-40-20.pddl"
    path.write_text(generate_flags_problem(40, 20, seed=0))
    return path


def test_coverage_and_quality_with_a_time_out(big_flags):
    pairs = [(FLAGS_DOMAIN, FLAGS_PROBLEM), (FLAGS_DOMAIN, big_flags)]
    cmp = compare_problems(pairs, ["fast-downward", "bfs"], timeout=8)
    small, big = cmp.problems
    assert [r.backend for r in small.rows] == ["fast-downward", "bfs"]
    for pr in cmp.problems:
        for r in pr.rows:
            if r.plan is not None:
                assert _replays(pr.domain, pr.problem, r.plan.actions)
    fd_small, bfs_small = small.rows
    fd_big, bfs_big = big.rows
    assert bfs_small.status == OPTIMAL and bfs_small.cost == 16 == small.best_cost
    assert bfs_big.status == STATUS_TIMEOUT and bfs_big.plan is None
    assert fd_big.plan is not None and big.best_cost == fd_big.cost
    fd, bfs = cmp.summary
    assert (fd.backend, fd.problems, fd.solved, fd.timeouts) == ("fast-downward", 2, 2, 0)
    assert (bfs.backend, bfs.problems, bfs.solved, bfs.timeouts) == ("bfs", 2, 1, 1)
    # IPC quality: best known / own cost per problem, 0 where unsolved.
    assert bfs.quality == 1.0 and bfs.at_best == 1 and bfs.cost_ratio == 1.0
    assert fd.quality == pytest.approx(16 / fd_small.cost + 1.0)
    assert fd.at_best == 1 + (fd_small.cost == 16)
    assert fd.cost_ratio == pytest.approx((fd_small.cost / 16 + 1.0) / 2)
    assert fd.median_time == pytest.approx((fd_small.time + fd_big.time) / 2)
    assert bfs.median_time == bfs_small.time
    assert bfs.total_time == pytest.approx(bfs_small.time + bfs_big.time) and bfs_big.time >= 8
    assert cmp.disagreements == [] and fd.disagreements == bfs.disagreements == 0
    text = format_summary(cmp)
    assert "2/2" in text and "1/2" in text
    assert "time-out" in format_problem_table(big)


def test_jobs_run_in_worker_processes_with_the_same_results():
    pairs = [(FLAGS_DOMAIN, p) for p in FLAG_PROBLEMS]
    names = ["fast-downward-opt", "bfs", "fast-downward"]
    one = compare_problems(pairs, names, timeout=60)
    two = compare_problems(pairs, names, timeout=60, jobs=2)
    assert two.jobs == 2
    for a, b in zip(one.problems, two.problems, strict=True):
        assert a.label == b.label
        # These three backends are deterministic: the same plans, in the order of the names.
        assert [(r.backend, r.status, r.plan.actions) for r in a.rows] == [
            (r.backend, r.status, r.plan.actions) for r in b.rows
        ]
    assert [(s.backend, s.solved, s.quality) for s in one.summary] == [
        (s.backend, s.solved, s.quality) for s in two.summary
    ]


def test_a_problem_the_reader_refuses_is_unsolved_for_every_backend(tmp_path):
    bad = tmp_path / "broken.pddl"
    bad.write_text("(define (problem broken) (:domain flags)\n  (:objects hallA - area)\n  (:init (robot-in hallA)\n")
    cmp = compare_problems([(FLAGS_DOMAIN, FLAGS_PROBLEM), (FLAGS_DOMAIN, bad)], ["bfs"], timeout=30)
    good, broken = cmp.problems
    assert broken.read_error and "PDDLError" in broken.read_error and broken.rows == []
    assert STATUS_NOT_READ in format_problem_table(broken)
    (s,) = cmp.summary
    assert (s.problems, s.solved, s.quality, s.errors) == (2, 1, 1.0, 0)


def test_refused_arguments():
    pairs = [(FLAGS_DOMAIN, FLAGS_PROBLEM)]
    with pytest.raises(ConfigurationError, match="jobs must be a whole number >= 1, got 0"):
        compare_problems(pairs, ["bfs"], jobs=0)
    with pytest.raises(ConfigurationError, match="'file' backend"):
        compare_problems(pairs, ["file"])
    with pytest.raises(ConfigurationError, match="more than once"):
        compare_problems(pairs, ["bfs", "bfs"])
    with pytest.raises(ConfigurationError, match="no problems"):
        compare_problems([], ["bfs"])


# ----------------------------------------------------------------------------- disagreements


def _register(name, solver, optimal):
    register_backend(Backend(name=name, description="test backend that makes a wrong claim", optimal=optimal,
                             requires=(), install_hint="", solver=solver))


@pytest.fixture
def liars():
    def claims_unsolvable(task, timeout, options):
        solve(task, "bfs", timeout=timeout)  # runs a real search, then denies its result
        raise UnsolvableError(f"claims-unsolvable proved that {task.name} has no plan")

    def claims_optimal(task, timeout, options):
        # A valid plan two steps longer than optimal (there and back first), labelled optimal.
        plan = solve(task, "bfs", timeout=timeout)
        first = plan.actions[0]
        there, back = first.split("(")[1].rstrip(")").split(",")
        actions = [f"move({there},{back})", f"move({back},{there})", *plan.actions]
        return make_plan(task, actions, backend="claims-optimal", status=OPTIMAL, wall_time=plan.wall_time)

    _register("claims-unsolvable", claims_unsolvable, True)
    _register("claims-optimal", claims_optimal, True)
    yield ["claims-unsolvable", "claims-optimal"]
    for name in ("claims-unsolvable", "claims-optimal"):
        unregister_backend(name)


def wrongly_unsolvable(task, timeout, options):
    """At module level, so that the worker processes of jobs > 1 can be sent it."""
    solve(task, "bfs", timeout=timeout)
    raise UnsolvableError(f"wrongly-unsolvable proved that {task.name} has no plan")


@pytest.fixture
def module_level_liar():
    _register("wrongly-unsolvable", wrongly_unsolvable, True)
    yield "wrongly-unsolvable"
    unregister_backend("wrongly-unsolvable")


def test_wrong_claims_are_disagreements(liars):
    pairs = [(FLAGS_DOMAIN, FLAGS_PROBLEM)]
    cmp = compare_problems(pairs, ["fast-downward-opt", *liars], timeout=60)
    (pr,) = cmp.problems
    opt, unsolvable, longer = pr.rows
    assert opt.status == OPTIMAL and opt.cost == 16 == pr.best_cost and not opt.disagreement
    assert _replays(pr.domain, pr.problem, longer.plan.actions) and longer.length == 18
    assert unsolvable.status == "unsolvable"
    assert "claims unsolvable, but fast-downward-opt found a valid plan of cost 16" in unsolvable.disagreement
    assert "labelled optimal with cost 18, but fast-downward-opt's valid plan costs 16" in longer.disagreement
    assert len(cmp.disagreements) == 2 and all(line.startswith("flags/problem: ") for line in cmp.disagreements)
    by_name = {s.backend: s for s in cmp.summary}
    assert by_name["fast-downward-opt"].disagreements == 0
    assert by_name["claims-unsolvable"].disagreements == 1 and by_name["claims-unsolvable"].unsolvable == 1
    assert by_name["claims-optimal"].disagreements == 1
    assert by_name["claims-optimal"].quality == pytest.approx(16 / 18)
    assert "DISAGREES" in format_problem_table(pr)
    assert "!! 2 DISAGREEMENT(S)" in format_disagreements(cmp.disagreements)
    assert cmp.to_json()["disagreements"] == cmp.disagreements
    assert cmp.optimal_agreement() == (0, 1)  # fast-downward-opt's 16 against claims-optimal's 18


def test_backends_registered_here_run_in_the_workers_too(module_level_liar, liars):
    cmp = compare_problems([(FLAGS_DOMAIN, FLAGS_PROBLEM)], ["bfs", module_level_liar], timeout=60, jobs=2)
    bfs, liar = cmp.problems[0].rows
    assert bfs.status == OPTIMAL and liar.status == "unsolvable" and "claims unsolvable" in liar.disagreement
    # A nested function cannot be sent to a worker process: refused before any planning, with what to do.
    with pytest.raises(ConfigurationError, match="'claims-optimal' was registered in this process.*jobs=1"):
        compare_problems([(FLAGS_DOMAIN, FLAGS_PROBLEM)], ["bfs", "claims-optimal"], jobs=2)


def test_enhsp_on_rovers_task01():
    # Measured (issue 11): ENHSP reports rovers task01 unsolvable_proven while Fast Downward solves it.
    # Whatever ENHSP answers, a claim of unsolvability there must be marked.
    _need_corpus()
    if not any(p.name == "enhsp" and p.installed for p in planners()):
        pytest.skip("ENHSP is not installed (pip install \"planshape[planners]\")")
    pairs = [(CORPUS / "rovers" / "domain.pddl", CORPUS / "rovers" / "task01.pddl")]
    cmp = compare_problems(pairs, ["fast-downward-opt", "enhsp"], timeout=60)
    fd, enhsp = cmp.problems[0].rows
    assert fd.status == OPTIMAL and _replays(*pairs[0], fd.plan.actions)
    if enhsp.status == "unsolvable":
        assert "claims unsolvable, but fast-downward-opt found a valid plan" in enhsp.disagreement
        assert cmp.summary[1].disagreements == 1
    else:
        assert enhsp.plan is not None and _replays(*pairs[0], enhsp.plan.actions) and not enhsp.disagreement


def test_unsolvable_without_a_plan_elsewhere_is_no_disagreement(tmp_path):
    problem = tmp_path / "unsolvable.pddl"
    problem.write_text(
        "(define (problem cut) (:domain flags)\n"
        "  (:objects hallA roomA - area flagA - flag)\n"
        "  (:init (robot-in hallA) (flag-in flagA roomA))\n"
        "  (:goal (and (taken flagA))))\n"
    )
    cmp = compare_problems([(FLAGS_DOMAIN, problem)], ["bfs", "fast-downward-opt"], timeout=30)
    assert [r.status for r in cmp.problems[0].rows] == ["unsolvable", "unsolvable"]
    assert cmp.disagreements == [] and cmp.problems[0].best_cost is None
    assert [s.quality for s in cmp.summary] == [0.0, 0.0]


# ----------------------------------------------------------------------------- the corpus


def test_small_corpus_tasks(tmp_path):
    _need_corpus()
    corpus = tmp_path / "corpus"
    for domain, task in SMALL_CORPUS:
        (corpus / domain).mkdir(parents=True)
        shutil.copy(CORPUS / domain / "domain.pddl", corpus / domain / "domain.pddl")
        shutil.copy(CORPUS / domain / f"{task}.pddl", corpus / domain / f"{task}.pddl")
    pairs = corpus_problems(corpus)
    assert [problem_label(*p) for p in pairs] == [f"{d}/{t}" for d, t in SMALL_CORPUS]
    cmp = compare_problems(pairs, ["fast-downward-opt", "symk-opt", "fast-downward"], timeout=60)
    for pr in cmp.problems:
        costs = {r.backend: r.cost for r in pr.rows}
        assert costs["fast-downward-opt"] == costs["symk-opt"] == pr.best_cost
        for r in pr.rows:
            assert _replays(pr.domain, pr.problem, r.plan.actions)
    assert [s.solved for s in cmp.summary] == [2, 2, 2] and cmp.disagreements == []
    assert cmp.optimal_agreement() == (2, 2)
