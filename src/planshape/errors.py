"""The exceptions of planshape, all under one root, :class:`PlanshapeError`.

Each error says what went wrong in the user's terms and what to do about it, so that
callers never need to read a traceback from inside a dependency.
"""

from __future__ import annotations


class PlanshapeError(Exception):
    """Root of every error planshape raises on purpose."""


class PDDLError(PlanshapeError):
    """A PDDL file is malformed, or refers to an undefined object, type or predicate.

    Attributes:
        path: the file at fault (``None`` when it cannot be told).
        line: 1-based line, or ``None``.
        column: 1-based column, or ``None``.
    """

    def __init__(
        self,
        message: str,
        *,
        path: str | None = None,
        line: int | None = None,
        column: int | None = None,
    ) -> None:
        self.path = path
        self.line = line
        self.column = column
        self.reason = message
        where = ""
        if path is not None:
            where = str(path)
            if line is not None:
                where += f":{line}"
                if column is not None:
                    where += f":{column}"
            where += ": "
        super().__init__(where + message)


class UnsupportedPDDLError(PDDLError):
    """The file is valid PDDL but uses a feature planshape's STRIPS core does not handle."""


class PlanningError(PlanshapeError):
    """Root of the errors a planner backend can report."""


class UnsolvableError(PlanningError):
    """The planner proved that no plan reaches the goal."""


class NoPlanFoundError(PlanningError):
    """The planner stopped without a plan but without proving that none exists (an incomplete search)."""


class PlannerTimeoutError(PlanningError):
    """The planner ran out of time before it found a plan."""


class PlannerNotInstalledError(PlanningError):
    """The requested planner backend is not installed here."""


class UnknownPlannerError(PlanningError):
    """No backend of that name is registered."""


class PlannerUnsupportedError(PlanningError):
    """The planner does not support a feature the task uses (the message names the features)."""


class BackendNameError(PlanshapeError, ValueError):
    """A backend name is already registered (pass ``replace=True`` to replace it) or is not a usable name."""


class PlanValidationError(PlanningError):
    """A plan (usually a plan file) does not execute from the initial state to the goal.

    Attributes:
        step: 1-based index of the failing action, or ``None`` when the goal failed.
        atoms: the precondition or goal atoms that do not hold.
    """

    def __init__(self, message: str, *, step: int | None = None, atoms: tuple[str, ...] = ()) -> None:
        self.step = step
        self.atoms = atoms
        super().__init__(message)


class ValidatorDisagreementError(PlanValidationError):
    """planshape's replay and unified-planning's plan validator disagree on a plan (a bug in one of them).

    Raised instead of returning the plan: neither answer can be trusted then.
    """


class UnknownActionError(PlanValidationError):
    """A plan names an action the task does not have: an unknown action schema, or arguments no ground action has."""


class PlanFileError(PlanValidationError):
    """A plan file cannot be read: a syntax error or an action the task does not know."""


class AbstractionError(PlanshapeError):
    """An abstraction reported an atom whose predicate or objects the task does not know."""


class StateLimitError(PlanshapeError):
    """A search or an enumeration of abstract states would pass its configured state limit.

    Raised by the abstract-MDP potentials (``max_states``) and by the ``bfs`` backend's breadth-first
    search; it is neither a proof of unsolvability nor a time-out.
    """


class ConfigurationError(PlanshapeError, ValueError):
    """An argument has a value planshape cannot use (the message shows the value received)."""


class MissingDependencyError(PlanshapeError, ImportError):
    """An optional dependency is not installed (the message names the extra to install, e.g. ``planshape[envs]``)."""


class OutputPathError(PlanshapeError):
    """An output cannot be written where it was asked: not a regular file or a new path."""


class OutputLockedError(PlanshapeError):
    """Another process holds the lock of an output folder (the message names its pid and start time)."""


class MemoryLimitError(PlanshapeError):
    """A run set would need more memory than the machine has available (the message shows both)."""


class ExecutorError(PlanshapeError):
    """An executor cannot run tasks: e.g. the Ray cluster named by ``--address`` cannot be reached."""


class JobsFailedError(PlanshapeError):
    """Some runs of a run set raised; the others completed and are kept (the message names the failed ones).

    Attributes:
        failures: ``(job name, exception)`` of each failed run, e.g. ``("fig3/plan/run0", ValueError(...))``.
    """

    def __init__(self, message: str, failures: list[tuple[str, BaseException]] | None = None) -> None:
        super().__init__(message)
        self.failures = list(failures or [])
