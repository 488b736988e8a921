r"""Outputs of a liquid state: functions of a :class:`NavierStokesProblem`, a state and roll B.

Section fluxes, the pressure and load on roll A, the consistent wall forces, the
pointwise traction on roll B and the nodal pressure for plots. Each takes the
problem (its mesh, numbering and element map), the state ``u`` and ``bottom`` (roll
B's boundary nodes, default the mesh's): the same arguments as the equations, so
any problem built on a gap mesh (the rigid nip, the coupled nip's liquid) has them.
Units: lengths R, velocity V, pressure mu V / R, forces per unit width mu V.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

import numpy as np

from ._assembly import assemble_vector
from ._element import (
    EDGE_NODES,
    gauss_legendre,
    map_to_physical,
    pressure_basis_physical,
    shape_q2,
    shape_q2_grad,
)

if TYPE_CHECKING:
    from ._navier_stokes import NavierStokesProblem

__all__ = ["load_a", "nodal_pressure", "roll_b_traction", "section_fluxes", "wall_force",
           "wall_pressure_a"]


def section_fluxes(problem: NavierStokesProblem, u: np.ndarray,
                   bottom: np.ndarray | None = None) -> np.ndarray:
    """Volume flux ``int v . n ds`` (n towards +x) through every element-end spine.

    Shape ``(n_x + 1,)``: the inlet, the n_x - 1 interior element ends, the
    outlet. P1-disc holds ``int_K div v = 0`` in every element and the walls
    carry no flux, so they agree to round-off.
    """
    xe = problem.element_nodes(bottom)
    v = problem.velocity(u)[problem.mesh.elements]  # (ne, 9, 2)
    s, w = gauss_legendre(3)
    out = np.empty(problem.mesh.n_x + 1)
    for k, side in enumerate((-1.0, 1.0)):
        pts = np.column_stack([np.full(3, side), s])
        n_sh, d_sh = shape_q2(pts), shape_q2_grad(pts)
        vq = np.einsum("qa,eai->eqi", n_sh, v)
        t = np.einsum("qa,eai->eqi", d_sh[..., 1], xe)
        flux_e = np.einsum("q,eq->e", w, vq[..., 0] * t[..., 1] - vq[..., 1] * t[..., 0])
        col = flux_e.reshape(problem.mesh.n_x, problem.mesh.n_y).sum(axis=1)
        if k == 0:
            out[:-1] = col
        else:
            out[-1] = col[-1]
    return out


def wall_pressure_a(problem: NavierStokesProblem, u: np.ndarray,
                    bottom: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Pressure on roll A at its nodes: ``x, p (2 n_x + 1,)`` (element ends averaged)."""
    e = problem.mesh.roll_a_elements
    xe = problem.element_nodes(bottom)[e]
    top = xe[:, EDGE_NODES["top"], :]  # (nx, 3, 2)
    pc = problem.pressure_coefficients(u)[e]
    psi = np.asarray(pressure_basis_physical(top, xe))
    pe = np.einsum("eqk,ek->eq", psi, pc)  # (nx, 3)
    ncol = problem.mesh.n_columns
    p = np.zeros(ncol)
    cnt = np.zeros(ncol)
    idx = 2 * np.arange(problem.mesh.n_x)[:, None] + np.arange(3)[None, :]
    x = np.zeros(ncol)
    x[idx] = top[..., 0]  # roll A's nodes where they are (they may slide with roll B)
    np.add.at(p, idx, pe)
    np.add.at(cnt, idx, 1.0)
    return x, p / cnt


def load_a(problem: NavierStokesProblem, u: np.ndarray,
           bottom: np.ndarray | None = None) -> float:
    """``int p dx`` along roll A (3-point Gauss on each wall element edge)."""
    e = problem.mesh.roll_a_elements
    xe = problem.element_nodes(bottom)[e]
    s, w = gauss_legendre(3)
    pts = np.column_stack([s, np.ones(3)])
    xq = np.einsum("qa,eai->eqi", shape_q2(pts), xe)
    dxdxi = np.einsum("qa,ea->eq", shape_q2_grad(pts)[..., 0], xe[..., 0])
    pq = np.einsum("eqk,ek->eq", np.asarray(pressure_basis_physical(xq, xe)),
                   problem.pressure_coefficients(u)[e])
    return float(np.sum(w * pq * dxdxi))


def reactions(problem: NavierStokesProblem, u: np.ndarray,
              bottom: np.ndarray | None = None) -> np.ndarray:
    """The element residuals assembled into every row, the prescribed ones too: on a
    wall's rows, the consistent nodal reactions (the liquid's force on it, negated)."""
    rv, rb = problem.element_residuals(u, bottom)
    return assemble_vector(np.concatenate([rv, rb]),
                           np.concatenate([problem.dofs, problem.dofs[problem.edge_elements]]),
                           problem.n_dofs)


def wall_force(problem: NavierStokesProblem, u: np.ndarray, wall: Literal["a", "b"] = "a",
               bottom: np.ndarray | None = None, full: np.ndarray | None = None
               ) -> np.ndarray:
    """Net force ``(F_x, F_y)`` of the liquid on a roll from the consistent reactions
    (``full``: :func:`reactions` at this state, if already evaluated)."""
    if full is None:
        full = reactions(problem, u, bottom)
    nodes = problem.mesh.roll_a_nodes if wall == "a" else problem.mesh.roll_b_nodes
    return -full[problem.velocity_dofs[nodes]].sum(axis=0)


def roll_b_traction(problem: NavierStokesProblem, u: np.ndarray,
                    bottom: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Liquid traction on roll B's surface at 3 Gauss points per wall element edge.

    Returns points ``x (n_x, 3, 2)``, traction ``t = T m (n_x, 3, 2)`` with ``m``
    roll B's outward unit normal (into the liquid; ``t = -p m + ...``, so the
    pressure pushes the cover in) and quadrature weights ``ds (n_x, 3)``
    (``sum(t * ds)`` approximates the force on roll B). This pointwise trace
    converges slowly near the traction-free corners (measured: its x-force is
    1-2% of ``int |t_x| ds`` off the consistent reaction); for forces, and
    for the coupling, use the consistent nodal reactions (:meth:`wall_force`,
    or the rows left free by ``impose_roll_b=False``).
    """
    e = problem.mesh.roll_b_elements
    xe = problem.element_nodes(bottom)[e]
    s, w = gauss_legendre(3)
    pts = np.column_stack([s, -np.ones(3)])
    n_sh, d_sh = shape_q2(pts), shape_q2_grad(pts)
    xq, jac, _, grad = map_to_physical(xe, n_sh, d_sh)
    v = problem.velocity(u)[problem.mesh.elements[e]]
    g = np.einsum("eai,eqaj->eqij", v, grad)
    p = np.einsum("eqk,ek->eq", np.asarray(pressure_basis_physical(xq, xe)),
                  problem.pressure_coefficients(u)[e])
    tan = jac[..., :, 0]  # dx/dxi along the wall
    ds = np.linalg.norm(tan, axis=-1)
    m = np.stack([-tan[..., 1], tan[..., 0]], axis=-1) / ds[..., None]
    stress = g + np.swapaxes(g, -1, -2) - p[..., None, None] * np.eye(2)
    return xq, np.einsum("eqij,eqj->eqi", stress, m), w * ds


def nodal_pressure(problem: NavierStokesProblem, u: np.ndarray,
                   bottom: np.ndarray | None = None) -> np.ndarray:
    """P1-disc pressure evaluated at the nodes and averaged over elements (for plots/VTU)."""
    return averaged_nodal_pressure(problem.element_nodes(bottom), problem.mesh.elements,
                                   problem.pressure_coefficients(u), problem.mesh.n_nodes)


def averaged_nodal_pressure(x_elements: np.ndarray, elements: np.ndarray,
                            coefficients: np.ndarray, n_nodes: int) -> np.ndarray:
    """The P1-disc pressure ``coefficients (ne, 3)`` at every node of ``elements (ne, 9)``
    (nodes ``x_elements (ne, 9, 2)``), averaged over the elements that share the node."""
    pe = np.einsum("eak,ek->ea", np.asarray(pressure_basis_physical(x_elements, x_elements)),
                   coefficients)
    p = np.bincount(elements.ravel(), pe.ravel(), minlength=n_nodes)
    return p / np.bincount(elements.ravel(), minlength=n_nodes)
