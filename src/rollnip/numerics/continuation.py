"""Parameter continuation on plain callables: natural steps, pseudo-arclength through folds.

Follows the solution branch of ``F(y, lam) = 0`` from a converged point (y0, lam0)
and lands exactly on each requested parameter value in turn.

Each step, with the unit tangent t = (t_y, t_lam) in scaled variables
(y / y_scale, lam / lam_scale):

* **natural step** when the branch is not turning (|t_lam| >= ``fold_threshold``):
  predict along the tangent to the next target value and correct with Newton at
  fixed lam = target. After two natural steps in a row the predictor is the quadratic
  through the last three points, y_c + d1 (lam - lam_c) + d2 (lam - lam_c)(lam - lam_b)
  with their divided differences d1, d2 (the tangent after a natural step is their
  secant, so this adds the curvature term to it; its error is O(dlam^3) instead of
  O(dlam^2): on the Fig. 5 curve of the coupled nip the predicted state is 4-5x closer,
  159 corrector iterations instead of 173). The curvature term is used only while it is
  smaller than half the linear step (where it is not, the points do not resolve the
  branch's bend and the linear predictor is the safer guess);
* otherwise, or when that fails, **pseudo-arclength steps** of length ds (corrected
  to ``corrector_rtol`` only: they just carry the branch to the next target): predict
  x + ds t, correct with Newton on the bordered system
  ``[F(y, lam); t . (x - x_k) - ds] = 0``, whose Jacobian
  ``[[F_y, F_lam], [t_y^T, t_lam]]`` stays regular at a simple fold. When a step
  crosses the next target value, the point there is found by Newton at fixed lam
  from the interpolated state.

A step that fails (Newton, or an inadmissible state such as a closed film) is cut
back by ``cutback`` down to ``min_step``; steps that converge easily grow by
``growth``. Folds (sign changes of dlam/ds) are recorded. The result keeps every
point reached, and says why it stopped, so a failing sweep loses nothing.

With ``NewtonOptions(chord=True)`` (``ContinuationOptions.newton``) the correctors
reuse factorisations (:class:`~rollnip.numerics.newton.FactorReuse`): the tangent's
factorisation of ``F_y`` serves the first natural-step corrector, and each corrector
starts with a chord step on the last factorisation of the same size (``F_y`` for
natural steps and landings, the bordered matrix for arclength steps), kept only while
it cuts the residual fast enough (:func:`rollnip.numerics.newton`). Every requested
point is still converged to the Newton tolerance.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import scipy.sparse as sp

from .._errors import InputError, RollnipError
from . import progress
from .linear import vector_norm
from .newton import (
    FactorReuse,
    NewtonOptions,
    NewtonResult,
    default_linear_solver,
    factorize,
    newton,
)

Array = np.ndarray


@dataclass(frozen=True)
class ContinuationOptions:
    """Step control of :func:`continuation` (arclength in scaled variables)."""

    initial_step: float = 0.05
    min_step: float = 1e-7
    max_step: float = 0.25
    growth: float = 1.6
    cutback: float = 0.5
    max_steps: int = 5000
    easy_iterations: int = 4
    fold_threshold: float = 0.2
    corrector_rtol: float = 1e-6
    #: measure the state in the arclength by max(y_scale, ||y||) at the current point
    #: instead of the start's scale: for branches whose state grows by orders of
    #: magnitude (the coupled nip's pressures at interference with a stiff cover grow
    #: 200x from H0/R = 5e-3 to -5e-3 at Es = 1e-5; with the start's scale the trace took
    #: 300 steps instead of 48)
    rescale_state: bool = False
    newton: NewtonOptions = field(default_factory=NewtonOptions)

    def __post_init__(self) -> None:
        if not 0.0 < self.min_step <= self.initial_step <= self.max_step:
            raise InputError("initial_step", "need 0 < min_step <= initial_step <= max_step")
        if not 0.0 < self.cutback < 1.0:
            raise InputError("cutback", f"must be in (0, 1), got {self.cutback}")
        if not self.growth >= 1.0:
            raise InputError("growth", f"must be >= 1, got {self.growth}")


@dataclass(frozen=True)
class ContinuationPoint:
    lam: float
    y: Array
    newton: NewtonResult


@dataclass(frozen=True)
class ContinuationResult:
    """Points at the requested values reached (in order), and how the run ended."""

    points: tuple[ContinuationPoint, ...]
    completed: bool
    message: str
    last_converged: float
    path: tuple[float, ...]
    folds: tuple[float, ...]
    steps: int
    rejected_steps: int
    last_y: Array = field(repr=False, default_factory=lambda: np.empty(0))


@dataclass
class _Problem:
    F: Callable[[Array, float], Array]
    J: Callable[[Array, float], Any]
    F_lam: Callable[[Array, float], Array]
    admissible: Callable[[Array, float], bool] | None
    y_scale: float
    lam_scale: float
    options: ContinuationOptions
    linear_solver: Callable[[Any, Array], Array]
    #: last factorisations of F_y and of the bordered matrix (chord steps only)
    reuse_natural: FactorReuse | None = None
    reuse_arclength: FactorReuse | None = None

    def __post_init__(self) -> None:
        if self.options.newton.chord:
            self.reuse_natural, self.reuse_arclength = FactorReuse(), FactorReuse()

    def safe_F(self, y: Array, lam: float) -> Array:
        try:
            return self.F(y, lam)
        except RollnipError:  # a parameter value out of range: reject the trial
            return np.full(y.shape, np.nan)

    def natural(self, y0: Array, lam: float) -> NewtonResult:
        check = self.admissible
        adm = None if check is None else (lambda y: check(y, lam))
        return newton(lambda y: self.safe_F(y, lam), lambda y: self.J(y, lam), y0,
                      self.options.newton, linear_solver=self.linear_solver, admissible=adm,
                      reuse=self.reuse_natural)

    def arclength(self, x0: Array, t: Array, ds: float) -> NewtonResult:
        """Correct the predictor x0 + ds t on the bordered system; x = [y, lam] unscaled."""
        ny = x0.size - 1
        scale = np.concatenate([np.full(ny, self.y_scale), [self.lam_scale]])
        x_pred = x0 + ds * t * scale

        def G(x: Array) -> Array:
            r = self.safe_F(x[:ny], float(x[ny]))
            return np.concatenate([r, [float(t @ ((x - x0) / scale)) - ds]])

        def DG(x: Array) -> Any:
            # [[F_y, F_lam], [t_y^T, t_lam]] assembled from COO triplets (sp.bmat is slow)
            j = sp.coo_matrix(self.J(x[:ny], float(x[ny])))
            col = self.F_lam(x[:ny], float(x[ny]))
            row = t / scale
            last = np.arange(ny + 1)
            rows = np.concatenate([j.row, np.arange(ny), np.full(ny + 1, ny)])
            cols = np.concatenate([j.col, np.full(ny, ny), last])
            data = np.concatenate([j.data, col, row])
            return sp.csc_matrix((data, (rows, cols)), shape=(ny + 1, ny + 1))

        check = self.admissible
        adm = None if check is None else (lambda x: check(x[:ny], float(x[ny])))
        # intermediate points only feed the next predictor: a looser tolerance will do
        # (every requested point is converged fully by Newton at fixed lam)
        loose = replace(self.options.newton, rtol=max(self.options.newton.rtol,
                                                      self.options.corrector_rtol),
                        step_tol=max(self.options.newton.step_tol,
                                     1e-2 * self.options.corrector_rtol))
        return newton(G, DG, x_pred, loose, linear_solver=self.linear_solver, admissible=adm,
                      reuse=self.reuse_arclength)

    def rescale(self, y: Array, floor: float) -> None:
        """State scale at the current point (``ContinuationOptions.rescale_state``)."""
        if self.options.rescale_state:
            self.y_scale = max(floor, float(np.linalg.norm(y)))

    def unit(self, dx: Array) -> Array:
        ny = dx.size - 1
        v = np.concatenate([dx[:ny] / self.y_scale, [dx[ny] / self.lam_scale]])
        return v / np.linalg.norm(v)

    def tangent(self, y: Array, lam: float, direction: float) -> Array:
        """Tangent from F_y dy = -F_lam, oriented so that lam moves along ``direction``.

        With chord steps the factorisation of ``F_y`` is kept for the next corrector.
        """
        if self.reuse_natural is not None:
            solve = factorize(self.linear_solver, self.J(y, lam))
            dy = np.asarray(solve(-self.F_lam(y, lam)))
            self.reuse_natural.solve, self.reuse_natural.size = solve, y.size
        else:
            dy = np.asarray(self.linear_solver(self.J(y, lam), -self.F_lam(y, lam)))
        t = self.unit(np.concatenate([dy, [1.0]]))
        return t if t[-1] * direction >= 0 else -t


def continuation(
    F: Callable[[Array, float], Array],
    J: Callable[[Array, float], Any],
    F_lam: Callable[[Array, float], Array],
    y0: Array,
    lam0: float,
    targets: Sequence[float],
    options: ContinuationOptions | None = None,
    *,
    admissible: Callable[[Array, float], bool] | None = None,
    y_scale: float | None = None,
    linear_solver: Callable[[Any, Array], Array] = default_linear_solver,
    on_point: Callable[[ContinuationPoint], None] | None = None,
    start_newton: NewtonResult | None = None,
) -> ContinuationResult:
    """Follow ``F(y, lam) = 0`` from the solution ``y0`` at ``lam0`` to each target in turn.

    ``targets`` are visited in the order given (a monotone list for one branch).
    ``on_point`` is called with each point as soon as it is found (to store it).
    ``start_newton``: the Newton solve that found ``y0``; a target equal to ``lam0``
    that ``y0`` already satisfies is recorded with it (its iterations are the point's),
    not with the zero iterations of the check. Never raises for a failed step: the
    result says where and why it stopped.
    """
    opts = options or ContinuationOptions()
    targets = [float(v) for v in targets]
    y = np.array(y0, dtype=float)
    lam = float(lam0)
    span = max([abs(v - lam) for v in targets] + [0.0])
    lam_scale = span if span > 0 else max(abs(lam), 1.0)
    ys = y_scale if y_scale is not None else max(float(np.linalg.norm(y)), 1e-12)
    prob = _Problem(F, J, F_lam, admissible, ys, lam_scale, opts, linear_solver)

    points: list[ContinuationPoint] = []
    path = [lam]
    folds: list[float] = []
    steps = rejected = 0
    ds = opts.initial_step

    def record(y_new: Array, lam_new: float, res: NewtonResult) -> None:
        pt = ContinuationPoint(lam_new, y_new.copy(), res)
        points.append(pt)
        if on_point is not None:
            on_point(pt)

    def finish(completed: bool, message: str) -> ContinuationResult:
        return ContinuationResult(tuple(points), completed, message, lam, tuple(path),
                                  tuple(folds), steps, rejected, y.copy())

    k = 0
    # targets equal to the start value are the start point itself (converge it there)
    while k < len(targets) and targets[k] == lam:
        res = prob.natural(y, lam)
        if not res.converged:
            return finish(False, f"no converged solution at the start value {lam:g}: "
                                 f"{res.message}")
        if res.iterations == 0 and start_newton is not None and start_newton.converged:
            res = replace(start_newton, x=res.x)  # y0 as it was found
        y = res.x
        record(y, lam, res)
        k += 1
    if k == len(targets):
        return finish(True, "completed")
    try:
        t = prob.tangent(y, lam, math.copysign(1.0, targets[k] - lam))
    except (RuntimeError, ValueError, np.linalg.LinAlgError) as exc:
        return finish(False, f"no tangent at {lam:g}: {exc}")

    # points reached by natural steps in a row (lam, y), the last one the current point:
    # the quadratic predictor's nodes (an arclength step starts the run again)
    run: list[tuple[float, Array]] = [(lam, y)]
    budget = opts.max_steps + 2 * len(targets)  # a dense branch lands on many targets
    while k < len(targets) and steps < budget:
        target = targets[k]
        direction = math.copysign(1.0, target - lam)
        dist = abs(target - lam) / lam_scale
        # natural step straight to the target when the branch is not turning
        if t[-1] * direction >= opts.fold_threshold and dist / abs(t[-1]) <= ds * 1.0001:
            steps += 1
            y_pred = y + (dist / abs(t[-1])) * t[:-1] * prob.y_scale
            y_pred = y_pred + _curvature_term(run, target, y_pred - y)
            res = prob.natural(y_pred, target)
            if res.converged:
                x_old = np.concatenate([y, [lam]])
                y, lam = res.x, target
                record(y, lam, res)
                run = [*run[-2:], (lam, y)]
                path.append(lam)
                progress.step(lam)
                prob.rescale(y, ys)
                t = _toward_next(prob.unit(np.concatenate([y, [lam]]) - x_old), targets, k + 1,
                                 lam)
                if res.iterations <= opts.easy_iterations:
                    ds = min(ds * opts.growth, opts.max_step)
                k += 1
                continue
            rejected += 1
            ds = max(min(ds, dist) * opts.cutback, opts.min_step)
        # pseudo-arclength step
        steps += 1
        x_old = np.concatenate([y, [lam]])
        res = prob.arclength(x_old, t, ds)
        if not res.converged:
            rejected += 1
            if ds <= opts.min_step:
                return finish(False, f"continuation stopped at {lam:g}: the step was cut to "
                                     f"{ds:.2g} without convergence ({res.message})")
            ds = max(ds * opts.cutback, opts.min_step)
            continue
        x_new = res.x
        lam_new = float(x_new[-1])
        scale_old = prob.y_scale
        prob.rescale(x_new[:-1], ys)  # (the signs of t's components do not depend on it)
        t_new = prob.unit(x_new - x_old)
        if t_new @ t < 0:  # should not happen with small steps; keep the orientation
            t_new = -t_new
        if t_new[-1] * t[-1] < 0:
            folds.append(lam_new)
        # land on every target crossed by this step
        landed = True
        lam_old, k_before = lam, k
        while k < len(targets) and (lam_old - targets[k]) * (lam_new - targets[k]) <= 0:
            s = (targets[k] - lam_old) / (lam_new - lam_old) if lam_new != lam_old else 1.0
            y_guess = x_old[:-1] + s * (x_new[:-1] - x_old[:-1])
            land = prob.natural(y_guess, targets[k])
            if not land.converged:
                landed = False
                break
            record(land.x, targets[k], land)
            path.append(targets[k])
            y, lam = land.x, targets[k]
            k += 1
        if not landed:  # stay at the last point found and retry with a shorter step
            prob.y_scale = scale_old
            rejected += 1
            ds = max(ds * opts.cutback, opts.min_step)
            continue
        y, lam, t = x_new[:-1], lam_new, t_new
        run = [(lam, y)]
        if k > k_before:  # this step landed on a target: head for the next one
            t = _toward_next(t, targets, k, lam)
        path.append(lam)
        progress.step(lam)
        if res.iterations <= opts.easy_iterations:
            ds = min(ds * opts.growth, opts.max_step)
    if k < len(targets):
        return finish(False, f"continuation stopped at {lam:g} after {steps} steps "
                             f"before reaching {targets[k]:g}")
    return finish(True, "completed")


def _curvature_term(run: list[tuple[float, Array]], lam: float, linear_step: Array) -> Array:
    """``d2 (lam - lam_c)(lam - lam_b)``: the quadratic predictor's addition to the linear
    one through the last three points ``run[-3:]`` (a, b, c; zero with fewer points, when
    lam does not move monotonically through them to ``lam``, or when the term is not
    smaller than half the linear step).

    y = 1 + lam + lam^2 from lam = 0, 0.1, 0.2 to 0.3 (linear: 1.24 + 0.13):

    >>> run = [(0.0, np.array([1.0])), (0.1, np.array([1.11])), (0.2, np.array([1.24]))]
    >>> round(1.24 + 0.13 + float(_curvature_term(run, 0.3, np.array([0.13]))[0]), 12)
    1.39
    """
    if len(run) < 3:
        return np.zeros_like(linear_step)
    (la, ya), (lb, yb), (lc, yc) = run[-3:]
    if not ((lb - la) * (lc - lb) > 0 and (lam - lc) * (lc - lb) > 0):
        return np.zeros_like(linear_step)
    d2 = ((yc - yb) / (lc - lb) - (yb - ya) / (lb - la)) / (lc - la)
    term = d2 * ((lam - lc) * (lam - lb))
    if not vector_norm(term) < 0.5 * vector_norm(linear_step):
        return np.zeros_like(linear_step)
    return np.asarray(term)


def _toward_next(t: Array, targets: list[float], k: int, lam: float) -> Array:
    """After landing on a target, point the tangent towards the next one (a target
    list may turn back, e.g. [1e-5, 1e-4] from 3e-5)."""
    if k < len(targets) and t[-1] * (targets[k] - lam) < 0:
        return -t
    return t
