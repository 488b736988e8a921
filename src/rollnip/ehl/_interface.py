r"""No liquid through the cover surface: zero net flux through every surface edge.

The liquid's velocity on the cover, ``v_B`` (Q2 on the surface nodes), is the weighted
L2 projection of the cover's material velocity ``v_c = (dx_s/dxi) / (ds/dxi)``:
``M v_B = D x_s`` (:mod:`._coupled`). ``v_c`` is tangent to the discrete deformed
surface, its projection is not, so liquid crossed the kinked Q2 surface (the flux
through the nip's sections differed by 1-1.7% on the default mesh). Since the P1-disc
pressure makes ``int_K div v = 0`` exact in every element and roll A's rigid velocity
carries no net flux through any of its edges (its nodes lie on the roll), the flux
through a section changes only by the flux through the cover edges between sections.
So the projection is taken in the space of velocities with zero net flux through every
surface edge ``e`` (nodes ``2e, 2e+1, 2e+2``)::

    flux_e(v, x) = int_e v x dx/dxi dxi = sum_ab T_ab (v_a x x_b) = 0,
    T_ab = int N_a dN_b/dxi dxi  (exact with 3 Gauss points),  a x b = a_x b_y - a_y b_x,

a constrained least-squares problem whose multipliers ``mu_e`` are unknowns::

    M v - D x + sum_e mu_e c_e(x) = 0,   c_(e,a) = d flux_e / d v_a = sum_b T_ab R x_b,
    flux_e(v, x) = 0,                    R x = (x_y, -x_x).

The constraint is invariant to a rigid shift of the surface (only ``dx/dxi`` enters),
so it does not depend on H0. The liquid's reaction on the cover is unchanged (the
consistent nodal force of the liquid rows at roll B). This class gives the residual
terms and the exact Jacobian entries in local numbering (velocity and position
components ``2 node + i``, edges ``e``); the coupled problem places them.

Example: a straight surface moving along itself carries no flux, and the constraint's
derivatives match finite differences:

>>> import numpy as np
>>> c = EdgeFluxConstraint(5)
>>> x = np.column_stack([np.linspace(0.0, 1.0, 5), np.zeros(5)])
>>> v = np.tile([1.0, 0.0], (5, 1))
>>> c.fluxes(v, x).tolist()
[0.0, 0.0]
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..fem import gauss_legendre, lagrange_1d

__all__ = ["EdgeFluxConstraint", "interface_matrices", "line_flux"]

_R = np.array([[0.0, 1.0], [-1.0, 0.0]])  # R x = (x_y, -x_x)


class EdgeFluxConstraint:
    """Zero net flux through each Q2 edge of a surface of ``n_columns`` nodes."""

    def __init__(self, n_columns: int) -> None:
        if n_columns < 3 or n_columns % 2 == 0:
            raise ValueError(f"a Q2 surface has an odd number >= 3 of nodes, got {n_columns}")
        self.n_columns = int(n_columns)
        self.n_edges = (n_columns - 1) // 2
        #: nodes of every edge ``(n_edges, 3)``
        self.edges = 2 * np.arange(self.n_edges)[:, None] + np.arange(3)
        g, w = gauss_legendre(3)
        N, dN = lagrange_1d(g)
        #: ``T_ab = int N_a dN_b/dxi dxi`` (3, 3)
        self.T = np.einsum("g,ga,gb->ab", w, N, dN)
        self._pattern = self._build_pattern()

    # ---------------------------------------------------------------- values
    def fluxes(self, v: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Net flux ``(n_edges,)`` of the velocity ``v (n_columns, 2)`` through each edge of
        the surface ``x (n_columns, 2)`` (the sign of ``v x dx/dxi``)."""
        ve, xe = np.asarray(v)[self.edges], np.asarray(x)[self.edges]  # (E, 3, 2)
        cross = ve[:, :, None, 0] * xe[:, None, :, 1] - ve[:, :, None, 1] * xe[:, None, :, 0]
        return np.einsum("ab,eab->e", self.T, cross)

    def normals(self, x: np.ndarray) -> np.ndarray:
        """``c_(e,a) = d flux_e / d v_a = sum_b T_ab R x_b``, ``(n_edges, 3, 2)``."""
        return np.einsum("ab,ebk,ik->eai", self.T, np.asarray(x)[self.edges], _R)

    def velocity_rows(self, x: np.ndarray, mu: np.ndarray) -> np.ndarray:
        """``sum_e mu_e c_e`` on the nodes, ``(n_columns, 2)``: the multipliers' term in the
        velocity rows."""
        out = np.zeros((self.n_columns, 2))
        np.add.at(out, self.edges, np.asarray(mu)[:, None, None] * self.normals(x))
        return out

    # ---------------------------------------------------------------- Jacobian
    def _build_pattern(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        E, e = self.n_edges, self.edges
        comp = np.arange(2)
        # velocity rows (node a, i) x positions (node b, k): (E, a, i, b, k)
        rows_vx = np.broadcast_to((2 * e[:, :, None, None, None] + comp[:, None, None]),
                                  (E, 3, 2, 3, 2))
        cols_vx = np.broadcast_to((2 * e[:, None, None, :, None] + comp), (E, 3, 2, 3, 2))
        # velocity rows (a, i) x multiplier e: (E, a, i)
        rows_vm = 2 * e[:, :, None] + comp
        cols_vm = np.broadcast_to(np.arange(E)[:, None, None], (E, 3, 2))
        # flux rows e x velocities / positions (b, k): (E, b, k)
        rows_f = np.broadcast_to(np.arange(E)[:, None, None], (E, 3, 2))
        cols_f = 2 * e[:, :, None] + comp
        return {"v_x": (rows_vx.reshape(-1), cols_vx.reshape(-1)),
                "v_mu": (rows_vm.reshape(-1), cols_vm.reshape(-1)),
                "flux_v": (rows_f.reshape(-1), cols_f.reshape(-1)),
                "flux_x": (rows_f.reshape(-1), cols_f.reshape(-1))}

    def pattern(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Local (rows, cols) of the four Jacobian blocks, in the order of :meth:`values`:
        ``v_x`` (velocity rows x positions), ``v_mu`` (velocity rows x multipliers),
        ``flux_v`` (flux rows x velocities), ``flux_x`` (flux rows x positions)."""
        return self._pattern

    def values(self, v: np.ndarray, x: np.ndarray, mu: np.ndarray) -> dict[str, np.ndarray]:
        """Values of the Jacobian blocks of :meth:`pattern` at ``(v, x, mu)``."""
        c = self.normals(x)  # (E, 3, 2)
        v_x = np.asarray(mu)[:, None, None, None, None] * np.einsum(
            "ab,ik->aibk", self.T, _R)[None]
        # d flux_e / d x_b = sum_a T_ab d(v_a x x_b)/dx_b = -sum_a T_ab R v_a
        flux_x = -np.einsum("ab,eai,ki->ebk", self.T, np.asarray(v)[self.edges], _R)
        return {"v_x": v_x.reshape(-1), "v_mu": c.reshape(-1), "flux_v": c.reshape(-1),
                "flux_x": flux_x.reshape(-1)}


def interface_matrices(stations: np.ndarray) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """The weak no-slip's matrices on a Q2 surface whose nodes sit at the reference arc
    lengths ``stations``: ``M_ab = int N_a N_b dS``, ``D_ab = int N_a dN_b/dxi dxi``
    (scalar, ``(n, n)``; ``M v = D x`` is the projection of the material velocity)."""
    g, w = gauss_legendre(3)
    N, dN = lagrange_1d(g)  # (3 gauss, 3 nodes)
    s = np.asarray(stations, dtype=float)
    n_edges = (s.size - 1) // 2
    idx = 2 * np.arange(n_edges)[:, None] + np.arange(3)  # (n_edges, 3) columns
    dsdxi = s[idx] @ dN.T  # (n_edges, 3 gauss)
    mass_e = np.einsum("g,eg,ga,gb->eab", w, dsdxi, N, N)
    tangent_e = np.broadcast_to(np.einsum("g,ga,gb->ab", w, N, dN), mass_e.shape)
    rows = np.broadcast_to(idx[:, :, None], mass_e.shape).reshape(-1)
    cols = np.broadcast_to(idx[:, None, :], mass_e.shape).reshape(-1)
    shape = (s.size, s.size)
    mass = sp.csr_matrix((mass_e.reshape(-1), (rows, cols)), shape=shape)
    tangent = sp.csr_matrix((np.asarray(tangent_e).reshape(-1), (rows, cols)), shape=shape)
    return mass, tangent


def line_flux(x: np.ndarray, v: np.ndarray) -> float:
    """Flux ``int v x dx/dxi dxi`` of the Q2 velocities ``v (n, 2)`` through the Q2 line
    ``x (n, 2)`` (n odd; polynomial, so exact by 3-point Gauss): positive to the right
    of the line's direction."""
    g, w = gauss_legendre(3)
    N, dN = lagrange_1d(g)
    n_e = (x.shape[0] - 1) // 2
    idx = 2 * np.arange(n_e)[:, None] + np.arange(3)
    t = np.einsum("ga,eai->egi", dN, np.asarray(x)[idx])
    vq = np.einsum("ga,eai->egi", N, np.asarray(v)[idx])
    return float(np.sum(w * (vq[..., 0] * t[..., 1] - vq[..., 1] * t[..., 0])))
