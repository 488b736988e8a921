r"""The liquid on a gap whose roll-A nodes slide along roll A above the cover's surface nodes.

The cover's surface nodes move with the material, ``x_s = X_s + u_s``; near
an interference the tangential displacement ``u_t`` reaches ~1e-2 R (the
incompressible layer is squeezed out of the contact), larger than the
liquid elements at the nip. With roll A's nodes fixed
(:class:`rollnip.fem.GapMesh`) the spines then lean over and the liquid
elements invert (docs/ehl.md, "Sliding roll-A nodes"). Here roll A's node ``i``
sits on roll A's circle at the same x as roll B's node ``i``::

    a_i = (b_ix, h_A(b_ix)),  h_A(x) = 1 - sqrt(1 - x^2)  (centre (0, 1), radius 1)
    x_ij = (1 - s_j) b_i + s_j a_i

so the spines stay vertical. Roll A's nodal velocities (rigid rotation
about its centre, surface speed S) are evaluated at the moved nodes, so the
no-slip data depend on ``b`` too; the shape Jacobian includes both.
Everything else (element kernels, numbering, outputs) is
:class:`rollnip.fem.NavierStokesProblem`.
"""

from __future__ import annotations

import numpy as np

from ..fem import FlowOptions, GapMesh, NavierStokesProblem

__all__ = ["SlidingGapProblem", "roll_a_height", "roll_a_slope"]


def roll_a_height(x: np.ndarray) -> np.ndarray:
    """``y`` of roll A (centre (0, 1), radius 1) above ``x`` (no cancellation), in R.

    >>> round(float(roll_a_height(np.array([0.6]))[0]), 15)  # 1 - sqrt(1 - 0.36)
    0.2
    """
    return x * x / (1.0 + np.sqrt(1.0 - x * x))


def roll_a_slope(x: np.ndarray) -> np.ndarray:
    """``dy/dx`` of roll A's surface above ``x`` (:func:`roll_a_height`)."""
    return x / np.sqrt(1.0 - x * x)


class SlidingGapProblem(NavierStokesProblem):
    """:class:`NavierStokesProblem` with roll A's nodes above roll B's (vertical spines).

    ``mesh`` the gap (its ``bottom`` only sets the initial roll B boundary),
    ``speed_ratio`` S = V_A / V_B (roll A's surface speed in V_B), ``options`` the
    liquid's :class:`FlowOptions`. Roll B's velocity dofs are left to the coupled
    model (``impose_roll_b=False``); every method takes roll B's boundary nodes
    ``bottom (n_columns, 2)`` (liquid frame, in R).
    """

    def __init__(self, mesh: GapMesh, speed_ratio: float, options: FlowOptions) -> None:
        self.speed_ratio = float(speed_ratio)
        super().__init__(mesh, self._va(mesh.bottom), None, options, impose_roll_b=False)

    # geometry -----------------------------------------------------------------------
    @staticmethod
    def top_for(bottom: np.ndarray) -> np.ndarray:
        xb = np.asarray(bottom)[:, 0]
        return np.column_stack([xb, roll_a_height(xb)])

    def _va(self, bottom: np.ndarray) -> np.ndarray:
        top = self.top_for(bottom)
        return self.speed_ratio * np.column_stack([1.0 - top[:, 1], top[:, 0]])

    def nodes_for(self, bottom: np.ndarray) -> np.ndarray:
        b = np.asarray(bottom, dtype=float)
        s = self.mesh.s
        x = (1.0 - s)[None, :, None] * b[:, None, :] + s[None, :, None] * self.top_for(b)[:, None]
        return x.reshape(-1, 2)

    def element_nodes(self, bottom: np.ndarray | None = None) -> np.ndarray:
        b = self.mesh.bottom if bottom is None else bottom
        return self.nodes_for(b)[self.mesh.elements]

    def gap(self, bottom: np.ndarray) -> np.ndarray:
        """Vertical film thickness at every station (spine length)."""
        return np.linalg.norm(self.top_for(bottom) - np.asarray(bottom), axis=1)

    def admissible(self, bottom: np.ndarray | None = None) -> bool:
        from ..fem import mesh_is_valid

        b = self.mesh.bottom if bottom is None else bottom
        return mesh_is_valid(self.nodes_for(b), self.mesh.elements)

    # equations ----------------------------------------------------------------------
    def _set(self, bottom: np.ndarray | None) -> None:
        self.g = self._va(self.mesh.bottom if bottom is None else np.asarray(bottom)).reshape(-1)

    def residual(self, u: np.ndarray, bottom: np.ndarray | None = None) -> np.ndarray:
        self._set(bottom)
        return super().residual(u, bottom)

    def residual_and_element_jacobians(self, u: np.ndarray, bottom: np.ndarray | None = None
                                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        self._set(bottom)
        return super().residual_and_element_jacobians(u, bottom)

    def spine_chain(self, bottom: np.ndarray | None = None) -> np.ndarray:
        """Sliding spines: ``d x_ij / d b_i = [[1, 0], [s_j h_A'(b_ix), 1 - s_j]]``."""
        b = self.mesh.bottom if bottom is None else np.asarray(bottom)
        mesh = self.mesh
        conn = mesh.elements
        s_node = mesh.s[conn % mesh.n_rows]  # (ne, 9)
        slope_a = roll_a_slope(b[:, 0])[conn // mesh.n_rows]  # (ne, 9)
        chain = np.zeros(conn.shape + (2, 2))
        chain[..., 0, 0] = 1.0
        chain[..., 1, 0] = s_node * slope_a
        chain[..., 1, 1] = 1.0 - s_node
        return chain

    def shape_dirichlet(self, bottom: np.ndarray | None = None
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Roll A's Dirichlet rows ``u - g(a(b))``, ``g = S (1 - h_A(x), x)`` at ``x = b_x``:
        ``-dg/db_ix = -S (-h_A', 1)``."""
        b = self.mesh.bottom if bottom is None else np.asarray(bottom)
        ncol = self.mesh.n_columns
        dofs_a = self.velocity_dofs[self.mesh.roll_a_nodes]  # (ncol, 2)
        rows = np.concatenate([dofs_a[:, 0], dofs_a[:, 1]])
        cols = np.concatenate([2 * np.arange(ncol), 2 * np.arange(ncol)])
        vals = np.concatenate([self.speed_ratio * roll_a_slope(b[:, 0]),
                               -self.speed_ratio * np.ones(ncol)])
        return rows, cols, vals
