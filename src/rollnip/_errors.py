"""Errors that rollnip reports to a user.

Every error a user can cause (bad input, a case that does not converge, an
unreadable file) is a :class:`RollnipError`; the CLI prints its one-line
message and exits with code 2, never a traceback.
"""

from __future__ import annotations


class RollnipError(Exception):
    """Base class of every error rollnip reports to a user."""


class InputError(RollnipError, ValueError):
    """A parameter or input file is not acceptable.

    ``parameter`` names the offending input, so the message can say what to change.
    """

    def __init__(self, parameter: str, message: str) -> None:
        self.parameter = parameter
        super().__init__(f"{parameter}: {message}")


class ConvergenceError(RollnipError, RuntimeError):
    """Newton's method or continuation did not converge.

    ``last_converged`` holds the last parameter value that did converge (or None).
    """

    def __init__(self, message: str, last_converged: float | None = None) -> None:
        self.last_converged = last_converged
        super().__init__(message)


class StoreError(RollnipError, OSError):
    """A results file or study store is missing, corrupt or inconsistent."""
