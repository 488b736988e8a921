"""A stand-in for a PARDISO solver whose solves miss the tolerance (no MKL needed)."""

from __future__ import annotations

from typing import Any

from rollnip.numerics.linear import LinearSolver


def pardiso_off_by_ten_percent(permutation: Any = None) -> LinearSolver:
    """A solver that looks like PARDISO's to ``factor()`` and whose raw solves are 10%
    off (SuperLU's answer times 0.9), so that its checked solves hand over to SuperLU."""
    solver = LinearSolver("superlu", permutation=permutation)
    solver.backend = "pardiso"  # what a PARDISO solver looks like to factor()

    def off_by_ten_percent(m: Any) -> Any:
        true = LinearSolver("superlu").factor(m)
        return lambda rhs: 0.9 * true(rhs)

    solver._factor = off_by_ten_percent  # type: ignore[assignment]
    return solver
