"""planshape: plan-based reward shaping for reinforcement learning."""

# Importing planshape registers the flag-maze ids with gymnasium ("planshape/FlagMaze-v0", ...).
from planshape import envs
from planshape.atoms import canonical, canonical_set
from planshape.errors import (
    AbstractionError,
    ConfigurationError,
    PDDLError,
    PlanFileError,
    PlannerNotInstalledError,
    PlannerTimeoutError,
    PlanningError,
    PlanshapeError,
    PlanValidationError,
    StateLimitError,
    UnknownPlannerError,
    UnsolvableError,
    UnsupportedPDDLError,
)
from planshape.planning import (
    GroundAction,
    Plan,
    Task,
    execute,
    get_backend,
    load_task,
    planners,
    read_plan,
    register_backend,
    solve,
    trajectory,
)
from planshape.potentials import POTENTIALS, PlanPotential, Potential, WeightedSum, build_potential
from planshape.wrappers import Abstraction, ShapeReward, from_info, shape_env

__version__ = "0.1.0"

__all__ = [
    "POTENTIALS",
    "Abstraction",
    "ShapeReward",
    "build_potential",
    "shape_env",
    "GroundAction",
    "Plan",
    "PlanPotential",
    "Potential",
    "Task",
    "WeightedSum",
    "canonical",
    "canonical_set",
    "execute",
    "from_info",
    "get_backend",
    "load_task",
    "planners",
    "read_plan",
    "register_backend",
    "solve",
    "trajectory",
    "AbstractionError",
    "ConfigurationError",
    "PDDLError",
    "PlanFileError",
    "PlanValidationError",
    "PlannerNotInstalledError",
    "PlannerTimeoutError",
    "PlanningError",
    "PlanshapeError",
    "StateLimitError",
    "UnknownPlannerError",
    "UnsolvableError",
    "UnsupportedPDDLError",
    "__version__",
    "envs",
]
