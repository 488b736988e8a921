"""Branches of the lubrication models: continuation in any group, and prescribed load.

``trace_lubrication`` follows one group (``h0``, ``es``, ``ratio``, ``de``, ...) through a
list of values by :func:`rollnip._continuation.continuation` (natural steps,
pseudo-arclength through folds). ``solve_for_load`` adds H0 as an unknown and the
load equation ``int p dx = W`` to the same Newton system, and continues in W from
the load of a solved nip to the requested one.

``solve_lubrication`` starts a nip, in order: Newton from the guess, from the rigid
solution (a positive gap), from the indentation state of a stiff Winkler cover (spring,
sls; :meth:`LubricationProblem.indentation_state`), from a 10-1000x stiffer cover's
indentation state continued in log(Es); last, the continuation from a nearly rigid cover
at a positive gap. Measured (sls, Es = 1e-9, H0/R = -2e-3, De = 1e-2, ratio 0.3): 24 s
(2475 continuation steps in H0) before, 0.02-0.06 s now, q* equal to 7e-12; on 90 random
spring/sls cases (Es 1e-10 .. 1e-2, H0/R -2e-2 .. 1e-3) 512 s before, 2.2 s now.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp

from .._errors import ConvergenceError, InputError, RollnipError
from .._params import GROUP_NAMES, NipParameters
from ..numerics import progress
from ..numerics.continuation import (
    ContinuationOptions,
    ContinuationPoint,
    ContinuationResult,
    continuation,
)
from ._reynolds import (
    THIN_LAYER_SOFTNESS_ONSET,
    LubricationOptions,
    LubricationProblem,
    LubricationResult,
    check_cover_can_absorb,
    check_model_range,
    check_result_is_physical,
    check_thin_layer_range,
    nip_half_width,
    solve_direct,
    solve_state,
    thin_layer_softness,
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
                          continuation_options: ContinuationOptions | None,
                          rescale_state: bool = False) -> ContinuationOptions:
    if continuation_options is not None:
        return continuation_options
    lub = options or LubricationOptions()
    # a corrector that needs many iterations means the step was too long: cut it early
    return ContinuationOptions(newton=replace(lub.newton, max_iterations=15),
                               rescale_state=rescale_state)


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
    check_range: bool = True,
) -> Branch:
    """Solve at each of ``values`` of ``parameter`` by continuation from ``params``.

    The start point is ``params`` itself (solved first, from ``guess`` if given).
    ``on_result`` receives each solution as soon as it is found. With
    ``raise_on_failure`` a branch that stops early raises :class:`ConvergenceError`
    naming the value asked for and the last one reached; otherwise the branch returned
    holds every solution found and ``completed`` is False. A solution the model refuses
    (the cover reaching its core, a thin-layer deflection oscillating from node to node:
    see :func:`check_result_is_physical`) raises in either case; the solutions before it
    have already gone to ``on_result``.

    Before any work: every value is checked against the cover's capacity
    (:func:`check_cover_can_absorb`) and, with ``check_range``, against the model's range
    and the grid (:func:`check_model_range`; the grid is graded for the branch's
    narrowest nip). A value out of range raises :class:`InputError` if it is the first
    (or with ``raise_on_failure``); otherwise the branch stops before it, incomplete,
    its message saying why. A continuation in h0 (default options) measures the state by
    its current size (``ContinuationOptions.rescale_state``): a stiff cover's pressures
    grow ~ -H0/Es at an interference.
    """
    if parameter not in CONTINUABLE:
        raise InputError("parameter", f"cannot continue in {parameter!r}; "
                                      f"choose one of {', '.join(CONTINUABLE)}")
    values = [float(v) for v in values]
    for v in values:  # validate every value before any work
        check_cover_can_absorb(params.replace(**{parameter: v}), cover)
    opts = options or LubricationOptions()
    points = [params] + [params.replace(**{parameter: v}) for v in values]
    half_width = min(nip_half_width(p, cover) for p in points)
    refused = ""
    if check_range:
        name = parameter if parameter in ("h0", "es", "thickness") else "es"
        check_model_range(params, cover, opts, name, half_width)
        for k, p in enumerate(points[1:]):
            try:
                check_model_range(p, cover, opts, name, half_width)
            except InputError as exc:
                if k == 0 or raise_on_failure:
                    raise
                refused, values = str(exc), values[:k]
                break
    # one grid for the whole branch (graded for its narrowest nip)
    fixed = replace(opts, grading=opts.grading_for(params.extent, half_width,
                                                   params.radius_ratio))
    if parameter == "h0":
        scale_h0 = min([abs(v) for v in values + [params.h0] if v != 0.0] or [1e-3])
    else:
        scale_h0 = params.h0
    problem = LubricationProblem(cover, params.extent, fixed, scale_h0=scale_h0,
                                 half_width=half_width, radius_ratio=params.radius_ratio)
    if (guess is not None and guess.state.size == problem.size and guess.params == params
            and np.array_equal(guess.x, problem.x)):
        start = guess
    else:
        start = solve_lubrication(params, cover, fixed, guess=guess)
        if not np.array_equal(start.x, problem.x):  # solved on its own grid: move it over
            res = solve_state(problem, params, start.state)
            if not res.converged:
                raise ConvergenceError(f"{cover} cover: the start of the branch in {parameter} "
                                       f"does not converge on the branch's grid "
                                       f"({res.message})", float(getattr(params, parameter)))
            start = problem.result(res.x, params, res)
    y0 = start.state

    # es, de and ca are followed in log(value) (uniform steps per decade)
    v0 = float(getattr(params, parameter))
    use_log = (parameter in ("es", "de", "ca") and 0.0 < v0 < np.inf
               and all(0.0 < v < np.inf for v in values))
    to_value = (lambda lam: float(np.exp(lam))) if use_log else float
    from_value = (lambda v: float(np.log(v))) if use_log else float

    memo: dict[float, NipParameters] = {}

    def at(lam: float) -> NipParameters:
        """The groups at lam (kept: the continuation asks for the same lam many times)."""
        hit = memo.get(lam)
        if hit is None:
            if len(memo) > 64:
                memo.clear()
            hit = memo[lam] = params.replace(**{parameter: to_value(lam)})
        return hit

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

    with progress.stage(parameter, to_value):
        cres = continuation(
            lambda y, lam: problem.residual(y, at(lam)),
            lambda y, lam: problem.newton_jacobian(y, at(lam)),
            F_lam, y0, from_value(v0), [from_value(v) for v in values],
            _continuation_options(fixed, continuation_options, rescale_state=parameter == "h0"),
            admissible=admissible, on_point=on_point, linear_solver=problem.linear_solver,
            start_newton=start.newton,
        )
    if not cres.completed and raise_on_failure:
        target = values[len(results)] if len(results) < len(values) else values[-1]
        raise ConvergenceError(
            f"{cover} cover: continuation in {parameter} from {v0:g} did not reach "
            f"{parameter} = {target:g} (requested): "
            f"{_reached(cres, parameter, values, results, to_value, use_log)}"
            + _film_hint(problem, at(cres.last_converged)), to_value(cres.last_converged))
    if use_log and not cres.completed:  # the core's message speaks of log(value)
        cres = replace(cres, message=f"{cres.message} (in log({parameter}); last converged "
                                     f"{parameter} = {to_value(cres.last_converged):g})")
    if refused:
        cres = replace(cres, completed=False,
                       message=f"stopped before {parameter} = "
                               f"{getattr(points[len(values) + 1], parameter):g}: {refused}"
                       if cres.completed else f"{cres.message}; then {refused}")
    return Branch(parameter, tuple(values[: len(results)]), tuple(results), cres)


def _reached(cres: ContinuationResult, parameter: str, values: Sequence[float],
             results: Sequence[LubricationResult], to_value: Callable[[float], float],
             use_log: bool) -> str:
    """What a stopped continuation reached, for its error message."""
    last = to_value(cres.last_converged)
    done = (f"the last requested value solved is {parameter} = {values[len(results) - 1]:g}"
            if results else "no requested value was solved")
    folds = ""
    if cres.folds:
        folds = (f"; the branch turned back at a fold near {parameter} = "
                 f"{to_value(cres.folds[-1]):g}")
    why = "" if use_log else f" ({cres.message})"  # (its values are log(value) otherwise)
    return f"{done}; the branch was followed to {parameter} = {last:g}{folds}{why}"


def _film_hint(problem: LubricationProblem, reached: NipParameters) -> str:
    if problem.cover == "thin-layer":
        return (f"; the thin-layer model is outside its range there (softness "
                f"{thin_layer_softness(reached):.2g} at the last point reached: its deflection "
                f"oscillates from node to node on every grid above "
                f"~{THIN_LAYER_SOFTNESS_ONSET:g}; see rollnip.thin_layer_softness and "
                "docs/architecture.md, 'thin-layer folds'); use the 2D model (--model fem) "
                "or the spring/sls covers")
    return ""


def solve_for_load(params: NipParameters, cover: str, load: float, *,
                   options: LubricationOptions | None = None,
                   continuation_options: ContinuationOptions | None = None) -> LubricationResult:
    """The nip that carries the load per unit width ``load`` (W/(mu V)), H0 unknown.

    Starts from the solved nip at ``params.h0`` and continues in W along the
    augmented system [F(y, H0); int p dx - W] = 0.
    """
    load = float(load)
    if not (np.isfinite(load) and load > 0.0):
        raise InputError("load", f"must be a finite number > 0 (the load per unit width "
                                 f"W/(mu V) pressing the rolls together), got {load:g}")
    start = solve_lubrication(params, cover, options)
    if start.load == load:
        return start
    opts = options or LubricationOptions()
    half_width = nip_half_width(params, cover)  # the start's grid
    problem = LubricationProblem(cover, params.extent,
                                 replace(opts, grading=opts.grading_for(params.extent, half_width,
                                                                        params.radius_ratio)),
                                 scale_h0=params.h0, half_width=half_width,
                                 radius_ratio=params.radius_ratio)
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
            check_thin_layer_range(p, cover)
            return bool(problem.admissible(p)(y))
        except InputError:
            return False

    x0 = np.concatenate([start.state, [params.h0]])
    with progress.stage("W/(mu V)"):
        cres = continuation(F, J, F_w, x0, start.load, [load],
                            _continuation_options(options, continuation_options),
                            admissible=admissible, y_scale=float(np.linalg.norm(start.state)),
                            linear_solver=problem.linear_solver)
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

    Refuses first, in one line, what the model cannot represent (an interference the
    cover cannot take, a thin layer out of its range, a nip narrower than the grid
    resolves: :class:`InputError`). Then Newton (:func:`solve_direct`) from ``guess`` if
    given, from the rigid solution at a positive gap, and for spring and sls covers from
    the indentation state of a stiff cover (an interference: milliseconds where the
    continuation below took seconds). Where none converges, by continuation from a
    nearly rigid cover (Es * 1e-6) at H0 = max(H0, 2e-3): in log(Es) up to Es, then in
    H0 with the state measured by its current size. Raises :class:`ConvergenceError`
    naming the nip asked for and how far the continuation got if no solution is found.
    """
    out = solve_direct(params, cover, options, guess)  # (checks the inputs first)
    if out is not None:
        return out
    opts = options or LubricationOptions()
    half_width = nip_half_width(params, cover)
    fixed = replace(opts, grading=opts.grading_for(params.extent, half_width,  # one grid
                                                   params.radius_ratio))
    if cover in ("spring", "sls") and params.es > 0.0:
        out = _from_a_stiffer_cover(params, cover, fixed)
        if out is not None:
            return out
    if cover == "layer" and params.es > 0.0 and params.h0 < _LAYER_START_H0:
        out = _from_a_positive_gap(params, cover, fixed)
        if out is not None:
            return out
    start = params.replace(h0=max(params.h0, 2e-3), es=params.es * 1e-6)
    asked = f"{cover} cover at H0/R = {params.h0:g}, Es = {params.es:g} (requested)"
    start_problem = LubricationProblem(cover, start.extent, fixed, scale_h0=start.h0,
                                       half_width=half_width, radius_ratio=params.radius_ratio)
    first = solve_state(start_problem, start, start_problem.rigid_state(start))
    if not first.converged:
        raise ConvergenceError(f"{asked}: no solution even for a nearly rigid cover at "
                               f"H0/R = {start.h0:g}, Es = {start.es:g} ({first.message})")
    try:
        branch = trace_lubrication(start, cover, "es", [params.es], options=fixed,
                                   guess=start_problem.result(first.x, start, first),
                                   raise_on_failure=True, check_range=False)
        if start.h0 != params.h0:
            branch = trace_lubrication(params.replace(h0=start.h0), cover, "h0", [params.h0],
                                       options=fixed, guess=branch.results[-1],
                                       raise_on_failure=True, check_range=False)
    except ConvergenceError as exc:
        hint = ("; with the film-split outlet the meniscus may lie beyond x = +X: try a "
                f"larger extent than {params.extent:g}" if fixed.outlet == "film-split" else "")
        raise ConvergenceError(f"{asked}: Newton found no solution from the rigid rolls"
                               + (" or the indentation state" if cover in ("spring", "sls")
                                  else "")
                               + f", and the continuation from a nearly rigid cover (Es = "
                                 f"{start.es:g} at H0/R = {start.h0:g}) failed: {exc}{hint}",
                               exc.last_converged) from exc
    return branch.results[-1]


#: the layer cover reaches an interference from this gap (Newton there from the rigid rolls)
_LAYER_START_H0 = 2e-3


def _from_a_positive_gap(params: NipParameters, cover: str, options: LubricationOptions
                         ) -> LubricationResult | None:
    """Layer: Newton at H0/R = 2e-3 at the requested Es (from the rigid rolls through the
    plain layer), then continuation in H0 to the requested gap (base case: 0.5 s against
    2.3 s for the continuation in log(Es) from a nearly rigid cover); None if that fails."""
    start = params.replace(h0=_LAYER_START_H0)
    try:
        first = solve_direct(start, cover, options)
        if first is None:
            return None
        branch = trace_lubrication(start, cover, "h0", [params.h0], options=options,
                                   guess=first, check_range=False)
    except RollnipError:
        return None
    return branch.results[-1] if branch.completed else None


def _from_a_stiffer_cover(params: NipParameters, cover: str, options: LubricationOptions
                          ) -> LubricationResult | None:
    """Spring, sls: where Newton from the indentation state fails (a soft cover at a deep
    interference, e.g. Es = 1e-3 at H0/R = -2e-2, whose film is not the stiff cover's),
    solve a 10 .. 1000 times stiffer cover at the same gap from its indentation state and
    continue in log(Es) up to Es (0.22 s there against 0.44 s from a nearly rigid cover
    at a positive gap); None if that fails too."""
    for k in (1, 2, 3):
        stiffer = params.replace(es=params.es * 10.0**-k)
        try:
            out = solve_direct(stiffer, cover, options)
            if out is None:
                continue
            branch = trace_lubrication(stiffer, cover, "es", [params.es], options=options,
                                       continuation_options=_continuation_options(
                                           options, None, rescale_state=True),
                                       guess=out, check_range=False)
        except RollnipError:  # e.g. a grid that does not resolve the stiffer cover's inlet
            return None
        return branch.results[-1] if branch.completed else None
    return None
