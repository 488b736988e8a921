"""Newton's method on plain callables, shared by every rollnip model.

Solves ``F(x) = 0`` given a residual ``F`` and its Jacobian ``J = dF/dx``
(dense array or scipy sparse matrix). Each iteration solves ``J dx = -F``
with a pluggable linear solver, then takes the largest step
``x + t dx`` (t = 1, 1/2, 1/4, ...) that

* keeps the state admissible (``admissible(x)`` is True, e.g. the film
  thickness stays positive, no mesh element inverts), and
* when ``line_search`` is on, does not increase the residual norm
  (a plain backtracking rule; near the root t = 1 is always accepted, so
  the quadratic rate is kept).

Convergence: ``||F|| <= atol + rtol * ||F(x0)||``, or a Newton step with
``||dx|| <= step_tol * (1 + ||x||)`` (the update has reached round-off; taken
whether or not it still lowers the residual).
The result records every residual and step norm and where the time went.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .._errors import InputError

Array = np.ndarray
Residual = Callable[[Array], Array]
Jacobian = Callable[[Array], Any]
LinearSolver = Callable[[Any, Array], Array]


@dataclass(frozen=True)
class NewtonOptions:
    """Options of :func:`newton` (one place for them, shared by every model)."""

    atol: float = 1e-10
    rtol: float = 1e-12
    step_tol: float = 1e-13
    max_iterations: int = 40
    line_search: bool = True
    min_damping: float = 2.0**-12

    def __post_init__(self) -> None:
        for name in ("atol", "rtol", "step_tol"):
            if not getattr(self, name) >= 0.0:
                raise InputError(name, f"must be >= 0, got {getattr(self, name)}")
        if self.max_iterations < 1:
            raise InputError("max_iterations", f"must be >= 1, got {self.max_iterations}")
        if not 0.0 < self.min_damping <= 1.0:
            raise InputError("min_damping", f"must be in (0, 1], got {self.min_damping}")


@dataclass(frozen=True)
class NewtonResult:
    """What :func:`newton` found, with its history."""

    x: Array
    converged: bool
    iterations: int
    residual_norms: tuple[float, ...]
    step_norms: tuple[float, ...]
    damping: tuple[float, ...]
    message: str
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def residual_norm(self) -> float:
        return self.residual_norms[-1]


def default_linear_solver(jac: Any, rhs: Array) -> Array:
    """Solve ``jac x = rhs``: SuperLU for sparse matrices, LAPACK for dense ones."""
    if sp.issparse(jac):
        return np.asarray(spla.spsolve(sp.csc_matrix(jac), rhs))
    return np.linalg.solve(np.asarray(jac), rhs)


def newton(
    residual: Residual,
    jacobian: Jacobian,
    x0: Array,
    options: NewtonOptions | None = None,
    *,
    linear_solver: LinearSolver = default_linear_solver,
    admissible: Callable[[Array], bool] | None = None,
    norm: Callable[[Array], float] | None = None,
    residual_and_jacobian: Callable[[Array], tuple[Array, Any]] | None = None,
) -> NewtonResult:
    """Solve ``residual(x) = 0`` from ``x0`` by damped Newton iterations.

    ``admissible(x)`` may reject trial states (the step is halved); a state
    whose residual is not finite is rejected the same way. Never raises on
    non-convergence: the result says ``converged=False`` with a message.
    ``residual_and_jacobian(x)``, if given, evaluates both at once (automatic
    differentiation produces them together); it is used at every trial point and
    the Jacobian of the accepted point is kept for the next iteration, so each
    accepted step costs one evaluation instead of two.
    """
    opts = options or NewtonOptions()
    norm = norm or (lambda v: float(np.linalg.norm(v)))
    timings = {"residual": 0.0, "jacobian": 0.0, "solve": 0.0}

    kept: list[Any] = [None]  # the Jacobian at the current point, when evaluated with r

    def timed_residual(x: Array) -> Array:
        t0 = time.perf_counter()
        if residual_and_jacobian is not None:
            r, kept[0] = residual_and_jacobian(x)
            r = np.asarray(r, dtype=float)
        else:
            r = np.asarray(residual(x), dtype=float)
        timings["residual"] += time.perf_counter() - t0
        return r

    x = np.array(x0, dtype=float)
    if admissible is not None and not admissible(x):
        return NewtonResult(x, False, 0, (float("nan"),), (), (), "initial guess is not admissible",
                            timings)
    r = timed_residual(x)
    rnorm = norm(r)
    res_norms = [rnorm]
    step_norms: list[float] = []
    damping: list[float] = []
    if not np.isfinite(rnorm):
        return NewtonResult(x, False, 0, tuple(res_norms), (), (), "residual is not finite at x0",
                            timings)
    target = opts.atol + opts.rtol * rnorm
    if rnorm <= opts.atol:
        return NewtonResult(x, True, 0, tuple(res_norms), (), (), "converged", timings)

    for it in range(1, opts.max_iterations + 1):
        t0 = time.perf_counter()
        jac = kept[0] if kept[0] is not None else jacobian(x)
        kept[0] = None
        t1 = time.perf_counter()
        try:
            dx = np.asarray(linear_solver(jac, -r), dtype=float)
        except (RuntimeError, np.linalg.LinAlgError, ValueError) as exc:
            timings["jacobian"] += t1 - t0
            return NewtonResult(x, False, it - 1, tuple(res_norms), tuple(step_norms),
                                tuple(damping), f"linear solve failed: {exc}", timings)
        t2 = time.perf_counter()
        timings["jacobian"] += t1 - t0
        timings["solve"] += t2 - t1
        if not np.all(np.isfinite(dx)):
            return NewtonResult(x, False, it - 1, tuple(res_norms), tuple(step_norms),
                                tuple(damping), "singular Jacobian (non-finite Newton step)",
                                timings)
        t = 1.0
        if norm(dx) <= opts.step_tol * (1.0 + norm(x)):
            # the update is at round-off level: take it and stop (the residual may no
            # longer decrease monotonically there)
            x_try = x + dx
            r_try = timed_residual(x_try)
            n_try = norm(r_try)
            if np.isfinite(n_try) and (admissible is None or admissible(x_try)):
                res_norms.append(n_try)
                step_norms.append(norm(dx))
                damping.append(1.0)
                return NewtonResult(x_try, True, it, tuple(res_norms), tuple(step_norms),
                                    tuple(damping), "converged (step below tolerance)", timings)
        while True:
            x_try = x + t * dx
            ok = admissible is None or admissible(x_try)
            if ok:
                r_try = timed_residual(x_try)
                n_try = norm(r_try)
                ok = bool(np.isfinite(n_try)) and (not opts.line_search or n_try < rnorm
                                                  or n_try <= target)
            if ok:
                break
            t *= 0.5
            if t < opts.min_damping:
                return NewtonResult(x, False, it - 1, tuple(res_norms), tuple(step_norms),
                                    tuple(damping),
                                    "line search failed: no admissible step reduces the residual",
                                    timings)
        x, r, rnorm = x_try, r_try, n_try
        dnorm = t * norm(dx)
        res_norms.append(rnorm)
        step_norms.append(dnorm)
        damping.append(t)
        if rnorm <= target:
            return NewtonResult(x, True, it, tuple(res_norms), tuple(step_norms), tuple(damping),
                                "converged", timings)
    return NewtonResult(x, False, opts.max_iterations, tuple(res_norms), tuple(step_norms),
                        tuple(damping), f"no convergence in {opts.max_iterations} iterations",
                        timings)


def convergence_orders(residual_norms: tuple[float, ...] | list[float]) -> Array:
    """Observed orders log(r_{k+1}/r_k) / log(r_k/r_{k-1}); ~2 for Newton near the root."""
    r = np.asarray(residual_norms, dtype=float)
    r = r[r > 0]
    if r.size < 3:
        return np.empty(0)
    lr = np.log(r)
    return (lr[2:] - lr[1:-1]) / (lr[1:-1] - lr[:-2])
