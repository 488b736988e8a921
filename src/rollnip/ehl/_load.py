r"""Prescribed nip load: H0 becomes an unknown, ``int p dx - W = 0`` an equation.

Augmented unknowns ``z = [y, H0]`` of :class:`CoupledNipProblem`::

    G(z) = [ F(y, H0) ;  (L(y, H0) - W) / W_s ] = 0,
    L = int_A p dx  (3-point Gauss on roll A's element edges, as NavierStokesProblem.load_a)

with the exact bordered Jacobian ``[[F_y, F_H0], [L_y, L_H0] / W_s]``. ``L``
depends on the pressure coefficients of the top row of liquid elements
(linear) and on their nodes, which follow the cover surface through the
sliding spines; ``dL/d nodes`` comes from JAX (``jax.grad``) and is chained
to roll B's nodes and H0 like the shape Jacobian. The bordered system is
solved with the factors of ``F_y`` (:meth:`CoupledNipProblem.linear_solver`, block
elimination; with the arclength row of a continuation in W, two borders).
If Newton from the start point does not reach W, the augmented system is
continued in W (the shared continuation core) from the load at the start.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import scipy.sparse as sp

from .._errors import ConvergenceError, InputError
from ..fem import gauss_legendre, pressure_basis_physical, shape_q2, shape_q2_grad
from ..fem._compiled import cached_jit
from ..numerics import progress
from ..numerics.continuation import ContinuationOptions, continuation
from ..numerics.linear import vector_norm
from ..numerics.newton import newton
from ._coupled import CoupledNipProblem
from ._liquid import roll_a_slope

__all__ = ["LoadedNip", "load_and_gradient"]

_S, _W = gauss_legendre(3)
_PTS = np.column_stack([_S, np.ones(3)])
_N = shape_q2(_PTS)
_DN = shape_q2_grad(_PTS)


def _load(pc: Any, xe: Any) -> Any:
    """``int p dx`` along roll A from top-row pressure coefficients ``(n_x, 3)``, nodes."""
    xq = jnp.einsum("qa,eai->eqi", _N, xe)
    dxdxi = jnp.einsum("qa,ea->eq", _DN[..., 0], xe[..., 0])
    pq = jnp.einsum("eqk,ek->eq", pressure_basis_physical(xq, xe, jnp), pc)
    return jnp.sum(_W * pq * dxdxi)


_LOAD_GRAD = cached_jit(lambda pc, xe: jax.value_and_grad(_load, argnums=(0, 1))(pc, xe))


def load_and_gradient(problem: CoupledNipProblem, y: np.ndarray, h0: float
                      ) -> tuple[float, np.ndarray, float]:
    """The load ``L = int_A p dx`` (mu V), ``dL/dy (n,)`` and ``dL/dH0`` of the coupled
    state ``y`` at the gap ``h0`` (exact: JAX for the element part, the sliding-spine
    chain rule to roll B's nodes)."""
    liquid = problem.liquid
    gap = liquid.mesh
    u_liquid, _ = problem.split(y)
    b = problem.bottom(y, h0)
    top_row = gap.roll_a_elements
    conn = gap.elements[top_row]
    xe = liquid.nodes_for(b)[conn]
    pdofs = liquid.pressure_dofs[top_row]
    val, (d_pressure, d_nodes) = _LOAD_GRAD(jnp.asarray(u_liquid[pdofs]), jnp.asarray(xe))
    d_pressure, d_nodes = np.asarray(d_pressure), np.asarray(d_nodes)
    grad = np.zeros(problem.n)
    np.add.at(grad, pdofs.reshape(-1), d_pressure.reshape(-1))
    # chain rule to roll B's nodes: dx_a/db = [[1, 0], [s h_A', 1 - s]]
    column = conn // gap.n_rows
    s_node = gap.s[conn % gap.n_rows]
    slope_a = roll_a_slope(b[:, 0])[column]
    d_bottom = np.zeros((gap.n_columns, 2))
    np.add.at(d_bottom[:, 0], column.reshape(-1),
              (d_nodes[..., 0] + d_nodes[..., 1] * s_node * slope_a).reshape(-1))
    np.add.at(d_bottom[:, 1], column.reshape(-1), (d_nodes[..., 1] * (1.0 - s_node)).reshape(-1))
    grad[problem.n_liquid: problem.n_liquid + problem.n_cover] += (
        problem.surface_map.T @ d_bottom.reshape(-1))
    return float(val), grad, float(-2.0 * d_bottom[:, 1].sum())  # bottom moves by (0, -2) dH0


class LoadedNip:
    """The augmented system ``G(z, W)`` of a prescribed load W (units mu V).

    ``z = [y, H0]``; ``load_scale`` ``W_s > 0`` scales the load row. Methods take the
    load ``w`` as the continuation parameter.
    """

    def __init__(self, problem: CoupledNipProblem, load_scale: float) -> None:
        if not load_scale > 0:
            raise InputError("load", f"the load scale must be > 0, got {load_scale}")
        self.problem = problem
        self.ws = float(load_scale)

    @property
    def P(self) -> CoupledNipProblem:
        """The coupled problem (older name of :attr:`problem`)."""
        return self.problem

    def residual(self, z: np.ndarray, w: float) -> np.ndarray:
        y, h0 = z[:-1], float(z[-1])
        load, _, _ = load_and_gradient(self.problem, y, h0)
        return np.concatenate([self.problem.residual(y, h0), [(load - w) / self.ws]])

    def jacobian(self, z: np.ndarray, w: float) -> Any:
        y, h0 = z[:-1], float(z[-1])
        J = self.problem.jacobian(y, h0)
        _, dload_dy, dload_dh0 = load_and_gradient(self.problem, y, h0)
        dF_dh0 = self.problem.dF_dh0(y, h0)
        return sp.bmat([[J, sp.csr_matrix(dF_dh0[:, None])],
                        [sp.csr_matrix(dload_dy[None, :] / self.ws),
                         sp.csr_matrix([[dload_dh0 / self.ws]])]], format="csr")

    def d_load(self, z: np.ndarray, w: float) -> np.ndarray:
        out = np.zeros(z.size)
        out[-1] = -1.0 / self.ws
        return out

    def admissible(self, z: np.ndarray, w: float) -> bool:
        return bool(np.isfinite(z[-1])) and self.problem.admissible(z[:-1], float(z[-1]))

    def solve(self, y0: np.ndarray, h0: float, w: float) -> tuple[np.ndarray, float, Any]:
        """Newton on the augmented system from ``(y0, h0)``; continuation in W if it fails.

        Returns ``(y, H0, NewtonResult)``; raises :class:`ConvergenceError`.
        """
        from ._solve import DEFAULT_NEWTON

        z0 = np.concatenate([y0, [h0]])
        # [F; L] has one border, its arclength system two: block elimination with the
        # factors of F_y either way (rollnip.numerics.linear)
        lin = self.problem.linear_solver()
        res = newton(lambda z: self.residual(z, w), lambda z: self.jacobian(z, w), z0,
                     DEFAULT_NEWTON, linear_solver=lin, norm=vector_norm,
                     admissible=lambda z: self.admissible(z, w))
        if res.converged:
            return res.x[:-1], float(res.x[-1]), res
        w0 = load_and_gradient(self.problem, y0, h0)[0]
        with progress.stage("W/(mu V)"):
            branch = continuation(self.residual, self.jacobian, self.d_load, z0, w0, [w],
                                  ContinuationOptions(initial_step=0.1, max_step=1.0,
                                                      min_step=1e-4, newton=DEFAULT_NEWTON),
                                  admissible=self.admissible, linear_solver=lin)
        if not branch.completed:
            raise ConvergenceError(f"prescribed load W = {w:g}: continuation in the load "
                                   f"stopped at W = {branch.last_converged:g} "
                                   f"({branch.message})", branch.last_converged)
        pt = branch.points[-1]
        return pt.y[:-1], float(pt.y[-1]), pt.newton


def solve_for_load(load: float, es: float, ratio: float = 0.0, de: float | None = None,
                   thickness: float = 0.05, *, h0_guess: float = 0.0, **kwargs: Any) -> Any:
    """The coupled nip carrying the load per unit width ``load`` (= int p dx, mu V).

    Solves the nip at ``h0_guess`` (:func:`solve_nip`, same keyword arguments:
    cover, extent, re, speed_ratio, mesh, nip_length, modes, law), then the
    augmented system with H0 as an unknown. Returns a :class:`NipResult`
    whose ``h0`` is the gap found. Raises :class:`ConvergenceError`.
    """
    from ._solve import _result, solve_nip

    if not (np.isfinite(load) and load != 0.0):
        raise InputError("load", f"the prescribed load must be finite and non-zero, got {load}")
    start = solve_nip(h0_guess, es, ratio, de, thickness, **kwargs)
    problem = start.problem
    assert problem is not None and start.state is not None
    y, h0, res = LoadedNip(problem, abs(load)).solve(start.state, start.h0, float(load))
    out = _result(problem, y, h0, res, start.cover, {})
    if not abs(out.load - load) <= 1e-8 * abs(load):
        raise ConvergenceError(f"prescribed load W = {load:g}: reached {out.load:g}", h0)
    return out
