"""rollnip.numerics: the physics-free solver cores shared by every model.

* :mod:`.newton`: :func:`newton` (damped Newton with a checked linear solve, a record
  of every iteration; optional chord steps on the last factorisation, handed between
  calls by a :class:`FactorReuse`) and :func:`convergence_orders`.
* :mod:`.continuation`: :func:`continuation` (natural steps to requested values,
  pseudo-arclength through folds, landing on each value, cut-back on failure);
* :mod:`.linear`: the checked sparse direct solves (PARDISO or SuperLU);
* :mod:`.threads`: how many cores one solve takes (two alone, one side by side).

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
from .newton import (
    FactorReuse,
    NewtonOptions,
    NewtonResult,
    convergence_orders,
    default_linear_solver,
    factorize,
    newton,
)

__all__ = ["ContinuationOptions", "ContinuationPoint", "ContinuationResult", "FactorReuse",
           "NewtonOptions", "NewtonResult", "continuation", "convergence_orders",
           "default_linear_solver", "factorize", "newton"]
