import pytest

from paths import FIG5
from planshape import PlanFileError, PlanValidationError, read_plan, solve
from planshape.errors import UnknownActionError
from planshape.planning.plan import make_plan


def _plan(tmp_path, text, name="p.plan"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_fig5_trajectory(flags_task, fig5_plan):
    assert fig5_plan.length == 16
    assert len(fig5_plan.states) == 17
    assert fig5_plan.states[0] == flags_task.init_abstract
    assert flags_task.goal <= fig5_plan.states[-1]


def test_case_comments_cost_and_step_numbers(flags_task, tmp_path):
    lines = FIG5.read_text().splitlines()
    actions = [ln for ln in lines if ln.startswith("(")]
    text = "; a comment\n" + "\n".join(f"{i}: {a.upper()} [1]" for i, a in enumerate(actions)) + "\n; cost = 16\n"
    assert read_plan(flags_task, _plan(tmp_path, text)).actions == read_plan(flags_task, FIG5).actions


def test_solve_file_backend(flags_task):
    assert solve(flags_task, "file", plan_file=FIG5).length == 16


def test_inapplicable_step_is_reported(flags_task, tmp_path):
    text = "(move halla hallb)\n(take flaga rooma)\n"
    with pytest.raises(PlanValidationError) as info:
        read_plan(flags_task, _plan(tmp_path, text))
    assert info.value.step == 2
    assert "robot-in(rooma)" in info.value.atoms
    assert "step 2" in str(info.value) and "line 2" in str(info.value)
    assert type(info.value) is PlanValidationError  # the file is readable; its plan is wrong


def test_goal_not_reached_is_reported(flags_task, tmp_path):
    with pytest.raises(PlanValidationError) as info:
        read_plan(flags_task, _plan(tmp_path, "(move halla roomd)\n(take flagd roomd)\n"))
    assert info.value.step is None
    assert "taken(flaga)" in info.value.atoms
    assert "without reaching the goal" in str(info.value)


def test_unknown_action(flags_task, tmp_path):
    with pytest.raises(PlanFileError, match="did you mean 'move'"):
        read_plan(flags_task, _plan(tmp_path, "(mvoe halla hallb)\n"))
    with pytest.raises(PlanFileError, match="no such ground action"):
        read_plan(flags_task, _plan(tmp_path, "(move halla roomc)\n"))


@pytest.mark.parametrize("action", ["mvoe(halla,hallb)", "move(halla,roomc)"])
def test_unknown_action_has_its_own_type(flags_task, action):
    # The type is set where the action is looked up, so read_plan need not read the message.
    with pytest.raises(UnknownActionError) as info:
        make_plan(flags_task, [action], backend="test", status="satisficing", wall_time=0.0)
    assert isinstance(info.value, PlanValidationError) and not isinstance(info.value, PlanFileError)
    assert info.value.step == 1


def test_unknown_action_in_a_file_is_a_file_error_with_its_line(flags_task, tmp_path):
    # An unknown action on line 3 of the file, after two good steps.
    with pytest.raises(PlanFileError) as info:
        read_plan(flags_task, _plan(tmp_path, "(move halla hallb)\n(move hallb roomc)\n(fly roomc roome)\n"))
    assert info.value.step == 3 and "line 3" in str(info.value)
    assert "the task has no action 'fly'" in str(info.value)


def test_goal_not_reached_is_not_a_file_error(flags_task, tmp_path):
    with pytest.raises(PlanValidationError) as info:
        read_plan(flags_task, _plan(tmp_path, "(move halla roomd)\n"))
    assert type(info.value) is PlanValidationError


def test_syntax_error_has_position(flags_task, tmp_path):
    with pytest.raises(PlanFileError, match=r"p\.plan:2:\d+"):
        read_plan(flags_task, _plan(tmp_path, "(move halla hallb)\n(move hallb roomc\n"))
    with pytest.raises(PlanFileError, match=r"q\.plan:1:1: unexpected"):
        read_plan(flags_task, _plan(tmp_path, ")\n", name="q.plan"))


def test_empty_and_missing_files(flags_task, tmp_path):
    with pytest.raises(PlanFileError, match="no actions"):
        read_plan(flags_task, _plan(tmp_path, "; nothing\n"))
    with pytest.raises(PlanFileError, match="not found"):
        read_plan(flags_task, tmp_path / "none.plan")


def test_declared_cost_must_match(flags_task, tmp_path):
    text = FIG5.read_text().replace("; cost = 16", "; cost = 15")
    with pytest.raises(PlanFileError, match="declares cost = 15"):
        read_plan(flags_task, _plan(tmp_path, text))


def test_ipc_round_trip(flags_task, fig5_plan, tmp_path):
    again = read_plan(flags_task, _plan(tmp_path, fig5_plan.to_ipc()))
    assert again.actions == fig5_plan.actions


@pytest.mark.parametrize("line", ["; cost = abc", "; cost =", "; COST = nan", "; cost = inf", "; cost = -3"])
def test_a_cost_line_that_is_not_a_number_is_an_error(flags_task, tmp_path, line):
    # Before, "; cost = abc" matched only the comment rule and was ignored.
    with pytest.raises(PlanFileError) as info:
        read_plan(flags_task, _plan(tmp_path, FIG5.read_text() + "\n" + line + "\n"))
    assert "cannot read cost" in str(info.value) and ":" in str(info.value)


def test_a_cost_line_with_a_unit_note_is_read(flags_task, tmp_path):
    plan = read_plan(flags_task, _plan(tmp_path, FIG5.read_text() + "\n; cost = 16 (unit cost)\n"))
    assert plan.cost == 16 and flags_task.goal <= plan.states[-1]
