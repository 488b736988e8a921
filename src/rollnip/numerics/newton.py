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
With ``stall = N`` it gives up once N damped steps (t < 1) in a row have not halved
the residual (a caller that can take a shorter step instead; off by default).
The result records every residual and step norm and where the time went.

**Chord steps** (``NewtonOptions(chord=True)``, off by default): after a step that
cut the residual by at least ``chord_rate`` (0.1), the next step solves with the *same*
factorisation (``J_old dx = -F(x)``, a modified-Newton or chord step) instead of a
fresh Jacobian. A chord step is taken whole if it lowers the residual; while each one
cuts it by ``chord_rate`` or more the factorisation is kept (at most ``chord_max`` in
a row), otherwise the next step is a full Newton step again; a chord step that does
not lower the residual is discarded and replaced by a full Newton step from the same
point, unless it is at round-off (the step-size test above: it converges). The
residual check of a checked solver (:class:`rollnip.numerics.linear.Factor`)
still runs after every solve, now against the matrix that was factorised. With
``reuse=FactorReuse()`` the last factorisation is also handed from one call to the
next (a continuation's correctors), and the first step of the next call may be a
chord step with it. Every call converges to the same tolerance as full Newton; full
Newton (the default) is unchanged.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .._errors import InputError

Array = np.ndarray
Residual = Callable[[Array], Array]
Jacobian = Callable[[Array], Any]
LinearSolver = Callable[[Any, Array], Array]
Solve = Callable[[Array], Array]


@dataclass(frozen=True)
class NewtonOptions:
    """Options of :func:`newton` (one place for them, shared by every model)."""

    atol: float = 1e-10
    rtol: float = 1e-12
    step_tol: float = 1e-13
    max_iterations: int = 40
    line_search: bool = True
    min_damping: float = 2.0**-12
    #: chord (modified-Newton) steps with the last factorisation (module docstring)
    chord: bool = False
    #: keep the factorisation while each step cuts the residual by this factor or more
    chord_rate: float = 0.1
    #: most chord steps in a row before a fresh Jacobian
    chord_max: int = 8
    #: give up once this many damped steps (t < 1) in a row have not halved the residual
    #: (0: never); for a caller with a cheaper way on, e.g. a shorter continuation step
    stall: int = 0

    def __post_init__(self) -> None:
        for name in ("atol", "rtol", "step_tol"):
            if not getattr(self, name) >= 0.0:
                raise InputError(name, f"must be >= 0, got {getattr(self, name)}")
        if self.max_iterations < 1:
            raise InputError("max_iterations", f"must be >= 1, got {self.max_iterations}")
        if not 0.0 < self.min_damping <= 1.0:
            raise InputError("min_damping", f"must be in (0, 1], got {self.min_damping}")
        if not 0.0 < self.chord_rate < 1.0:
            raise InputError("chord_rate", f"must be in (0, 1), got {self.chord_rate}")
        if self.chord_max < 1:
            raise InputError("chord_max", f"must be >= 1, got {self.chord_max}")
        if self.stall < 0:
            raise InputError("stall", f"must be >= 0, got {self.stall}")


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
    #: fresh Jacobian factorisations (each full Newton step has one; chord steps none)
    factorizations: int = 0
    #: steps solved with an earlier factorisation (``NewtonOptions.chord``)
    chord_steps: int = 0
    #: the backend that solved the last linear system (a
    #: :class:`~rollnip.numerics.linear.LinearSolver`'s ``backend``, which becomes
    #: ``"superlu"`` after a PARDISO solve missed its tolerance); "" for other solvers
    linear_solver: str = ""

    @property
    def residual_norm(self) -> float:
        return self.residual_norms[-1]


@dataclass
class FactorReuse:
    """The most recent factorisation, handed from one :func:`newton` call to the next.

    ``solve(b)`` solves with the factorised matrix (a checked
    :class:`~rollnip.numerics.linear.Factor` for a ``LinearSolver``); ``size`` is its
    number of unknowns (a factor of another size is never used). Newton with
    ``chord=True`` stores each fresh factorisation here and may take its first step
    with the one it finds (a chord step, kept only if it lowers the residual).
    """

    solve: Solve | None = None
    size: int = -1

    def clear(self) -> None:
        self.solve, self.size = None, -1


def default_linear_solver(jac: Any, rhs: Array) -> Array:
    """Solve ``jac x = rhs``: SuperLU for sparse matrices, LAPACK for dense ones."""
    if sp.issparse(jac):
        return np.asarray(spla.spsolve(sp.csc_matrix(jac), rhs))
    return np.linalg.solve(np.asarray(jac), rhs)


def factorize(linear_solver: LinearSolver, jac: Any) -> Solve:
    """``solve(b)`` for ``jac x = b`` with one factorisation of ``jac``, reusable.

    A solver with a ``factor`` method (:class:`rollnip.numerics.linear.LinearSolver`)
    factorises sparse matrices itself (the residual is then checked after every solve);
    :func:`default_linear_solver` becomes SuperLU (sparse, the same COLAMD order as
    ``spsolve``) or LAPACK ``getrf`` (dense); any other callable is called again with
    the same matrix at each solve (correct, but nothing is saved).
    """
    factor = getattr(linear_solver, "factor", None)
    if callable(factor) and sp.issparse(jac):
        return factor(jac)
    if linear_solver is default_linear_solver:
        if sp.issparse(jac):
            lu = spla.splu(sp.csc_matrix(jac))
            return lambda b: np.asarray(lu.solve(np.asarray(b, dtype=float)))
        dense = np.asarray(jac, dtype=float)
        if dense.size and not np.all(np.isfinite(dense)):
            raise np.linalg.LinAlgError("non-finite Jacobian")
        lu_piv = sla.lu_factor(dense, check_finite=False)
        if np.any(np.diag(lu_piv[0]) == 0.0):
            raise np.linalg.LinAlgError("Singular matrix")
        return lambda b: np.asarray(sla.lu_solve(lu_piv, b, check_finite=False))
    return lambda b: np.asarray(linear_solver(jac, b))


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
    reuse: FactorReuse | None = None,
) -> NewtonResult:
    """Solve ``residual(x) = 0`` from ``x0`` by damped Newton iterations.

    ``admissible(x)`` may reject trial states (the step is halved); a state
    whose residual is not finite is rejected the same way. Never raises on
    non-convergence: the result says ``converged=False`` with a message.
    ``residual_and_jacobian(x)``, if given, evaluates both at once (automatic
    differentiation produces them together); it is used at every trial point and
    the Jacobian of the accepted point is kept for the next iteration, so each
    accepted step costs one evaluation instead of two.
    With ``options.chord`` it is not used: chord steps and their line-search trials need
    the residual alone, and a fresh Jacobian comes from ``jacobian``.
    ``reuse`` (with ``options.chord``) carries the last factorisation between calls
    (module docstring); it is ignored without ``chord``.
    """
    opts = options or NewtonOptions()
    norm = norm or (lambda v: float(np.linalg.norm(v)))
    timings = {"residual": 0.0, "jacobian": 0.0, "solve": 0.0}
    chord = opts.chord
    both = None if chord else residual_and_jacobian  # (see the docstring)
    counts = [0, 0]  # fresh factorisations, chord steps

    kept: list[Any] = [None]  # the Jacobian at the last residual evaluation, if given with r

    def timed_residual(x: Array) -> Array:
        t0 = time.perf_counter()
        if both is not None:
            r, kept[0] = both(x)
            r = np.asarray(r, dtype=float)
        else:
            r = np.asarray(residual(x), dtype=float)
        timings["residual"] += time.perf_counter() - t0
        return r

    res_norms: list[float] = []
    step_norms: list[float] = []
    damping: list[float] = []

    def result(x: Array, converged: bool, iterations: int, message: str) -> NewtonResult:
        return NewtonResult(x, converged, iterations, tuple(res_norms), tuple(step_norms),
                            tuple(damping), message, timings, counts[0], counts[1],
                            str(getattr(linear_solver, "backend", "") or ""))

    x = np.array(x0, dtype=float)
    if admissible is not None and not admissible(x):
        res_norms.append(float("nan"))
        return result(x, False, 0, "initial guess is not admissible")
    r = timed_residual(x)
    jac_x, kept[0] = kept[0], None  # the Jacobian at x (when evaluated with r)
    rnorm = norm(r)
    res_norms.append(rnorm)
    if not np.isfinite(rnorm):
        return result(x, False, 0, "residual is not finite at x0")
    target = opts.atol + opts.rtol * rnorm
    if rnorm <= opts.atol:
        return result(x, True, 0, "converged")

    held: Solve | None = None  # the factorisation that chord steps solve with
    if chord and reuse is not None and reuse.solve is not None and reuse.size == x.size:
        held = reuse.solve
    use_chord = held is not None
    run = 0  # chord steps in a row
    damped: list[float] = []  # the residual before each damped step of the current run

    for it in range(1, opts.max_iterations + 1):
        if use_chord and held is not None:
            # chord step: the held factorisation, taken whole if it lowers the residual
            use_chord = False
            t1 = time.perf_counter()
            try:
                dxc: Array | None = np.asarray(held(-r), dtype=float)
            except (RuntimeError, np.linalg.LinAlgError, ValueError):
                dxc = None
            timings["solve"] += time.perf_counter() - t1
            if dxc is not None and np.all(np.isfinite(dxc)):
                x_try = x + dxc
                if admissible is None or admissible(x_try):
                    r_try = timed_residual(x_try)
                    n_try = norm(r_try)
                    dnorm = norm(dxc)
                    if np.isfinite(n_try) and dnorm <= opts.step_tol * (1.0 + norm(x)):
                        # at round-off, as a full step's below (the residual at its floor
                        # no longer decreases): a factorisation that has just cut the
                        # residual tenfold is as good a measure of the error
                        counts[1] += 1
                        res_norms.append(n_try)
                        step_norms.append(dnorm)
                        damping.append(1.0)
                        return result(x_try, True, it, "converged (step below tolerance)")
                    if np.isfinite(n_try) and (n_try < rnorm or n_try <= target):
                        counts[1] += 1
                        run += 1
                        damped = []
                        rho = n_try / rnorm
                        x, r, rnorm = x_try, r_try, n_try
                        jac_x, kept[0] = kept[0], None
                        res_norms.append(rnorm)
                        step_norms.append(dnorm)
                        damping.append(1.0)
                        if rnorm <= target:
                            return result(x, True, it, "converged")
                        if dnorm <= opts.step_tol * (1.0 + norm(x)):
                            return result(x, True, it, "converged (step below tolerance)")
                        use_chord = rho <= opts.chord_rate and run < opts.chord_max
                        continue
            kept[0] = None  # (the Jacobian of a discarded trial)
            # discarded: a full Newton step from the same x follows
        run = 0
        t0 = time.perf_counter()
        jac = jac_x if jac_x is not None else jacobian(x)
        jac_x = None
        t1 = time.perf_counter()
        try:
            if chord:
                held = None
                held = factorize(linear_solver, jac)
                if reuse is not None:
                    reuse.solve, reuse.size = held, x.size
                dx = np.asarray(held(-r), dtype=float)
            else:
                dx = np.asarray(linear_solver(jac, -r), dtype=float)
            counts[0] += 1
        except (RuntimeError, np.linalg.LinAlgError, ValueError) as exc:
            timings["jacobian"] += t1 - t0
            return result(x, False, it - 1, f"linear solve failed: {exc}")
        del jac
        t2 = time.perf_counter()
        timings["jacobian"] += t1 - t0
        timings["solve"] += t2 - t1
        if not np.all(np.isfinite(dx)):
            return result(x, False, it - 1, "singular Jacobian (non-finite Newton step)")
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
                return result(x_try, True, it, "converged (step below tolerance)")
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
                return result(x, False, it - 1,
                              "line search failed: no admissible step reduces the residual")
        use_chord = chord and t == 1.0 and n_try <= opts.chord_rate * rnorm
        x, r, rnorm = x_try, r_try, n_try
        jac_x, kept[0] = kept[0], None
        dnorm = t * norm(dx)
        res_norms.append(rnorm)
        step_norms.append(dnorm)
        damping.append(t)
        if rnorm <= target:
            return result(x, True, it, "converged")
        damped = [*damped, res_norms[-2]] if t < 1.0 else []
        if opts.stall and len(damped) >= opts.stall and rnorm > 0.5 * damped[-opts.stall]:
            return result(x, False, it, f"stalled: {opts.stall} damped steps in a row did "
                                        "not halve the residual")
    return result(x, False, opts.max_iterations,
                  f"no convergence in {opts.max_iterations} iterations")


def convergence_orders(residual_norms: tuple[float, ...] | list[float]) -> Array:
    """Observed orders log(r_{k+1}/r_k) / log(r_k/r_{k-1}); ~2 for Newton near the root."""
    r = np.asarray(residual_norms, dtype=float)
    r = r[r > 0]
    if r.size < 3:
        return np.empty(0)
    lr = np.log(r)
    return (lr[2:] - lr[1:-1]) / (lr[1:-1] - lr[:-2])


def holding(residual_and_jacobian: Callable[[Array], tuple[Array, Any]], hold: Array,
            values: Array, residual: Residual | None = None
            ) -> tuple[Callable[[Array], tuple[Array, Any]], Callable[[Array], Array]]:
    """A system with the unknowns ``hold`` kept at ``values`` (their rows replaced by ``y -
    values``, identity rows in the Jacobian): e.g. the flow in a given domain before the
    domain is an unknown. Returns ``(residual_and_jacobian, residual)``; the residual is
    ``residual``'s where given (one that skips the Jacobian), else the first's.

    The Jacobian's columns of ``hold`` are zero off the identity: the held unknowns sit at
    ``values`` (up to round-off), and their columns, which change with the state (a
    domain's shape derivatives grow with the flow), would otherwise turn a held
    unknown's round-off into steps of the others (a chord step with an earlier
    factorisation then fails: measured, 7.4e-10 with the exact columns against 4.7e-13)."""
    hold = np.asarray(hold)
    values = np.asarray(values, dtype=float)

    def held_rows(r: Array, y: Array) -> Array:
        r = np.array(r, dtype=float)
        r[hold] = np.asarray(y)[hold] - values
        return r

    def held(y: Array) -> tuple[Array, Any]:
        r, jac = residual_and_jacobian(y)
        n = jac.shape[0]
        mask = np.ones(n)
        mask[hold] = 0.0
        eye = sp.csr_matrix((np.ones(hold.size), (hold, hold)), shape=(n, n))
        keep = sp.diags(mask)
        return held_rows(r, y), (keep @ jac @ keep + eye).tocsr()

    if residual is None:
        return held, (lambda y: held(y)[0])
    return held, (lambda y: held_rows(residual(y), y))
