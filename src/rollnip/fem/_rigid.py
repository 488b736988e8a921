"""Rigid rolls with the full 2D Navier-Stokes model: :func:`solve_rigid_fem`.

Builds the graded gap mesh (:mod:`._mesh`), the rigid-rotation no-slip data,
runs the shared Newton core :func:`rollnip.numerics.newton` with a checked
sparse direct solver (:mod:`._linear`), and reduces the solution to the
scalar outputs of the lubrication models (q* = Q / 2 in V R, load = int p dx on
roll A in mu V, p_max in mu V / R, lengths in R).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._errors import InputError
from .._summary import core_summary
from ..numerics.linear import make_linear_solver, vector_norm
from ..numerics.newton import NewtonOptions, NewtonResult, newton
from ..numerics.profiles import film_minimum, wall_pressure_peak
from . import _outputs as outputs
from ._mesh import GapMesh, nip_mesh
from ._navier_stokes import FlowOptions, NavierStokesProblem, rigid_roll_velocities

#: named meshes: (elements along x, elements across the gap)
MESHES: dict[str, tuple[int, int]] = {"coarse": (80, 3), "default": (160, 4),
                                      "fine": (320, 6)}


@dataclass(frozen=True)
class FemResult:
    """A solved rigid-roll nip (2D Navier-Stokes). Lengths in R, pressure in mu V / R."""

    h0: float
    extent: float | tuple[float, float]
    re: float
    speed_ratio: float
    q_star: float
    q_star_sections: np.ndarray  # q* through every element-end spine, inlet to outlet
    load: float  # int p dx along roll A
    force_a: np.ndarray  # (F_x, F_y) on roll A from the consistent reactions
    p_max: float
    x_p_max: float
    h_min: float
    x_h_min: float
    converged: bool
    newton_iterations: int
    newton: NewtonResult
    x_wall: np.ndarray = field(repr=False)  # roll A nodes
    p_wall: np.ndarray = field(repr=False)
    n_unknowns: int = 0
    timings: dict[str, float] = field(default_factory=dict)
    state: np.ndarray | None = field(default=None, repr=False)
    problem: NavierStokesProblem | None = field(default=None, repr=False)

    def summary(self) -> dict[str, Any]:
        """Scalar results with the lubrication models' JSON keys (plus FEM extras)."""
        return {
            **core_summary(self, "fem", "rigid", self.h0),
            "n_cells": int(self.problem.mesh.n_elements) if self.problem is not None else 0,
            "n_unknowns": self.n_unknowns,
            "q_star_spread": float(np.ptp(self.q_star_sections) / abs(self.q_star)),
            "re": self.re,
            "speed_ratio": self.speed_ratio,
        }

    def write_vtu(self, path: str) -> None:
        from ._io import write_vtu

        if self.problem is None or self.state is None:
            raise InputError("vtu", "this result carries no solution fields")
        write_vtu(path, self.problem, self.state)


def solve_flow(problem: NavierStokesProblem, bottom: np.ndarray | None = None,
               u0: np.ndarray | None = None, options: NewtonOptions | None = None, *,
               solver: str | None = None, timings: dict[str, float] | None = None
               ) -> NewtonResult:
    """Newton solve of a :class:`NavierStokesProblem` with roll B's nodes at ``bottom``.

    ``u0`` defaults to :meth:`NavierStokesProblem.initial_state`; ``solver`` names
    the backend of the checked :class:`~rollnip.numerics.linear.LinearSolver`. Trial
    states are always admissible here (the mesh does not depend on ``u``); the
    result's ``timings`` gain ``factor``/``backsolve``/``check``/``element_jacobian``/
    ``assembly``. Never raises on non-convergence (check ``.converged``); raises
    :class:`InputError` naming ``mesh`` if ``bottom`` inverts the liquid mesh.
    """
    acc: dict[str, float] = {} if timings is None else timings
    lin = make_linear_solver(solver, timings=acc)
    if bottom is not None and not problem.admissible(bottom):
        raise InputError("mesh", "the roll B boundary inverts the liquid mesh")
    # one kernel call gives the residual and the Jacobian at each trial point: the
    # Jacobian of the accepted point serves the next iteration (no separate residual)
    res = newton(lambda u: problem.residual(u, bottom),
                 lambda u: problem.jacobian(u, bottom, timings=acc),
                 problem.initial_state() if u0 is None else np.asarray(u0, dtype=float),
                 options or NewtonOptions(), linear_solver=lin, norm=vector_norm,
                 residual_and_jacobian=lambda u: problem.residual_and_jacobian(
                     u, bottom, timings=acc))
    res.timings.update(acc)
    return res


def _resolve_mesh(mesh: str | tuple[int, int]) -> tuple[int, int]:
    if isinstance(mesh, str):
        if mesh not in MESHES:
            raise InputError("mesh", f"unknown mesh {mesh!r}; choose one of {sorted(MESHES)} "
                                     "or give (n_x, n_y)")
        return MESHES[mesh]
    n_x, n_y = (int(v) for v in mesh)
    if n_x < 2 or n_y < 1:
        raise InputError("mesh", f"need n_x >= 2 and n_y >= 1, got {mesh}")
    return n_x, n_y


def solve_rigid_fem(h0: float, extent: float | tuple[float, float] = 0.25, *, re: float = 0.0,
                    speed_ratio: float = 1.0, radius_a: float = 1.0,
                    mesh: str | tuple[int, int] = "default", nip_length: float | None = None,
                    outflow: str = "traction_free", solver: str | None = None,
                    options: NewtonOptions | None = None, vtu: str | None = None,
                    raise_on_failure: bool = True) -> FemResult:
    """Steady Navier-Stokes between rigid rolls (2D FEM), S = V_A / V_B, H0 = ``h0`` R.

    Parameters: ``h0`` half the gap at x = 0 over R (> 0); ``extent`` the synthetic
    inlet/outlet at ``x = -+extent`` (or ``(X_in, X_out)``), in R; ``re`` = rho V R /
    mu; ``speed_ratio`` S; ``radius_a`` R_A / R_B; ``mesh`` ``"coarse" | "default" |
    "fine"`` (:data:`MESHES`) or ``(n_x, n_y)``; ``nip_length`` the station grading
    length (default ``sqrt(2 h0)``); ``outflow`` ``"traction_free"`` or
    ``"fully_developed"``; ``solver`` one of :data:`rollnip.numerics.linear.SOLVERS`;
    ``vtu`` a VTU path to write. Returns a :class:`FemResult` (q* = Q / (2 V R), the
    load int p dx on roll A in mu V, p_max in mu V / R, lengths in R). Raises
    :class:`rollnip.ConvergenceError` if Newton fails (unless
    ``raise_on_failure=False``), :class:`InputError` naming a bad parameter.

    >>> r = solve_rigid_fem(1e-3, 0.25, mesh=(40, 2))
    >>> r.converged, round(r.q_star / 1e-3, 2)  # ~(4/3) H0/R: lubrication's value
    (True, 1.33)
    """
    from .._errors import ConvergenceError

    if not (np.isfinite(speed_ratio) and speed_ratio >= 0.0):
        raise InputError("speed_ratio", f"S = V_A/V_B must be >= 0, got {speed_ratio}")
    n_x, n_y = _resolve_mesh(mesh)
    t0 = time.perf_counter()
    gm: GapMesh = nip_mesh(h0, extent, n_x, n_y, nip_length=nip_length, radius_a=radius_a)
    va, vb = rigid_roll_velocities(gm, h0, speed_ratio, radius_a)
    prob = NavierStokesProblem(gm, va, vb, FlowOptions(re=re, outflow=outflow))  # type: ignore[arg-type]
    t1 = time.perf_counter()
    timings: dict[str, float] = {"setup": t1 - t0}
    res = solve_flow(prob, None, None, options, solver=solver)
    t2 = time.perf_counter()
    timings.update({f"newton_{k}": v for k, v in res.timings.items()})
    timings["newton"] = t2 - t1
    if not res.converged and raise_on_failure:
        raise ConvergenceError(f"FEM Newton did not converge at H0/R = {h0:g}, Re = {re:g}: "
                               f"{res.message}")
    u = res.x
    q = 0.5 * outputs.section_fluxes(prob, u)
    x_w, p_w = outputs.wall_pressure_a(prob, u)
    x_pk, p_pk = wall_pressure_peak(x_w, p_w)
    x_hk, h_mn = film_minimum(gm.top[:, 0], gm.gap())
    out = FemResult(
        h0=float(h0), extent=extent, re=float(re), speed_ratio=float(speed_ratio),
        q_star=float(np.mean(q)), q_star_sections=q, load=outputs.load_a(prob, u),
        force_a=outputs.wall_force(prob, u, "a"), p_max=p_pk, x_p_max=x_pk, h_min=h_mn,
        x_h_min=x_hk, converged=res.converged,
        newton_iterations=res.iterations, newton=res, x_wall=x_w, p_wall=p_w,
        n_unknowns=prob.n_dofs, timings=timings, state=u, problem=prob)
    if vtu is not None:
        out.write_vtu(vtu)
    timings["total"] = time.perf_counter() - t0
    return out
