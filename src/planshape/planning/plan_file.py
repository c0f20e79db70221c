"""Reading IPC plan files with a lark grammar, and validating them against a task.

Accepted format: one ``(action arg ...)`` per line (several per line are fine too),
``;`` comments anywhere, optional ``; cost = N`` lines, names in any case, and the
``0: (action ...) [1]`` form some planners write (step numbers and durations are ignored).
"""

from __future__ import annotations

import math
import time
from functools import lru_cache
from pathlib import Path

from planshape.errors import PlanFileError, PlanValidationError, UnknownActionError
from planshape.planning.plan import Plan, make_plan
from planshape.planning.task import Task

_GRAMMAR = r"""
start: item*
?item: action | COST | COMMENT | STEP | DURATION
action: "(" NAME NAME* ")"
COST.2: /;[ \t]*cost[ \t]*=[^\n]*/i
COMMENT: /;[^\n]*/
STEP: /[0-9.]+[ \t]*:/
DURATION: /\[[0-9.eE+-]*\]/
NAME: /[^\s();\[\]:]+/
%ignore /\s+/
"""


@lru_cache(maxsize=1)
def _parser():
    from lark import Lark

    return Lark(_GRAMMAR, parser="lalr", propagate_positions=True)


def parse_plan_text(text: str, *, path: str = "<plan>") -> tuple[list[tuple[str, tuple[str, ...], int]], float | None]:
    """Parse plan text into ``(action, args, line)`` triples and the declared cost (if any).

    Raises:
        PlanFileError: a syntax error, with file, line and column.
    """
    from lark import Token
    from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

    try:
        tree = _parser().parse(text)
    except UnexpectedInput as exc:
        line, column = getattr(exc, "line", None), getattr(exc, "column", None)
        if isinstance(exc, UnexpectedEOF):
            what = "the file ends inside an action: expected ')'"
        elif isinstance(exc, UnexpectedCharacters):
            what = f"unexpected character {text[exc.pos_in_stream]!r}: expected '(' action ')' or a ; comment"
        elif isinstance(exc, UnexpectedToken):
            tok = exc.token
            if tok.type == "$END":
                what = "the file ends inside an action: expected ')'"
            else:
                what = f"unexpected {tok.value!r}: expected " + (
                    "an action name" if tok.type in ("RPAR",) else "'(' action ')' or a ; comment"
                )
        else:
            what = str(exc)
        where = f"{path}:{line}:{column}: " if line not in (None, -1) else f"{path}: "
        raise PlanFileError(where + what) from None
    actions: list[tuple[str, tuple[str, ...], int]] = []
    cost: float | None = None
    for item in tree.children:
        if isinstance(item, Token):
            if item.type == "COST":
                # "; cost = 12 (unit cost)" is what planners write: the first word is the number.
                words = item.value.split("=", 1)[1].split()
                value = words[0] if words else ""
                try:
                    cost = float(value)
                except ValueError:
                    cost = math.nan
                if not math.isfinite(cost) or cost < 0:
                    raise PlanFileError(
                        f"{path}:{item.line}:{item.column}: cannot read cost {value!r}: a '; cost = N' line "
                        "needs a finite number >= 0 (write the comment without '=' if it is not a cost)"
                    )
            continue
        names = [str(t).lower() for t in item.children]
        actions.append((names[0], tuple(names[1:]), item.meta.line))
    return actions, cost


def read_plan(task: Task, path: str | Path) -> Plan:
    """Read a plan file and validate it step by step against ``task``.

    Raises:
        PlanFileError: the file cannot be read or parsed, or names an action the task lacks.
        PlanValidationError: an action is inapplicable at its step (with the failing
            preconditions) or the goal does not hold at the end (with the unmet goal atoms).
    """
    from planshape.resources import resolve

    path = str(resolve(path))
    start = time.perf_counter()
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise PlanFileError(f"{path}: plan file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise PlanFileError(f"{path}: cannot read plan file: {exc}") from None
    steps, declared = parse_plan_text(text, path=path)
    if not steps:
        raise PlanFileError(f"{path}: the plan file holds no actions")
    names = [(name, *args) for name, args, _ in steps]
    try:
        plan = make_plan(task, names, backend="file", status="satisficing", wall_time=0.0)
    except PlanValidationError as exc:
        line = f" (line {steps[exc.step - 1][2]})" if exc.step is not None else ""
        # An action the task does not know is a fault of the file; an inapplicable step or an unmet goal is not.
        cls = PlanFileError if isinstance(exc, UnknownActionError) else type(exc)
        raise cls(f"{path}{line}: {exc}", step=exc.step, atoms=exc.atoms) from None
    if declared is not None and abs(declared - plan.cost) > 1e-9:
        raise PlanFileError(
            f"{path}: the file declares cost = {declared:g} but its actions cost {plan.cost:g} in this task"
        )
    return Plan(
        actions=plan.actions,
        cost=plan.cost,
        backend="file",
        status="satisficing",
        wall_time=time.perf_counter() - start,
        states=plan.states,
    )
