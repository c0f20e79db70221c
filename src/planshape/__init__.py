"""planshape: plan-based reward shaping for reinforcement learning."""

# Importing planshape registers the flag-maze ids with gymnasium ("planshape/FlagMaze-v0", ...).
from planshape import envs
from planshape.atoms import canonical, canonical_set
from planshape.errors import (
    AbstractionError,
    BackendNameError,
    ConfigurationError,
    ExecutorError,
    JobsFailedError,
    MemoryLimitError,
    NoPlanFoundError,
    OutputLockedError,
    OutputPathError,
    PDDLError,
    PlanFileError,
    PlannerNotInstalledError,
    PlannerTimeoutError,
    PlannerUnsupportedError,
    PlanningError,
    PlanshapeError,
    PlanValidationError,
    StateLimitError,
    UnknownActionError,
    UnknownPlannerError,
    UnsolvableError,
    UnsupportedPDDLError,
    ValidatorDisagreementError,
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
    register_up_engine,
    solve,
    trajectory,
    unregister_backend,
    validate_plan,
)
from planshape.planning.readers import ProblemSpec
from planshape.planning.revision import Revision, RevisionEvent
from planshape.potentials import (
    POTENTIALS,
    EpisodePotential,
    GoalCountPotential,
    MDPPathPotential,
    MDPPotential,
    MDPReturnPotential,
    MDPVIPotential,
    PlanPotential,
    Potential,
    WeightedSum,
    build_potential,
)
from planshape.wrappers import (
    Abstraction,
    EnvRewardError,
    PreparedShaping,
    ResetNeededError,
    ShapeReward,
    check_abstraction,
    from_info,
    prepare_shaping,
    shape_env,
)


def _version() -> str:
    # One source of truth: the version pyproject.toml gives the installed distribution.
    from importlib import metadata

    try:
        return metadata.version("planshape")
    except metadata.PackageNotFoundError:  # a source tree on sys.path without an install
        return "0+unknown"


__version__ = _version()

__all__ = [
    "POTENTIALS",
    "Abstraction",
    "ShapeReward",
    "build_potential",
    "shape_env",
    "check_abstraction",
    "prepare_shaping",
    "PreparedShaping",
    "EpisodePotential",
    "ProblemSpec",
    "Revision",
    "RevisionEvent",
    "GoalCountPotential",
    "GroundAction",
    "MDPPathPotential",
    "MDPPotential",
    "MDPReturnPotential",
    "MDPVIPotential",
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
    "register_up_engine",
    "solve",
    "trajectory",
    "unregister_backend",
    "validate_plan",
    "AbstractionError",
    "BackendNameError",
    "ConfigurationError",
    "EnvRewardError",
    "ExecutorError",
    "JobsFailedError",
    "MemoryLimitError",
    "NoPlanFoundError",
    "OutputLockedError",
    "OutputPathError",
    "PDDLError",
    "PlanFileError",
    "PlanValidationError",
    "PlannerNotInstalledError",
    "PlannerTimeoutError",
    "PlannerUnsupportedError",
    "PlanningError",
    "PlanshapeError",
    "ResetNeededError",
    "StateLimitError",
    "UnknownActionError",
    "UnknownPlannerError",
    "UnsolvableError",
    "UnsupportedPDDLError",
    "ValidatorDisagreementError",
    "__version__",
    "envs",
]
