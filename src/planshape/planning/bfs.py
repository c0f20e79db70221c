"""The ``bfs`` backend: breadth-first search over planshape's own grounding of the task.

It searches the :class:`~planshape.planning.task.Task` that :func:`~planshape.planning.readers.load_task`
already ground (the actions reachable in the delete relaxation, whichever reader read the files), so it
reads no file and grounds nothing again. Its time-out covers all it does (encoding the task on bitsets
and the search), and the plan reports the two phases separately in ``Plan.timings``.

It replaces ``tarski-bfs``, which re-read the files with tarski and ground them naively only to keep the
actions planshape's grounding already had: that grounding could only remove actions, it failed on tasks
tarski cannot ground (logistics read by UP), overran its time-out (it was not under it) and its time
was reported as search time. ``tarski-bfs`` stays as a deprecated alias of ``bfs``.
"""

from __future__ import annotations

import time

from planshape.errors import PlannerTimeoutError
from planshape.planning.plan import OPTIMAL, SATISFICING, Plan, make_plan
from planshape.planning.search import breadth_first_plan, encode_task
from planshape.planning.task import Task


def bfs_solve(task: Task, timeout: float | None, options: dict) -> Plan:
    """Solve ``task`` by breadth-first search; optimal in plan length (in cost on unit-cost tasks only).

    Args:
        task: the ground task.
        timeout: seconds for everything this backend does, or ``None``.
        options: ``backend``, the name the plan is labelled with.

    Raises:
        PlannerTimeoutError: ``timeout`` seconds passed while encoding or searching.
        UnsolvableError: no reachable state satisfies the goal (an exhaustive search: a proof).
        StateLimitError: never here (no state limit is set).
    """
    start = time.perf_counter()
    bt = encode_task(task, timeout=timeout)
    encoded = time.perf_counter()
    remaining = None
    if timeout is not None:
        remaining = timeout - (encoded - start)
        if remaining <= 0:
            raise PlannerTimeoutError(
                f"bfs used its {timeout:g} s encoding {task.name} ({len(task.actions)} ground actions); "
                "raise the timeout or use fast-downward"
            )
    try:
        steps = breadth_first_plan(bt, timeout=remaining)
    except PlannerTimeoutError as exc:
        raise PlannerTimeoutError(
            f"bfs found no plan for {task.name} within {timeout:g} s ({encoded - start:.2f} s encoding the task, "
            f"the rest searching: {exc})"
        ) from None
    searched = time.perf_counter()
    # Breadth-first search minimises the number of steps: the cost only where every action costs the same.
    status = SATISFICING if task.uses_costs else OPTIMAL
    return make_plan(task, [bt.actions[k] for k in steps], backend=options.get("backend", "bfs"), status=status,
                     wall_time=searched - start, timings={"encoding": encoded - start, "search": searched - encoded})
