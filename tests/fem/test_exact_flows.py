"""Couette and Poiseuille flows are in the discrete space: reproduced to round-off."""

from __future__ import annotations

import numpy as np
import pytest

from rollnip.fem import FlowOptions, GapMesh, NavierStokesProblem
from rollnip.numerics.newton import NewtonOptions, newton

H, L, X0 = 0.8, 2.0, -0.5
U_B, U_T = 1.0, 0.35


def _parallelogram_mesh(n_x=5, n_y=3, shear=0.3):
    """Uniform stations, spines tilted by ``shear``: every element is a parallelogram."""
    x = X0 + np.linspace(0.0, L, 2 * n_x + 1)
    bottom = np.column_stack([x, np.zeros_like(x)])
    top = np.column_stack([x + shear, np.full_like(x, H)])
    return GapMesh(n_x, n_y, bottom, top, np.linspace(0.0, 1.0, 2 * n_y + 1))


def _exact(grad_p):
    g = -grad_p

    def vel(pts):
        y = pts[..., 1]
        u = U_B * (1 - y / H) + U_T * y / H + 0.5 * g * y * (H - y)
        return np.stack([u, np.zeros_like(u)], axis=-1)

    def traction(pts, n):  # T n with p = grad_p (x - X0 - shear/2 ... ) handled by caller
        y = pts[..., 1]
        dudy = (U_T - U_B) / H + 0.5 * g * (H - 2 * y)
        p = grad_p * (pts[..., 0] - X0)
        txx, txy = -p, dudy
        return np.stack([txx * n[..., 0] + txy * n[..., 1], txy * n[..., 0] - p * n[..., 1]],
                        axis=-1)
    return vel, traction


def _solve(mesh, grad_p, outflow):
    vel, traction = _exact(grad_p)
    if outflow == "traction_free":
        opts = FlowOptions(re=3.0, outflow=outflow)
        edge = traction
    else:  # do-nothing: only the end pressures are data (p = grad_p (x - X0))
        opts = FlowOptions(re=3.0, outflow=outflow, p_inlet=0.0, p_outlet=grad_p * L)
        edge = None
    prob = NavierStokesProblem(mesh, vel(mesh.top), vel(mesh.bottom), opts, edge_traction=edge)
    res = newton(prob.residual, prob.jacobian, prob.initial_state(),
                 NewtonOptions(atol=1e-13, rtol=1e-14))
    return prob, res, vel


@pytest.mark.parametrize("outflow", ["traction_free", "fully_developed"])
@pytest.mark.parametrize("grad_p", [0.0, -1.7])
def test_couette_poiseuille_flow_is_reproduced_to_round_off(outflow, grad_p):
    mesh = _parallelogram_mesh(shear=0.0 if outflow == "fully_developed" else 0.3)
    prob, res, vel = _solve(mesh, grad_p, outflow)
    assert res.converged
    v = prob.velocity(res.x)
    assert np.abs(v - vel(mesh.nodes)).max() < 1e-12
    # pressure: p = grad_p (x - X0) exactly, at every element centre and slope
    pc = prob.pressure_coefficients(res.x)
    xc = mesh.nodes[mesh.elements[:, 4]]
    assert np.abs(pc[:, 0] - grad_p * (xc[:, 0] - X0)).max() < 1e-11
    q_exact = 0.5 * (U_B + U_T) * H - grad_p * H**3 / 12
    assert np.allclose(prob.section_fluxes(res.x), q_exact, rtol=0, atol=1e-13)
