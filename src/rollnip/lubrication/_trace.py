"""Branches of the lubrication models: continuation in any group, and prescribed load.

``trace_lubrication`` follows one group (``h0``, ``es``, ``ratio``, ``de``, ...) through a
list of values by :func:`rollnip._continuation.continuation` (natural steps,
pseudo-arclength through folds). ``solve_for_load`` adds H0 as an unknown and the
load equation ``int p dx = W`` to the same Newton system, and continues in W from
the load of a solved nip to the requested one.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp

from .._errors import ConvergenceError, InputError
from .._params import GROUP_NAMES, NipParameters
from ..numerics.continuation import (
    ContinuationOptions,
    ContinuationPoint,
    ContinuationResult,
    continuation,
)
from ._reynolds import (
    LubricationOptions,
    LubricationProblem,
    LubricationResult,
    check_cover_can_absorb,
    check_result_is_physical,
    solve_state,
)

CONTINUABLE = tuple(g for g in GROUP_NAMES if g not in ("extent", "re", "radius_ratio"))


@dataclass(frozen=True)
class Branch:
    """Solutions at the requested values of one group, in order, and how the run ended."""

    parameter: str
    values: tuple[float, ...]
    results: tuple[LubricationResult, ...]
    continuation: ContinuationResult

    @property
    def completed(self) -> bool:
        return self.continuation.completed


def _continuation_options(options: LubricationOptions | None,
                          continuation_options: ContinuationOptions | None) -> ContinuationOptions:
    if continuation_options is not None:
        return continuation_options
    lub = options or LubricationOptions()
    # a corrector that needs many iterations means the step was too long: cut it early
    return ContinuationOptions(newton=replace(lub.newton, max_iterations=15))


def trace_lubrication(
    params: NipParameters,
    cover: str,
    parameter: str,
    values: Sequence[float],
    *,
    options: LubricationOptions | None = None,
    continuation_options: ContinuationOptions | None = None,
    guess: LubricationResult | None = None,
    raise_on_failure: bool = False,
    on_result: Callable[[LubricationResult], None] | None = None,
) -> Branch:
    """Solve at each of ``values`` of ``parameter`` by continuation from ``params``.

    The start point is ``params`` itself (solved first, from ``guess`` if given).
    ``on_result`` receives each solution as soon as it is found. With
    ``raise_on_failure`` a branch that stops early raises :class:`ConvergenceError`
    naming the last converged value; otherwise the branch returned holds every
    solution found and ``completed`` is False. A solution the model refuses (the cover
    reaching its core, a thin-layer deflection oscillating from node to node: see
    :func:`check_result_is_physical`) raises in either case; the solutions before it
    have already gone to ``on_result``.
    """
    if parameter not in CONTINUABLE:
        raise InputError("parameter", f"cannot continue in {parameter!r}; "
                                      f"choose one of {', '.join(CONTINUABLE)}")
    values = [float(v) for v in values]
    for v in values:  # validate every value before any work
        check_cover_can_absorb(params.replace(**{parameter: v}), cover)
    if parameter == "h0":
        scale_h0 = min([abs(v) for v in values + [params.h0] if v != 0.0] or [1e-3])
    else:
        scale_h0 = params.h0
    problem = LubricationProblem(cover, params.extent, options, scale_h0=scale_h0)
    if guess is not None and guess.state.size == problem.size and guess.params == params:
        start = guess
    else:
        start = solve_lubrication(params, cover, options, guess=guess)
    y0 = start.state

    # es and de are followed in log(value) when they span decades (uniform steps per decade)
    v0 = float(getattr(params, parameter))
    use_log = parameter in ("es", "de") and v0 > 0.0 and all(0.0 < v < np.inf for v in values)
    to_value = (lambda lam: float(np.exp(lam))) if use_log else float
    from_value = (lambda v: float(np.log(v))) if use_log else float

    def at(lam: float) -> NipParameters:
        return params.replace(**{parameter: to_value(lam)})

    def F_lam(y: np.ndarray, lam: float) -> np.ndarray:
        dF = problem.d_residual_d(parameter, y, at(lam))
        return to_value(lam) * dF if use_log else dF

    def admissible(y: np.ndarray, lam: float) -> bool:
        try:
            return bool(problem.admissible(at(lam))(y))
        except InputError:
            return False

    results: list[LubricationResult] = []

    def on_point(pt: ContinuationPoint) -> None:
        res = problem.result(pt.y, at(pt.lam), pt.newton)
        check_result_is_physical(res)
        results.append(res)
        if on_result is not None:
            on_result(res)

    cres = continuation(
        lambda y, lam: problem.residual(y, at(lam)),
        lambda y, lam: problem.jacobian(y, at(lam)),
        F_lam, y0, from_value(v0), [from_value(v) for v in values],
        _continuation_options(options, continuation_options),
        admissible=admissible, on_point=on_point,
    )
    if not cres.completed and raise_on_failure:
        last = to_value(cres.last_converged)
        raise ConvergenceError(
            f"{cover} cover: continuation in {parameter} from {v0:g} stopped at {last:g} "
            f"(last converged {parameter}) before reaching "
            f"{values[len(results)] if len(results) < len(values) else values[-1]:g}"
            + _film_hint(problem), last)
    return Branch(parameter, tuple(values[: len(results)]), tuple(results), cres)


def _film_hint(problem: LubricationProblem) -> str:
    if problem.cover == "thin-layer":
        return ("; the thin-layer model is outside its range at such gaps (it needs a nip "
                "wide compared with the cover thickness L; see docs/architecture.md, "
                "'thin-layer folds')")
    return ""


def solve_for_load(params: NipParameters, cover: str, load: float, *,
                   options: LubricationOptions | None = None,
                   continuation_options: ContinuationOptions | None = None) -> LubricationResult:
    """The nip that carries the load per unit width ``load`` (W/(mu V)), H0 unknown.

    Starts from the solved nip at ``params.h0`` and continues in W along the
    augmented system [F(y, H0); int p dx - W] = 0.
    """
    if not np.isfinite(load):
        raise InputError("load", f"must be finite, got {load}")
    start = solve_lubrication(params, cover, options)
    if start.load == load:
        return start
    if cover == "rigid" and load <= 0.0:
        raise InputError("load", "rigid rolls carry a positive load only")
    problem = LubricationProblem(cover, params.extent, options, scale_h0=params.h0)
    n = problem.n
    # trapezoid weights of int p dx on the interior pressures
    wts = np.zeros(problem.size)
    wts[: n - 1] = 0.5 * (problem.dx[:-1] + problem.dx[1:])

    def unpack(x: np.ndarray) -> tuple[np.ndarray, NipParameters]:
        return x[:-1], params.replace(h0=float(x[-1]))

    def F(x: np.ndarray, w: float) -> np.ndarray:
        y, p = unpack(x)
        return np.concatenate([problem.residual(y, p), [float(wts @ y) - w]])

    def J(x: np.ndarray, w: float) -> sp.csc_matrix:
        y, p = unpack(x)
        col = problem.d_residual_d_h0(y, p)[:, None]
        return sp.bmat([[problem.jacobian(y, p), sp.csr_matrix(col)],
                        [sp.csr_matrix(wts[None, :]), None]], format="csc")

    def F_w(x: np.ndarray, w: float) -> np.ndarray:
        out = np.zeros(x.size)
        out[-1] = -1.0
        return out

    def admissible(x: np.ndarray, w: float) -> bool:
        try:
            y, p = unpack(x)
            check_cover_can_absorb(p, cover)
            return bool(problem.admissible(p)(y))
        except InputError:
            return False

    x0 = np.concatenate([start.state, [params.h0]])
    cres = continuation(F, J, F_w, x0, start.load, [load],
                        _continuation_options(options, continuation_options),
                        admissible=admissible, y_scale=float(np.linalg.norm(start.state)))
    if not cres.completed:
        last_h0 = float(cres.last_y[-1])
        hint = ""
        if -2.0 * last_h0 > 0.5 * params.thickness:
            hint = (f"; the interference 2 H0/R = {-2 * last_h0:.3g} is already a large part of "
                    f"the cover thickness L/R = {params.thickness:g}: the cover cannot take "
                    "this load")
        raise ConvergenceError(f"load: no nip found that carries W/(mu V) = {load:g}; the "
                               f"continuation in W stopped at W/(mu V) = "
                               f"{cres.last_converged:g}{hint}", cres.last_converged)
    pt = cres.points[-1]
    y, p = unpack(pt.y)
    res = problem.result(y, p, pt.newton)
    check_result_is_physical(res)
    return res


def solve_lubrication(params: NipParameters, cover: str = "sls",
                      options: LubricationOptions | None = None,
                      guess: LubricationResult | None = None) -> LubricationResult:
    """Solve one nip with a lubrication model.

    From ``guess`` if given; otherwise from the rigid solution at a positive gap, and,
    where Newton cannot start there (interference, a soft cover), by continuation from
    rigid rolls at a positive gap. Raises :class:`InputError` for an interference the
    cover cannot take and :class:`ConvergenceError` if no solution is found.
    """
    check_cover_can_absorb(params, cover)
    problem = LubricationProblem(cover, params.extent, options, scale_h0=params.h0)
    if guess is not None and guess.state.size == problem.size:
        res = solve_state(problem, params, guess.state)
        if res.converged:
            out = problem.result(res.x, params, res)
            check_result_is_physical(out)
            return out
    if params.h0 > 0.0:
        res = solve_state(problem, params, problem.rigid_state(params))
        if res.converged:
            out = problem.result(res.x, params, res)
            check_result_is_physical(out)
            return out
    # continuation from a nearly rigid cover at a positive gap: in log(Es) up to Es, then in H0
    from ._trace import trace_lubrication

    start = params.replace(h0=max(params.h0, 2e-3), es=params.es * 1e-6)
    start_problem = LubricationProblem(cover, start.extent, options, scale_h0=start.h0)
    first = solve_state(start_problem, start, start_problem.rigid_state(start))
    if not first.converged:
        raise ConvergenceError(f"{cover} cover: no solution even for a nearly rigid cover at "
                               f"H0/R = {start.h0:g} ({first.message})")
    branch = trace_lubrication(start, cover, "es", [params.es], options=options,
                               guess=start_problem.result(first.x, start, first),
                               raise_on_failure=True)
    if start.h0 != params.h0:
        branch = trace_lubrication(params.replace(h0=start.h0), cover, "h0", [params.h0],
                                   options=options, guess=branch.results[-1],
                                   raise_on_failure=True)
    return branch.results[-1]
