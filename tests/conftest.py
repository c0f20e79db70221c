import pytest

from paths import FIG5, FLAGS_DOMAIN, FLAGS_PROBLEM


@pytest.fixture(scope="session")
def flags_task():
    from planshape import load_task

    return load_task(FLAGS_DOMAIN, FLAGS_PROBLEM)


@pytest.fixture(scope="session")
def fig5_plan(flags_task):
    from planshape import read_plan

    return read_plan(flags_task, FIG5)
