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
