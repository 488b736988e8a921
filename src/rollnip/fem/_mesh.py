"""Structured Q2 mesh of the liquid gap between roll A and roll B.

Lengths are scaled by R (= R_B). Roll A is a rigid circle of radius
``radius_a`` centred at ``(0, h0 + radius_a)``; roll B's surface is given by
its boundary nodes (the undeformed circle ``y = -(h0 + 1 - sqrt(1 - x^2))``
for rigid rolls, the cover's deformed surface later).

* Stations along x (:func:`nip_stations`): ``x = l sinh(t)``, ``t`` uniform,
  ``l`` the nip length (default ``sqrt(2 |h0|)``, the lubrication length of
  the parabolic gap): elements of size ~``l`` at the nip growing like
  ``|x|`` away from it, which follows the gap (``h ~ x^2``). The cover mesh
  reuses these stations so that the interface nodes match.
* Spines: node ``j`` of the column at station ``i`` lies on the straight
  segment from roll B's boundary node ``b_i`` to roll A's node ``a_i``:
  ``x_ij = (1 - s_j) b_i + s_j a_i``, ``s`` uniform in [0, 1] with
  ``2 n_y + 1`` nodes, i.e. a fixed number ``n_y`` of elements across the
  gap at every station, however thin the film. Interior positions are a
  (linear) differentiable function of the roll B nodes
  (:func:`spine_positions`, works with ``numpy`` and ``jax.numpy``), so the
  mesh follows the cover and Newton sees the shape sensitivities.
* Numbering along the strip: node ``(ix, iy)`` is ``ix (2 n_y + 1) + iy``,
  element ``(ex, ey)`` is ``ex n_y + ey``; local node ``i + 3 j`` of an
  element is global ``(2 ex + i, 2 ey + j)`` (see :mod:`._element`), xi along
  x, eta from roll B (eta = -1) to roll A (eta = +1).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import ModuleType
from typing import Any

import numpy as np

from .._errors import InputError
from . import _jax  # noqa: F401
from ._element import Q2, gauss_2d, map_to_physical, shape_q2_grad

Array = Any


def _ends(extent: float | tuple[float, float]) -> tuple[float, float]:
    """(X_in, X_out) from ``X`` or ``(X_in, X_out)``."""
    if isinstance(extent, tuple | list | np.ndarray):
        if len(extent) != 2:
            raise InputError("extent", f"give X or (X_in, X_out), got {extent}")
        return float(extent[0]), float(extent[1])
    return float(extent), float(extent)


def nip_stations(n_elements: int, extent: float | tuple[float, float],
                 nip_length: float | None) -> np.ndarray:
    """Nodal x-stations ``(2 n_elements + 1,)`` of a Q2 strip graded towards x = 0.

    ``extent`` is ``X`` (from -X to +X) or ``(X_in, X_out)`` (from -X_in to
    +X_out). ``nip_length`` is the grading length ``l`` (``x = l sinh(t)``,
    ``t`` uniform); ``None`` gives uniform stations. Element ends are the even
    entries, element mid-nodes the odd ones. Symmetric extents with any
    ``n_elements`` put a node at x = 0. Lengths in R.

    >>> x = nip_stations(4, 0.3, 0.05)
    >>> x.size, float(x[0]), float(x[4]), float(x[-1])
    (9, -0.3, 0.0, 0.3)
    """
    if n_elements < 1:
        raise InputError("n_x", f"need at least one element along x, got {n_elements}")
    x_in, x_out = _ends(extent)
    if not (x_in > 0.0 and x_out > 0.0):
        raise InputError("extent", f"inlet and outlet distances must be > 0, got {extent}")
    t = np.linspace(0.0, 1.0, 2 * n_elements + 1)
    if nip_length is None:
        return -x_in + (x_in + x_out) * t
    if not nip_length > 0.0:
        raise InputError("nip_length", f"must be > 0, got {nip_length}")
    t0, t1 = -np.arcsinh(x_in / nip_length), np.arcsinh(x_out / nip_length)
    x = nip_length * np.sinh(t0 + (t1 - t0) * t)
    x[0], x[-1] = -x_in, x_out
    return x


def spine_positions(bottom: Array, top: Array, s: Array, xp: ModuleType = np) -> Array:
    """Node positions ``(ncol * nrow, 2)`` on straight spines from ``bottom`` to ``top``.

    ``bottom, top (ncol, 2)`` boundary nodes (roll B, roll A), ``s (nrow,)``
    fractions in [0, 1]; ``xp`` is ``numpy`` or ``jax.numpy`` (differentiable).
    """
    x = (1.0 - s)[None, :, None] * bottom[:, None, :] + s[None, :, None] * top[:, None, :]
    return xp.reshape(x, (-1, 2))


def roll_a_surface(x: np.ndarray, h0: float, radius_a: float = 1.0) -> np.ndarray:
    """Points ``(n, 2)`` of roll A's surface above stations ``x``."""
    sag = x * x / (radius_a * (1.0 + np.sqrt(1.0 - (x / radius_a) ** 2)))  # no cancellation
    return np.column_stack([x, h0 + sag])


def roll_b_surface(x: np.ndarray, h0: float) -> np.ndarray:
    """Points ``(n, 2)`` of the undeformed roll B surface (radius 1) below stations ``x``."""
    return np.column_stack([x, -(h0 + x * x / (1.0 + np.sqrt(1.0 - x * x)))])


def element_connectivity(n_x: int, n_y: int) -> np.ndarray:
    """Global node numbers ``(n_x n_y, 9)`` of the structured strip (lexicographic local order)."""
    nrow = 2 * n_y + 1
    gx, gy = np.meshgrid(np.arange(n_x), np.arange(n_y), indexing="ij")
    ex, ey = gx.ravel(), gy.ravel()
    conn = np.empty((ex.size, 9), dtype=np.int64)
    for j in range(3):
        for i in range(3):
            conn[:, i + 3 * j] = (2 * ex + i) * nrow + (2 * ey + j)
    return conn


_CHECK_PTS = np.vstack([gauss_2d(3)[0], [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]])
#: ``dN_a/dxi`` and ``dN_a/deta`` at the check points, transposed: ``(9, 13)`` each
_CHECK_DXI_T, _CHECK_DETA_T = (np.ascontiguousarray(d.T) for d in
                               np.moveaxis(shape_q2_grad(_CHECK_PTS), -1, 0))


def element_determinants(x_elem: np.ndarray) -> np.ndarray:
    """Jacobian determinants ``(ne, 13)`` at the 3x3 Gauss points and the 4 corners.

    The determinant alone, ``x_xi y_eta - x_eta y_xi`` from four small products (no
    inverse, no gradients): the admissibility check of every Newton trial point
    (:func:`mesh_is_valid`), 40x faster than the full map (:func:`map_to_physical`,
    which gives the same numbers to round-off; tested).
    """
    x_elem = np.asarray(x_elem, dtype=float)
    xs, ys = x_elem[..., 0], x_elem[..., 1]
    return ((xs @ _CHECK_DXI_T) * (ys @ _CHECK_DETA_T)
            - (xs @ _CHECK_DETA_T) * (ys @ _CHECK_DXI_T))


def check_mesh_quality(nodes: np.ndarray, elements: np.ndarray, what: str = "mesh") -> None:
    """Raise :class:`InputError` if any element is inverted, degenerate or not finite."""
    x_elem = np.asarray(nodes)[elements]
    if not np.all(np.isfinite(x_elem)):
        raise InputError(what, "node positions are not finite")
    det = element_determinants(x_elem)
    bad = np.flatnonzero(~(det.min(axis=1) > 0.0))
    if bad.size:
        e = int(bad[0])
        xc = x_elem[e, 4]
        raise InputError(what, f"{bad.size} element(s) inverted or degenerate (first: element {e}"
                         f" at x = {xc[0]:.6g}, y = {xc[1]:.6g}, min Jacobian determinant "
                         f"{det[e].min():.3g}); the roll surfaces touch or cross there")


def mesh_is_valid(nodes: np.ndarray, elements: np.ndarray) -> bool:
    """True if every element has a positive Jacobian determinant (for Newton's line search)."""
    x_elem = np.asarray(nodes)[elements]
    return bool(np.all(np.isfinite(x_elem)) and element_determinants(x_elem).min() > 0.0)


@dataclass(frozen=True)
class GapMesh:
    """Structured Q2 mesh of a gap between a bottom (roll B) and a top (roll A) boundary.

    ``bottom, top (2 n_x + 1, 2)`` are the boundary nodes; ``s (2 n_y + 1,)``
    the spine fractions. ``nodes`` are the spine positions for ``bottom``;
    use :meth:`nodes_for` for a moved roll B boundary.
    """

    n_x: int
    n_y: int
    bottom: np.ndarray
    top: np.ndarray
    s: np.ndarray
    nodes: np.ndarray = field(init=False, repr=False)
    elements: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.n_x < 1 or self.n_y < 1:
            raise InputError("mesh", f"need n_x, n_y >= 1, got {self.n_x}, {self.n_y}")
        ncol, nrow = 2 * self.n_x + 1, 2 * self.n_y + 1
        for name, arr in (("bottom", self.bottom), ("top", self.top)):
            if np.shape(arr) != (ncol, 2):
                raise InputError("mesh", f"{name} must have shape ({ncol}, 2), got {np.shape(arr)}")
        if np.shape(self.s) != (nrow,):
            raise InputError("mesh", f"s must have shape ({nrow},)")
        object.__setattr__(self, "nodes", self.nodes_for(self.bottom))
        object.__setattr__(self, "elements", element_connectivity(self.n_x, self.n_y))
        check_mesh_quality(self.nodes, self.elements)

    # sizes -------------------------------------------------------------
    @property
    def n_columns(self) -> int:
        return 2 * self.n_x + 1

    @property
    def n_rows(self) -> int:
        return 2 * self.n_y + 1

    @property
    def n_nodes(self) -> int:
        return self.n_columns * self.n_rows

    @property
    def n_elements(self) -> int:
        return self.n_x * self.n_y

    # index sets --------------------------------------------------------
    def node(self, ix: Array, iy: Array) -> Array:
        return np.asarray(ix) * self.n_rows + np.asarray(iy)

    @property
    def roll_b_nodes(self) -> np.ndarray:
        """Global nodes on roll B (bottom), upstream to downstream."""
        return self.node(np.arange(self.n_columns), 0)

    @property
    def roll_a_nodes(self) -> np.ndarray:
        return self.node(np.arange(self.n_columns), self.n_rows - 1)

    @property
    def inlet_nodes(self) -> np.ndarray:
        return self.node(0, np.arange(self.n_rows))

    @property
    def outlet_nodes(self) -> np.ndarray:
        return self.node(self.n_columns - 1, np.arange(self.n_rows))

    def column_elements(self, ex: int) -> np.ndarray:
        return ex * self.n_y + np.arange(self.n_y)

    @property
    def inlet_elements(self) -> np.ndarray:
        return self.column_elements(0)

    @property
    def outlet_elements(self) -> np.ndarray:
        return self.column_elements(self.n_x - 1)

    @property
    def roll_a_elements(self) -> np.ndarray:
        """Elements of the top row (edge eta = +1 on roll A), upstream to downstream."""
        return np.arange(self.n_x) * self.n_y + self.n_y - 1

    @property
    def roll_b_elements(self) -> np.ndarray:
        return np.arange(self.n_x) * self.n_y

    # geometry ----------------------------------------------------------
    def nodes_for(self, bottom: Array, xp: ModuleType = np) -> Array:
        """Node positions for roll B boundary nodes ``bottom (2 n_x + 1, 2)`` (differentiable)."""
        return spine_positions(bottom, xp.asarray(self.top), xp.asarray(self.s), xp)

    def gap(self, bottom: np.ndarray | None = None) -> np.ndarray:
        """Spine lengths (local film thickness along the spines) ``(2 n_x + 1,)``."""
        b = self.bottom if bottom is None else np.asarray(bottom)
        return np.linalg.norm(self.top - b, axis=1)

    def element_nodes(self, nodes: np.ndarray | None = None) -> np.ndarray:
        return (self.nodes if nodes is None else nodes)[self.elements]

    def quadrature_points(self, nodes: np.ndarray | None = None) -> np.ndarray:
        """Physical 3x3 Gauss points ``(ne, 9, 2)`` (e.g. for body forces)."""
        return np.asarray(map_to_physical(self.element_nodes(nodes), Q2.shape, Q2.dshape)[0])


def nip_mesh(h0: float, extent: float | tuple[float, float] = 0.5, n_x: int = 120,
             n_y: int = 4, *, nip_length: float | None = None, radius_a: float = 1.0,
             roll_b: np.ndarray | None = None) -> GapMesh:
    """Mesh of the gap between rigid roll A and roll B (rigid circle unless ``roll_b`` given).

    ``nip_length`` defaults to ``sqrt(2 |h0|)`` (at least 1e-3); ``roll_b``
    replaces the undeformed roll B boundary nodes (``(2 n_x + 1, 2)``, e.g. the
    deformed cover surface; its x need not equal the stations).
    """
    if not np.isfinite(h0):
        raise InputError("h0", f"must be finite, got {h0}")
    x_in, x_out = _ends(extent)
    if max(x_in, x_out) >= min(1.0, radius_a):
        raise InputError("extent", f"must be < the roll radii (1, {radius_a}), got {extent}")
    if not radius_a > 0.0:
        raise InputError("radius_a", f"must be > 0, got {radius_a}")
    if roll_b is None and not h0 > 0.0:
        raise InputError("h0", f"rigid rolls need a positive gap h0 > 0, got {h0}")
    length = nip_length if nip_length is not None else max(np.sqrt(2.0 * abs(h0)), 1e-3)
    x = nip_stations(n_x, extent, length)
    top = roll_a_surface(x, h0, radius_a)
    bottom = roll_b_surface(x, h0) if roll_b is None else np.asarray(roll_b, dtype=float)
    s = np.linspace(0.0, 1.0, 2 * n_y + 1)
    return GapMesh(n_x, n_y, bottom, top, s)


def channel_mesh(length: float, height: float | tuple[np.ndarray, np.ndarray], n_x: int,
                 n_y: int, x0: float = 0.0) -> GapMesh:
    """Mesh between y = 0 and y = height (flat plates) for x in [x0, x0 + length] (tests)."""
    x = x0 + np.linspace(0.0, length, 2 * n_x + 1)
    bottom = np.column_stack([x, np.zeros_like(x)])
    top = np.column_stack([x, np.full_like(x, float(height))])  # type: ignore[arg-type]
    return GapMesh(n_x, n_y, bottom, top, np.linspace(0.0, 1.0, 2 * n_y + 1))
