"""The reference element: 9-node biquadratic Lagrange (Q2) with a linear
discontinuous pressure (P1-disc), 3x3 Gauss quadrature.

Reference square ``[-1, 1]^2`` with coordinates ``(xi, eta)``.

Node ordering (tensor product, lexicographic, ``a = i + 3 j``)::

    eta
     ^   6 --- 7 --- 8
     |   |           |
     |   3     4     5
     |   |           |
     |   0 --- 1 --- 2   --> xi

``i`` is the xi index (xi = -1, 0, 1) and ``j`` the eta index. In the gap mesh
xi runs along x (downstream) and eta from roll B (eta = -1, nodes 0, 1, 2) to
roll A (eta = +1, nodes 6, 7, 8). ``VTK_QUAD9`` permutes to VTK/meshio "quad9"
order (corners counter-clockwise, then edge midpoints, then centre).

Pressure basis: **physical P1** on each element, written in the affine
coordinates of the element centre,
``psi = [1, s, t]`` with ``(s, t) = J_c^{-1} (x - x_c)``, ``x_c`` the centre
node and ``J_c`` the Jacobian of the map at ``(0, 0)``. It spans exactly
``{1, x, y}`` (the unmapped P1-disc; Boffi and Gastaldi 2002 show that the
mapped ``{1, xi, eta}`` can lose an order in pressure on general quadrilateral
meshes while the unmapped one keeps O(h^2); the fitted rates are in
docs/fem.md), and for a parallelogram it equals ``{1, xi, eta}``.
Writing it in ``J_c^{-1}`` keeps the three basis functions O(1) on elements
of aspect ratio 1e3 (the thin film), so the pressure unknowns are well
scaled. The first coefficient is the pressure at the element centre.
:func:`pressure_basis_reference` gives the mapped ``{1, xi, eta}`` for models
that prefer it (e.g. the cover's ``pi``).

Arrays are plain numpy, shaped ``(quadrature point, node)`` and
``(quadrature point, node, reference direction)``; the geometry helpers take
an array namespace ``xp`` (``numpy`` or ``jax.numpy``) and broadcast over any
leading axes, e.g. ``(element, quadrature point, ...)``.
"""

from __future__ import annotations

import functools
from types import ModuleType
from typing import Any

import numpy as np

from . import _jax  # noqa: F401  (float64 + compilation cache)

Array = Any  # numpy or jax array

N_NODES = 9
N_PRESSURE = 3
#: lexicographic (i + 3 j) -> VTK quad9 order
VTK_QUAD9 = np.array([0, 2, 8, 6, 1, 5, 7, 3, 4])
#: local nodes of the four edges, each ordered along the edge in increasing xi / eta
EDGE_NODES = {
    "bottom": np.array([0, 1, 2]),  # eta = -1 (roll B side in the gap mesh)
    "top": np.array([6, 7, 8]),  # eta = +1 (roll A side)
    "left": np.array([0, 3, 6]),  # xi = -1 (upstream)
    "right": np.array([2, 5, 8]),  # xi = +1 (downstream)
}
#: reference coordinates of the nine nodes, shape (9, 2)
NODE_COORDS = np.array([[xi, eta] for eta in (-1.0, 0.0, 1.0) for xi in (-1.0, 0.0, 1.0)])


def gauss_legendre(n: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """1D Gauss-Legendre points and weights ``(n,)`` on [-1, 1] (exact to degree 2n - 1).

    >>> p, w = gauss_legendre(3)
    >>> round(float(w.sum()), 12), round(float(w @ p**4), 12)
    (2.0, 0.4)
    """
    return _gauss_legendre(int(n))


@functools.lru_cache(maxsize=8)
def _gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    # computed once per order (leggauss solves an eigenproblem: 0.4 ms, which the
    # outputs paid several times per continuation point), shared read-only
    pts, wts = np.polynomial.legendre.leggauss(n)
    pts.setflags(write=False)
    wts.setflags(write=False)
    return pts, wts


def gauss_2d(n: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Tensor ``n x n`` Gauss rule: points ``(n*n, 2)`` (xi fastest), weights ``(n*n,)``."""
    p, w = gauss_legendre(n)
    xi, eta = np.meshgrid(p, p, indexing="xy")
    pts = np.column_stack([xi.ravel(), eta.ravel()])
    wts = np.outer(w, w).ravel()
    return pts, wts


def lagrange_1d(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Quadratic Lagrange functions on nodes (-1, 0, 1) and derivatives: each ``(n, 3)``."""
    s = np.asarray(s, dtype=float)
    val = np.stack([0.5 * s * (s - 1.0), 1.0 - s * s, 0.5 * s * (s + 1.0)], axis=-1)
    der = np.stack([s - 0.5, -2.0 * s, s + 0.5], axis=-1)
    return val, der


def shape_q2(points: np.ndarray) -> np.ndarray:
    """Values of the nine Q2 shape functions at reference ``points (n, 2)``: ``(n, 9)``.

    Node ``a = i + 3 j`` (module docstring); a partition of unity, 1 at its node:

    >>> N = shape_q2(NODE_COORDS)
    >>> bool(np.allclose(N, np.eye(9))), bool(np.allclose(shape_q2([[0.3, -0.7]]).sum(), 1.0))
    (True, True)
    """
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    lx, _ = lagrange_1d(pts[:, 0])
    ly, _ = lagrange_1d(pts[:, 1])
    return (ly[:, :, None] * lx[:, None, :]).reshape(pts.shape[0], 9)


def shape_q2_grad(points: np.ndarray) -> np.ndarray:
    """Reference derivatives ``dN_a/d(xi, eta)`` at ``points (n, 2)``: ``(n, 9, 2)``."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    lx, dx = lagrange_1d(pts[:, 0])
    ly, dy = lagrange_1d(pts[:, 1])
    dxi = (ly[:, :, None] * dx[:, None, :]).reshape(-1, 9)
    deta = (dy[:, :, None] * lx[:, None, :]).reshape(-1, 9)
    return np.stack([dxi, deta], axis=-1)


def pressure_basis_reference(points: np.ndarray) -> np.ndarray:
    """Mapped P1 basis ``[1, xi, eta]`` at reference ``points (n, 2)``: ``(n, 3)``."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    return np.column_stack([np.ones(pts.shape[0]), pts[:, 0], pts[:, 1]])


def map_to_physical(x_nodes: Array, shape: Array, dshape: Array,
                    xp: ModuleType = np) -> tuple[Array, Array, Array, Array]:
    """Isoparametric map of elements at quadrature points.

    ``x_nodes (..., 9, 2)`` nodal coordinates, ``shape (nq, 9)``,
    ``dshape (nq, 9, 2)`` from :func:`shape_q2` / :func:`shape_q2_grad`.
    Returns ``x_q (..., nq, 2)``, ``jac (..., nq, 2, 2)`` with
    ``jac[i, d] = dx_i/dxi_d``, ``det (..., nq)`` and the physical gradients
    ``grad (..., nq, 9, 2)`` with ``grad[q, a, i] = dN_a/dx_i``.
    """
    x_q = shape @ x_nodes
    jac = xp.swapaxes(x_nodes, -1, -2)[..., None, :, :] @ dshape  # (..., q, i, d)
    det = jac[..., 0, 0] * jac[..., 1, 1] - jac[..., 0, 1] * jac[..., 1, 0]
    inv = xp.stack([xp.stack([jac[..., 1, 1], -jac[..., 0, 1]], axis=-1),
                    xp.stack([-jac[..., 1, 0], jac[..., 0, 0]], axis=-1)], axis=-2)
    inv = inv / det[..., None, None]  # inv[d, i] = dxi_d/dx_i
    grad = dshape @ inv
    return x_q, jac, det, grad


_CENTRE_DSHAPE = shape_q2_grad(np.zeros((1, 2)))[0]  # (9, 2)


def centre_frame(x_nodes: Array, xp: ModuleType = np) -> tuple[Array, Array]:
    """Centre ``x_c (..., 2)`` and inverse centre Jacobian ``(..., 2, 2)`` of elements."""
    jac = xp.einsum("ad,...ai->...id", _CENTRE_DSHAPE, x_nodes)
    det = jac[..., 0, 0] * jac[..., 1, 1] - jac[..., 0, 1] * jac[..., 1, 0]
    inv = xp.stack([xp.stack([jac[..., 1, 1], -jac[..., 0, 1]], axis=-1),
                    xp.stack([-jac[..., 1, 0], jac[..., 0, 0]], axis=-1)], axis=-2)
    return x_nodes[..., 4, :], inv / det[..., None, None]


def pressure_basis_physical(x_q: Array, x_nodes: Array, xp: ModuleType = np) -> Array:
    """Physical P1 basis ``[1, s, t]``, ``(s, t) = J_c^{-1}(x - x_c)``, at physical points.

    ``x_q (..., nq, 2)`` points, ``x_nodes (..., 9, 2)`` the element; returns ``(..., nq, 3)``.
    On the element ``[0, 2] x [0, 1]`` (``x_c = (1, 0.5)``, ``J_c = diag(1, 0.5)``):

    >>> xe = np.column_stack([1 + NODE_COORDS[:, 0], 0.5 + 0.5 * NODE_COORDS[:, 1]])
    >>> pressure_basis_physical(np.array([[2.0, 1.0]]), xe).tolist()
    [[1.0, 1.0, 1.0]]
    """
    xc, inv = centre_frame(x_nodes, xp)
    st = xp.einsum("...di,...qi->...qd", inv, x_q - xc[..., None, :])
    ones = xp.ones(st.shape[:-1] + (1,), dtype=st.dtype)
    return xp.concatenate([ones, st], axis=-1)


class ReferenceElement:
    """Q2 / P1-disc tables at the ``n x n`` Gauss rule (default 3x3), as numpy arrays.

    ``points (nq, 2)``, ``weights (nq,)``, ``shape (nq, 9)``, ``dshape (nq, 9, 2)``,
    ``pressure_ref (nq, 3)`` (the mapped basis, for models that use it).
    """

    def __init__(self, n_gauss: int = 3) -> None:
        self.n_gauss = n_gauss
        self.points, self.weights = gauss_2d(n_gauss)
        self.shape = shape_q2(self.points)
        self.dshape = shape_q2_grad(self.points)
        self.pressure_ref = pressure_basis_reference(self.points)

    @property
    def n_points(self) -> int:
        return int(self.points.shape[0])


Q2 = ReferenceElement(3)
