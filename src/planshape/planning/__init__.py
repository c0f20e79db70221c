"""PDDL and planners: reading tasks, planner backends, plans and trajectories."""

from planshape.planning.backends import (
    Backend,
    PlannerInfo,
    get_backend,
    planners,
    register_backend,
    register_up_engine,
    solve,
    unregister_backend,
)
from planshape.planning.plan import Plan, execute, make_plan, trajectory, validate_plan
from planshape.planning.plan_file import read_plan
from planshape.planning.readers import load_task
from planshape.planning.task import GroundAction, LiftedTask, Task

__all__ = [
    "Backend",
    "GroundAction",
    "LiftedTask",
    "Plan",
    "PlannerInfo",
    "Task",
    "execute",
    "get_backend",
    "load_task",
    "make_plan",
    "planners",
    "read_plan",
    "register_backend",
    "register_up_engine",
    "solve",
    "trajectory",
    "unregister_backend",
    "validate_plan",
]
