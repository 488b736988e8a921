"""rollnip.numerics: the physics-free solver cores shared by every model.

* :mod:`.newton`: :func:`newton` (damped Newton with a checked linear solve, a record
  of every iteration) and :func:`convergence_orders`.
* :mod:`.continuation`: :func:`continuation` (natural steps to requested values,
  pseudo-arclength through folds, landing on each value, cut-back on failure).

They take plain callables ``residual(y)``, ``jacobian(y)`` (or ``F(y, lam)``...) and
return records; they know nothing about nips.
"""

from __future__ import annotations

from .continuation import (
    ContinuationOptions,
    ContinuationPoint,
    ContinuationResult,
    continuation,
)
from .newton import NewtonOptions, NewtonResult, convergence_orders, default_linear_solver, newton

__all__ = ["ContinuationOptions", "ContinuationPoint", "ContinuationResult", "NewtonOptions",
           "NewtonResult", "continuation", "convergence_orders", "default_linear_solver",
           "newton"]
