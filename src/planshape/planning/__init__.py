"""PDDL and planners: reading tasks, planner backends, plans and trajectories."""

from planshape.planning.backends import Backend, PlannerInfo, get_backend, planners, register_backend, solve
from planshape.planning.plan import Plan, execute, make_plan, trajectory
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
    "solve",
    "trajectory",
]
