"""Manufactured solution on a curved mapped strip (shared by the FEM tests)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

import rollnip.fem  # noqa: F401  (float64)
from rollnip.fem import (
    FlowOptions,
    GapMesh,
    NavierStokesProblem,
    gauss_2d,
    map_to_physical,
    pressure_basis_physical,
    shape_q2,
    shape_q2_grad,
)
from rollnip.numerics.newton import NewtonOptions, newton

K = 1.3


def velocity_exact(x):
    # divergence free: u = d(psi)/dy, v = -d(psi)/dx with psi = sin(K x) cos(K y) exp(x/2)
    def psi(z):
        return jnp.sin(K * z[0]) * jnp.cos(K * z[1]) * jnp.exp(0.5 * z[0])
    g = jax.grad(psi)(x)
    return jnp.array([g[1], -g[0]])


def pressure_exact(x):
    return jnp.cos(1.1 * x[0]) * jnp.sin(0.9 * x[1]) + 0.3 * x[0]


def body_force(re):
    def f(x):
        gv = jax.jacfwd(velocity_exact)(x)

        def sym(z):
            gz = jax.jacfwd(velocity_exact)(z)
            return gz + gz.T
        dsym = jax.jacfwd(sym)(x)  # (i, j, k) d sym_ij / dx_k
        div = jnp.einsum("ijj->i", dsym)
        return re * gv @ velocity_exact(x) - div + jax.grad(pressure_exact)(x)
    fv = jax.jit(jax.vmap(f))
    return lambda pts: np.asarray(fv(pts.reshape(-1, 2))).reshape(pts.shape)


def _traction(x, n):
    # T n of the exact solution (loads the inlet and outlet)
    gv = jax.jacfwd(velocity_exact)(x)
    return (gv + gv.T) @ n - pressure_exact(x) * n


def _do_nothing_traction(x, n):
    # grad(v) n - p n of the exact solution: what the "fully developed" outflow term
    # (T n = grad(v)^T n + g) leaves to the prescribed g
    gv = jax.jacfwd(velocity_exact)(x)
    return gv @ n - pressure_exact(x) * n


_g_batched = jax.jit(jax.vmap(_traction))
_g_do_nothing = jax.jit(jax.vmap(_do_nothing_traction))
_v_batched = jax.jit(jax.vmap(velocity_exact))
_gv_batched = jax.jit(jax.vmap(jax.jacfwd(velocity_exact)))
_p_batched = jax.jit(jax.vmap(pressure_exact))


def edge_traction(x, n):
    return np.asarray(_g_batched(x.reshape(-1, 2), n.reshape(-1, 2))).reshape(x.shape)


def do_nothing_traction(x, n):
    return np.asarray(_g_do_nothing(x.reshape(-1, 2), n.reshape(-1, 2))).reshape(x.shape)


def curved_mesh(n: int) -> GapMesh:
    """n x n elements between two wavy walls, non-uniform stations: curved Q2 elements."""
    t = np.linspace(0.0, 1.0, 2 * n + 1)
    x = 0.2 + t + 0.15 * np.sin(np.pi * t) / np.pi  # smooth, non-uniform map
    bottom = np.column_stack([x, 0.12 * np.sin(2.0 * x)])
    top = np.column_stack([x + 0.1 * np.sin(x), 1.0 + 0.15 * np.cos(1.5 * x)])
    return GapMesh(n, n, bottom, top, np.linspace(0.0, 1.0, 2 * n + 1))


def solve_mms(n: int, re: float = 1.0, outflow: str = "traction_free"):
    """The manufactured solution on ``curved_mesh(n)`` with either outflow form."""
    mesh = curved_mesh(n)
    va = np.asarray(_v_batched(mesh.top))
    vb = np.asarray(_v_batched(mesh.bottom))
    traction = edge_traction if outflow == "traction_free" else do_nothing_traction
    prob = NavierStokesProblem(mesh, va, vb, FlowOptions(re=re, outflow=outflow),
                               body_force=body_force(re), edge_traction=traction)
    res = newton(prob.residual, prob.jacobian, prob.initial_state(),
                 NewtonOptions(atol=1e-11, rtol=1e-13))
    return prob, res


def errors(prob: NavierStokesProblem, u: np.ndarray) -> tuple[float, float, float]:
    """L2 velocity, H1-seminorm velocity and L2 pressure errors (5x5 Gauss)."""
    pts, w = gauss_2d(5)
    n_sh, d_sh = shape_q2(pts), shape_q2_grad(pts)
    xe = prob.mesh.nodes[prob.mesh.elements]
    xq, _, det, grad = map_to_physical(xe, n_sh, d_sh)
    v = prob.velocity(u)[prob.mesh.elements]
    vh = np.einsum("qa,eai->eqi", n_sh, v)
    gh = np.einsum("eai,eqaj->eqij", v, grad)
    ph = np.einsum("eqk,ek->eq", pressure_basis_physical(xq, xe),
                   prob.pressure_coefficients(u))
    flat = xq.reshape(-1, 2)
    ve = np.asarray(_v_batched(flat)).reshape(vh.shape)
    ge = np.asarray(_gv_batched(flat)).reshape(gh.shape)
    pe = np.asarray(_p_batched(flat)).reshape(ph.shape)
    wd = w * det
    l2 = np.sqrt(np.sum(wd * np.sum((vh - ve) ** 2, axis=-1)))
    h1 = np.sqrt(np.sum(wd * np.sum((gh - ge) ** 2, axis=(-1, -2))))
    pl2 = np.sqrt(np.sum(wd * (ph - pe) ** 2))
    return float(l2), float(h1), float(pl2)
