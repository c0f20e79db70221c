import pytest

from corridor_env import DOMAIN, PROBLEM


@pytest.fixture(scope="session")
def corridor_files(tmp_path_factory):
    """The corridor task's PDDL, written once."""
    d = tmp_path_factory.mktemp("corridor")
    (d / "domain.pddl").write_text(DOMAIN)
    (d / "problem.pddl").write_text(PROBLEM)
    return d / "domain.pddl", d / "problem.pddl"


@pytest.fixture(scope="session")
def corridor_task(corridor_files):
    from planshape import load_task

    return load_task(*corridor_files)
