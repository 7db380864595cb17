"""Exception hierarchy.

Every error a user can cause with their input derives from :class:`DynarmError`. The CLI has one
error boundary that prints ``str(error)`` as a single line on stderr and exits non-zero; any other
exception is a bug and keeps its traceback.
"""

from __future__ import annotations


class DynarmError(Exception):
    """Base class of all user-facing dynarm errors; the message is one line."""

    exit_code: int = 2


class ScenarioError(DynarmError):
    """A scenario file is missing, malformed, or has an invalid key or value."""


class RobotModelError(DynarmError):
    """A robot description (URDF or rotor data file) is missing or inconsistent."""


class SolverNotAvailableError(DynarmError):
    """The requested QP backend is unknown or not installed."""


class UnreachableTargetError(DynarmError):
    """Inverse kinematics found no joint configuration reaching the end-effector target."""


class InfeasibleIDError(DynarmError):
    """No joint torque and thrust within the limits realises the desired motion."""


class LogFormatError(DynarmError):
    """A log file is missing, truncated, corrupt, or lacks a required channel."""


class SimulationDivergedError(DynarmError):
    """The closed-loop simulation diverged (non-finite state, joint limits blown, ID failing)."""


class ResourceError(DynarmError):
    """dynarm's own shipped data files are missing: a broken installation."""


class OutputExistsError(DynarmError):
    """A file dynarm was asked to write already exists and may not be replaced."""


class OutputPathError(DynarmError):
    """An output path (``-o`` or a default) cannot be written as asked; checked before any work.

    Attributes:
        path: the output path as given.
        problem: what is wrong with it.
        allowed: what would be accepted.
    """

    def __init__(self, path: object, problem: str, allowed: str) -> None:
        self.path = str(path)
        self.problem = problem
        self.allowed = allowed
        super().__init__(f"{self.path}: {problem} (allowed: {allowed})")


class OutputWriteError(DynarmError):
    """Writing an output file failed (disk full, read-only file system...); nothing was kept.

    Attributes:
        path: the file that was being written.
        reason: the operating system's reason (``strerror`` and errno name).
    """

    def __init__(self, path: object, reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.path}: cannot be written: {reason}; nothing was written to it")


class RunTooLargeError(ScenarioError):
    """A run's estimated memory exceeds the scenario's ``limits.max_memory_mib``; nothing was run."""


class FlightInfeasibleError(InfeasibleIDError):
    """No (q̈, τ, f) within the torque, thrust and gimbal limits meets the floating-base dynamics
    and the hard tasks (whole-body flight ID)."""


class FlightSolverError(DynarmError):
    """The flight ID's QP backend stopped without a solution for another reason (iterations,
    numerical trouble)."""
