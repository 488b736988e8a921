"""The FEM models' linear solvers: re-exported from :mod:`rollnip.numerics.linear`.

One module owns factorisation, ordering, bordered systems and the residual check
after every solve (:class:`~rollnip.numerics.linear.LinearSolver`); the liquid
(:func:`rollnip.fem.solve_flow`), the rolling cover
(:func:`rollnip.cover.solve_rolling_cover`) and the coupled nip
(:meth:`rollnip.ehl.CoupledNipProblem.linear_solver`) all use it. These names stay
importable from ``rollnip.fem`` for scripts.
"""

from __future__ import annotations

from ..numerics.linear import (
    SOLVERS,
    Factor,
    LinearSolver,
    factorizer,
    make_linear_solver,
    vector_norm,
)

__all__ = ["SOLVERS", "Factor", "LinearSolver", "factorizer", "make_linear_solver",
           "vector_norm"]
