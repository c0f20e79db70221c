"""planshape: plan-based reward shaping for reinforcement learning."""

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
from planshape.potentials import PlanPotential, Potential, WeightedSum
from planshape.wrappers.abstraction import Abstraction, from_info

__version__ = "0.1.0"

__all__ = [
    "Abstraction",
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
]
