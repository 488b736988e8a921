"""Convergence rates of the liquid (rollnip.fem) as a table: discretisation, family, rates.

Rows: the manufactured solution on a curved mapped mesh (Q2/P1-disc, Re = 1, both
outflow forms), the rigid-roll nip's deviation from lubrication theory (~H0/R), and
the mesh convergence of its q* (Richardson). Add a case as one more row.
"""

from __future__ import annotations

from functools import partial

import numpy as np
import pytest

from rollnip.fem import solve_rigid_fem

from ._mms import errors, solve_mms
from ._rates import Rate, check_rate
from .test_rigid import EXTENT, q_lubrication


def manufactured_errors(h: np.ndarray, outflow: str = "traction_free") -> dict[str, np.ndarray]:
    """L2 velocity, H1 velocity and L2 pressure errors on ``curved_mesh(1/h)`` (Re = 1)."""
    out = []
    for n in np.rint(1.0 / h).astype(int):
        prob, res = solve_mms(int(n), re=1.0, outflow=outflow)
        assert res.converged
        out.append(errors(prob, res.x))
    e = np.array(out)
    return {"velocity L2": e[:, 0], "velocity H1": e[:, 1], "pressure L2": e[:, 2]}


def lubrication_deviation(h0s: np.ndarray, mesh: str = "default") -> dict[str, np.ndarray]:
    """``-(q*_FEM / q*_lubrication - 1)`` of rigid rolls (the FEM q* lies below)."""
    dev = np.array([solve_rigid_fem(h, EXTENT, mesh=mesh).q_star / q_lubrication(h, EXTENT) - 1
                    for h in h0s])
    assert np.all(dev < 0), dev
    return {"q* deviation": -dev}


def rigid_q_star_differences(h: np.ndarray) -> dict[str, np.ndarray]:
    """Differences of q* (H0/R = 1e-3) between successive meshes (16, 2) * 2^k / h[0]..."""
    meshes = [(int(round(16 / s)), int(round(2 / s))) for s in h / h[0]]
    q = np.array([solve_rigid_fem(1e-3, EXTENT, mesh=m).q_star for m in meshes])
    return {"q* differences": np.abs(np.diff(q)), "q": q}


def richardson_extrapolation(out: dict[str, np.ndarray]) -> None:
    """The extrapolated q* is within 1e-5 of the finest mesh's and of the default mesh's."""
    q = out["q"]
    order = np.log2((q[0] - q[1]) / (q[1] - q[2]))
    q_ext = q[2] + (q[2] - q[1]) / (2**order - 1)
    assert abs(q[2] - q_ext) < 1e-5 * q_ext
    assert abs(solve_rigid_fem(1e-3, EXTENT).q_star - q_ext) < 1e-5 * q_ext


RATES = [
    # Q2/P1-disc on a curved mapped mesh (tilted spines, non-uniform stations), n x n
    Rate("manufactured, traction-free outflow, curved mesh", manufactured_errors,
         (1 / 4, 1 / 8, 1 / 16),
         {"velocity L2": (2.8, 3.3), "velocity H1": (1.85, 2.2), "pressure L2": (1.85, 2.3)}),
    # the "do-nothing" outflow is not adjoint-consistent with the symmetric form: L2 ~2.2
    Rate("manufactured, fully developed outflow, curved mesh",
         partial(manufactured_errors, outflow="fully_developed"), (1 / 4, 1 / 8, 1 / 16),
         {"velocity L2": (2.0, 2.5), "velocity H1": (1.85, 2.2), "pressure L2": (1.85, 2.3)}),
    # rigid rolls: the 2D flow departs from lubrication theory like H0/R (default mesh)
    Rate("rigid rolls, q* against lubrication, H0/R", lubrication_deviation,
         (1e-3, 3e-3, 1e-2), {"q* deviation": (0.8, 1.3)}),
    Rate("rigid rolls, q* against lubrication, H0/R, fine mesh",
         partial(lubrication_deviation, mesh="fine"), (1e-4, 3e-4, 1e-3, 3e-3, 1e-2),
         {"q* deviation": (0.8, 1.3)}, slow=True),
    # mesh convergence of q* at H0/R = 1e-3, refinement ratio 2 in both directions
    Rate("rigid rolls, q* on meshes (16, 2), (32, 4), (64, 8)", rigid_q_star_differences,
         (1.0, 0.5, 0.25), {"q* differences": (2.5, 5.0)}, check=richardson_extrapolation),
]


@pytest.mark.parametrize("row", [r.param() for r in RATES])
def test_convergence_rate(row: Rate) -> None:
    check_rate(row)
