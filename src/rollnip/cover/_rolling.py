r"""Steady rolling of the viscoelastic cover on its stress-free reference sector.

docs/physics.md, section 3.3. Lengths in R_B, stresses in the cover law's stress
scale (``beta0 + sum beta_k`` for Christensen's law, :mod:`._laws`), times in
R_B/V (relaxation times are Deborah numbers ``De_k``). Roll B's
centre is the origin of the cover's frame (the coupled model shifts it to
``(0, -H0 - 1)``); the nip is at the top, the surface moves in +x there.

Reference sector (annulus geometry): ``X = R (sin phi, cos phi)``,
``1 - L <= R <= 1``, ``phi`` from ``phi_in < 0`` (entry) to ``phi_out > 0``;
``phi`` increases in the direction of rotation (clockwise), and the rigid
material velocity is ``W = R e_t`` with ``e_t = (cos phi, -sin phi)``
(|Omega| = 1, V = 1 at R = 1). The *strip* geometry is the flat-layer limit
(``X = (s, Y)``, ``1 - L <= Y <= 1``, ``W = e_x``), used for the exact
thin-layer and Fourier solutions.

Unknowns (Q2 / P1-disc with history at the quadrature points):

* ``u`` at the Q2 nodes; ``Fh = I + grad_X u``; ``u = 0`` on the bonded core
  ``R = 1 - L`` and on the sector ends.
* ``pi`` (P1-disc, physical ``{1, x, y}`` basis of :mod:`rollnip.fem._element`).
* ``Hh_k`` in the local basis ``(e_t, e_R)``, 3 components ``(tt, tR, RR)``
  per mode (``K = law.n_modes``; none for a hyperelastic law). The 3x3 Gauss
  points at the same radial Gauss coordinate form rows along the reference
  circles; along each row, in the direction of motion, the law's update links
  successive points (:meth:`CoverLaw.evaluate`; for Christensen's law the exact
  exponential update)::

      Hh_q = a Hh_prev + (w - a) Eh_prev + (1 - w) Eh_q,  dt = s_q - s_prev

  with ``Fh_prev = I``, ``Hh_prev = 0`` at the entry line (relaxed, undeformed);
  ``s`` is the reference surface coordinate interpolated like the geometry
  (time = angle, |Omega| = 1). Unknowns are the histories at each element's
  outflow column (its 3 last Gauss points, 9 K values); inside an element
  the histories are marched from the upstream element's outflow column, and
  the outflow equation ``H_out - H_3rd_point = 0`` closes the chain. Every
  equation couples an element with its upstream neighbour only, so the
  exact Jacobian stays sparse; eliminating all histories would make it dense
  along each circle, keeping all 9 per element as unknowns triples their number
  (measured: docs/cover.md).

Equations: ``int P : grad(N) dX = int t . N dS`` with
``P = Pl(Fh Q, Hh) Q^T - pi cof(Fh)``, ``Pl`` the law's first Piola extra stress
in the local basis ``Q = [e_t | e_R]`` at X (Christensen: ``Pl = Fl Sl``,
``Sl = beta0 I + sum_k beta_k (El - Hh_k)``); ``-int (det Fh - 1) psi dX = 0``.
The element residual is built from the law's pure functions
(:func:`element_residual_of`); its Jacobian is ``jacfwd`` (any law) or, for
Christensen's law, the hand-written chain rule
:func:`_element_residual_and_jacobian` (checked against ``jacfwd``).

Surface load on ``R = 1``: a follower pressure ``p(s)`` on the deformed surface
(``t da = -p n da``) and a dead shear ``tau(s)`` along the reference tangent per
unit reference length; ``s`` is the reference arc length from the nip
(``s = phi`` on the annulus, ``x = sin s``). p > 0 pushes the surface in.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache, partial
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from .._errors import InputError
from ..fem._assembly import ElementKernel, assemble_vector, build_scatter
from ..fem._compiled import cached_jit
from ..fem._dofs import DofMap
from ..fem._element import (
    Q2,
    gauss_legendre,
    lagrange_1d,
    map_to_physical,
    pressure_basis_physical,
)
from ..fem._mesh import element_connectivity, mesh_is_valid, nip_stations
from ..materials import PronySeries
from ..numerics.linear import LinearSolver, vector_norm
from ..numerics.newton import NewtonOptions, NewtonResult, newton
from . import _jax  # noqa: F401
from ._christensen import cofactor, green_strain, history_coefficients
from ._laws import Christensen, CoverLaw, as_law, mat3, sym3

Array = Any
LoadFunction = Callable[[np.ndarray], np.ndarray]

__all__ = [
    "element_surface_kinematics",
    "rigid_velocity",
    "COVER_ENDS",
    "CoverLoading",
    "CoverMesh",
    "RollingCoverProblem",
    "RollingCoverResult",
    "cover_mesh",
    "solve_rolling_cover",
]

GEOMETRIES = ("annulus", "strip")


# --------------------------------------------------------------------------- mesh


@dataclass(frozen=True)
class CoverMesh:
    """Structured Q2 mesh of the reference sector.

    Node ``(it, ir)`` (``it`` along the motion, ``ir`` from the core out) is
    ``it (2 n_r + 1) + ir``; element ``(et, er)`` is ``et n_r + er``; local
    node ``i + 3 j`` is ``(2 et + i, 2 er + j)``: xi along the motion, eta
    outward, top edge (nodes 6, 7, 8) on the surface. Same layout as the
    liquid mesh of :mod:`rollnip.fem._mesh` (whose bottom edge is roll B).
    """

    geometry: str
    thickness: float
    stations: np.ndarray  # (2 n_t + 1,) surface coordinate s of the node columns
    radii: np.ndarray  # (2 n_r + 1,) R (annulus) or Y (strip) of the node rows
    nodes: np.ndarray  # (n_nodes, 2) reference positions
    elements: np.ndarray  # (n_t n_r, 9)
    n_t: int
    n_r: int

    def __post_init__(self) -> None:
        if self.geometry not in GEOMETRIES:
            raise InputError("geometry", f"one of {GEOMETRIES}, got {self.geometry!r}")
        if not 0.0 < self.thickness < 1.0:
            raise InputError("thickness", f"L/R must be in (0, 1), got {self.thickness}")
        if self.nodes.shape != ((2 * self.n_t + 1) * (2 * self.n_r + 1), 2):
            raise InputError("nodes", "node array does not match n_t, n_r")
        if not mesh_is_valid(self.nodes, self.elements):
            raise InputError("nodes", "the reference mesh has inverted elements")

    @property
    def n_nodes(self) -> int:
        return int(self.nodes.shape[0])

    @property
    def n_elements(self) -> int:
        return int(self.elements.shape[0])

    def node_index(self, it: Any, ir: Any) -> Any:
        return np.asarray(it) * (2 * self.n_r + 1) + np.asarray(ir)

    @property
    def surface_nodes(self) -> np.ndarray:
        """Surface nodes ``(2 n_t + 1,)`` in the direction of motion (the interface)."""
        return self.node_index(np.arange(2 * self.n_t + 1), 2 * self.n_r)

    @property
    def core_nodes(self) -> np.ndarray:
        return self.node_index(np.arange(2 * self.n_t + 1), 0)

    @property
    def end_nodes(self) -> np.ndarray:
        ir = np.arange(2 * self.n_r + 1)
        return np.concatenate([self.node_index(0, ir), self.node_index(2 * self.n_t, ir)])

    @property
    def surface_elements(self) -> np.ndarray:
        """Elements with their top edge on the surface, in the direction of motion."""
        return np.arange(self.n_t) * self.n_r + (self.n_r - 1)

    @property
    def x_stations(self) -> np.ndarray:
        """Lab x of the surface nodes (``sin s`` on the annulus): the liquid's stations."""
        return np.sin(self.stations) if self.geometry == "annulus" else self.stations.copy()

    def local_basis(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Surface coordinate ``s`` (phi or x) and basis ``Q = [e_t | e_R]`` at points X."""
        X = np.asarray(X, dtype=float)
        if self.geometry == "strip":
            Q = np.broadcast_to(np.eye(2), X.shape[:-1] + (2, 2)).copy()
            return X[..., 0].copy(), Q
        phi = np.arctan2(X[..., 0], X[..., 1])
        c, s = np.cos(phi), np.sin(phi)
        Q = np.stack([np.stack([c, s], -1), np.stack([-s, c], -1)], -2)
        return phi, Q


def cover_mesh(thickness: float = 0.05, n_t: int = 100, n_r: int = 4, *,
               extent: float | tuple[float, float] = 0.5, nip_length: float | None = None,
               x_stations: np.ndarray | None = None, geometry: str = "annulus",
               radial_ratio: float = 1.0) -> CoverMesh:
    """Build the reference sector mesh.

    Surface stations: ``x_stations`` (lab x of the ``2 n_t + 1`` surface
    nodes, e.g. the liquid mesh's stations, so the interface nodes match),
    or :func:`rollnip.fem._mesh.nip_stations` over ``extent`` graded by
    ``nip_length`` (uniform if None). On the annulus node columns lie at
    ``phi = arcsin(x)`` on radial lines. Radial rows: ``2 n_r + 1`` levels,
    element thickness growing by ``radial_ratio`` towards the core
    (< 1: finer at the core; 1: uniform).
    """
    if geometry not in GEOMETRIES:
        raise InputError("geometry", f"one of {GEOMETRIES}, got {geometry!r}")
    if n_r < 1:
        raise InputError("n_r", f"need at least one element across the cover, got {n_r}")
    if not radial_ratio > 0:
        raise InputError("radial_ratio", f"must be > 0, got {radial_ratio}")
    if x_stations is None:
        x = nip_stations(n_t, extent, nip_length)
    else:
        x = np.asarray(x_stations, dtype=float)
        if x.ndim != 1 or x.size < 3 or x.size % 2 == 0 or np.any(np.diff(x) <= 0):
            raise InputError("x_stations", "need an odd number >= 3 of increasing stations")
        n_t = (x.size - 1) // 2
    if geometry == "annulus":
        if np.any(np.abs(x) >= 1.0):
            raise InputError("extent", "annulus stations need |x| < R_B")
        s = np.arcsin(x)
    else:
        s = x
    # element thicknesses h_e ~ radial_ratio^(n_r - 1 - e) from core (e = 0) to surface
    h = radial_ratio ** np.arange(n_r - 1, -1, -1, dtype=float)
    edges = np.concatenate([[0.0], np.cumsum(h)]) / h.sum()
    lev = np.empty(2 * n_r + 1)
    lev[0::2] = edges
    lev[1::2] = 0.5 * (edges[:-1] + edges[1:])
    radii = 1.0 - thickness + thickness * lev
    S, Rr = np.meshgrid(s, radii, indexing="ij")
    if geometry == "annulus":
        nodes = np.column_stack([(Rr * np.sin(S)).ravel(), (Rr * np.cos(S)).ravel()])
    else:
        nodes = np.column_stack([S.ravel(), Rr.ravel()])
    return CoverMesh(geometry, float(thickness), s, radii, nodes,
                     element_connectivity(n_t, n_r), n_t, n_r)


# --------------------------------------------------------------------------- element

_G1, _W1 = gauss_legendre(3)
_N1, _DN1 = lagrange_1d(_G1)  # (3 gauss, 3 nodes) on the top edge
_TOP = np.array([6, 7, 8])
_PREV = np.array([0, 0, 1, 0, 3, 4, 0, 6, 7])  # previous Gauss point in the row (i > 0)
_FIRST = np.array([True, False, False] * 3)  # i == 0: previous point is upstream
_LAST = np.array([2, 5, 8])  # i == 2 points: the upstream neighbour's row ends
_SHAPE = Q2.shape
_DSHAPE = Q2.dshape
_WQ = Q2.weights


def _kinematics(u: Array, X: Array) -> tuple[Array, Array, Array, Array]:
    xq, _, det, grad = map_to_physical(X, _SHAPE, _DSHAPE, jnp)
    F = jnp.eye(2) + jnp.einsum("ai,qaj->qij", u, grad)
    return xq, det, grad, F


_sym3, _mat3 = sym3, mat3


def _n_modes(nd: int) -> int:
    return (nd - 39) // 18


def _unpack(z: Array) -> tuple[Array, Array, Array, Array, Array]:
    K = _n_modes(z.shape[0])
    u = z[:18].reshape(9, 2)
    pc = z[18:21]
    o = 21 + 9 * K
    uup = z[o:o + 18].reshape(9, 2)
    Hup = z[o + 18:].reshape(3, K, 3)
    return u, pc, z[21:o].reshape(3, K, 3), uup, Hup


def _element_history(u: Array, X: Array, Q: Array, uup: Array, Xup: Array, Qup: Array,
                     Hup: Array, dt: Array, entry: Array, lams: Array
                     ) -> tuple[Array, Array, Array, Array, Array]:
    """Kinematics and the histories at the 9 Gauss points, marched along the 3 rows.

    The march starts from the upstream element's outflow column (``Hup`` and
    its strain; the relaxed, undeformed entry state if ``entry``) and applies
    the exact update point by point: ``H = a H_prev + (w - a) E_prev + (1 - w) E``.
    """
    xq, det, grad, F = _kinematics(u, X)
    Ep = _sym3(jnp.swapaxes(Q, -1, -2) @ green_strain(F) @ Q)  # (9, 3) local components
    _, _, _, Fup = _kinematics(uup, Xup)
    Qu = Qup[_LAST]
    Eup = _sym3(jnp.swapaxes(Qu, -1, -2) @ green_strain(Fup[_LAST]) @ Qu)  # (3, 3)
    keep = 1.0 - entry
    a, b, c = (v.reshape(3, 3, -1) for v in history_coefficients(dt[:, None], lams))
    Er = Ep.reshape(3, 3, 3)  # [row j, point i, component]
    H_prev, E_prev = keep * Hup, keep * Eup
    rows = []
    for i in range(3):
        H_prev = (a[:, i, :, None] * H_prev + b[:, i, :, None] * E_prev[:, None, :]
                  + c[:, i, :, None] * Er[:, i, None, :])
        E_prev = Er[:, i]
        rows.append(H_prev)
    H9 = jnp.stack(rows, axis=1).reshape(9, -1, 3)  # q = 3 j + i
    return xq, det, grad, F, H9


def _march(law: type[CoverLaw], u: Array, X: Array, Q: Array, uup: Array, Xup: Array,
           Qup: Array, Hup: Array, dt: Array, entry: Array, params: Any
           ) -> tuple[Array, Array, Array, Array, Array, Array, Array]:
    """Kinematics, and the law's stress and history at the 9 Gauss points along the rows.

    ``F`` and its material-frame form ``Fl = F Q`` at every point; the march starts
    from the upstream element's outflow column (``Hup`` and its ``Fl``; the relaxed,
    undeformed entry state ``F = I``, ``H = 0`` if ``entry``) and calls
    ``law.evaluate`` point by point (strain and history in, stress and history out).
    Returns ``xq, det, grad, F, Fl, Pl (9, 2, 2), H9 (9, K, 3)``.
    """
    xq, det, grad, F = _kinematics(u, X)
    Fl = F @ Q
    _, _, _, Fup = _kinematics(uup, Xup)
    keep = 1.0 - entry
    F_prev = keep * (Fup[_LAST] @ Qup[_LAST]) + entry * jnp.eye(2)
    H_prev = keep * Hup
    F_rows, dt_rows = Fl.reshape(3, 3, 2, 2), dt.reshape(3, 3)  # [row j, point i]
    stresses, histories = [], []
    for i in range(3):
        P_i, H_prev = law.evaluate(F_prev, H_prev, F_rows[:, i], dt_rows[:, i], params)
        F_prev = F_rows[:, i]
        stresses.append(P_i)
        histories.append(H_prev)
    Pl = jnp.stack(stresses, 1).reshape(9, 2, 2)  # q = 3 j + i
    H9 = jnp.stack(histories, 1).reshape((9,) + Hup.shape[1:])
    return xq, det, grad, F, Fl, Pl, H9


#: named element data of the cover's kernels (per element, batched over elements)
ELEMENT_DATA = {
    "X": "reference nodes (9, 2)", "X_up": "the upstream element's reference nodes (9, 2)",
    "Q": "local basis (e_t, e_R) at the Gauss points (9, 2, 2)",
    "Q_up": "the upstream element's local basis (9, 2, 2)",
    "dt": "time step from the previous point of each Gauss row (9,)",
    "entry": "1 for an element on the entry line (relaxed, undeformed inflow), else 0",
    "pressure": "follower surface pressure at the top edge's 3 Gauss points (3,)",
    "shear": "dead surface shear at the top edge's 3 Gauss points (3,)"}


def element_residual_of(law: type[CoverLaw]) -> Callable[..., Array]:
    """The element residual of the rolling cover for a law class (pure, JAX-traceable).

    ``residual(z, data, params) -> r (21 + 9K,)``: momentum (18), incompressibility (3),
    outflow histories (9K), with named element data (:data:`ELEMENT_DATA`) and
    ``P = Pl Q^T - pi cof(F)`` from :meth:`CoverLaw.evaluate` along the rows
    (:func:`_march`). ``params`` is the law's :meth:`CoverLaw.params` plus ``"load"``.
    """
    def residual(z: Array, data: dict[str, Array], params: Any) -> Array:
        X, Q, p_edge, t_edge = data["X"], data["Q"], data["pressure"], data["shear"]
        u, pc, H_out, uup, Hup = _unpack(z)
        xq, det, grad, F, _, Pl, H9 = _march(law, u, X, Q, uup, data["X_up"], data["Q_up"],
                                             Hup, data["dt"], data["entry"], params)
        r_h = H_out - H9[_LAST]
        psi = pressure_basis_physical(xq, X, jnp)  # (9, 3)
        pq = psi @ pc
        P = Pl @ jnp.swapaxes(Q, -1, -2) - pq[:, None, None] * cofactor(F)
        wdet = _WQ * det
        r_u = jnp.einsum("q,qij,qaj->ai", wdet, P, grad)
        detF = F[:, 0, 0] * F[:, 1, 1] - F[:, 0, 1] * F[:, 1, 0]
        r_p = -jnp.einsum("q,q,qm->m", wdet, detF - 1.0, psi)

        # surface load on the top edge (zero data for interior elements)
        xt = X[_TOP] + u[_TOP]
        tang = _DN1 @ xt  # (3 gauss, 2) deformed dx/dxi
        nda = jnp.stack([-tang[:, 1], tang[:, 0]], -1)  # outward normal times da/dxi
        tref = _DN1 @ X[_TOP]
        scale = params["load"]
        f_top = scale * (jnp.einsum("g,g,gn,gi->ni", _W1, p_edge, _N1, nda)
                         - jnp.einsum("g,g,gn,gi->ni", _W1, t_edge, _N1, tref))
        r_u = r_u.at[_TOP].add(f_top)
        return jnp.concatenate([r_u.ravel(), r_p, r_h.ravel()])
    return residual


def element_fields_of(law: type[CoverLaw]) -> Callable[..., tuple[Array, Array, Array, Array]]:
    """``fields(z, data, params) -> (F, sigma, sigma_zz, H9)`` of one element at its Gauss
    points (named element data as for :func:`element_residual_of`): ``Fh``, the in-plane
    Cauchy stress ``P Fh^T / det Fh``, ``sigma_zz = Pzz / det Fh - pi`` and the local
    histories ``(9, K, 3)``."""
    def fields(z: Array, data: dict[str, Array], params: Any
               ) -> tuple[Array, Array, Array, Array]:
        X, Q = data["X"], data["Q"]
        u, pc, _, uup, Hup = _unpack(z)
        xq, _, _, F, Fl, Pl, H9 = _march(law, u, X, Q, uup, data["X_up"], data["Q_up"], Hup,
                                         data["dt"], data["entry"], params)
        pq = pressure_basis_physical(xq, X, jnp) @ pc
        P = Pl @ jnp.swapaxes(Q, -1, -2) - pq[:, None, None] * cofactor(F)
        detF = F[:, 0, 0] * F[:, 1, 1] - F[:, 0, 1] * F[:, 1, 0]
        sigma = P @ jnp.swapaxes(F, -1, -2) / detF[:, None, None]
        return F, sigma, law.stress_zz(Fl, H9, params) / detF - pq, H9
    return fields


#: the Christensen element residual (the reference of the hand-written Jacobian below)
_element_residual = element_residual_of(Christensen)


def _strain_gradient(F: Array, Q: Array, grad: Array) -> Array:
    """``dEp[q, c, b, k]``: local strain components at points q w.r.t. ``u[b, k]``.

    ``Ep = sym3(Q^T E(F) Q)`` with ``F = I + sum_b u_b (x) grad_b``, so with
    ``A = F Q`` and the local gradients ``gl_b = Q^T grad_b``:
    ``d(Q^T E Q)[m, n]/du[b, k] = (A[k, m] gl_b[n] + A[k, n] gl_b[m]) / 2``.
    """
    A = F @ Q  # (q, k, m)
    gl = grad @ Q  # (q, b, n)
    a0, a1 = A[:, None, :, 0], A[:, None, :, 1]
    g0, g1 = gl[:, :, 0, None], gl[:, :, 1, None]
    return jnp.stack([a0 * g0, 0.5 * (a0 * g1 + a1 * g0), a1 * g1], 1)  # (q, 3, 9, 2)


def _history_march_coefficients(dt: Array, entry: Array, lams: Array
                                ) -> tuple[Array, Array, Array]:
    """Coefficients of the marched histories in their sources, row by row.

    The march of :func:`_element_history` is linear: per row ``j``, point
    ``i``, mode ``k`` and (every) component, ``H_(j,i) = cH Hup_j + cU Eup_j
    + sum_n cE[n] E_(j,n)``. Returns ``cH, cU (3 j, 3 i, K)`` and
    ``cE (3 j, 3 i, K, 3 n)``.
    """
    a, b, c = (v.reshape(3, 3, -1) for v in history_coefficients(dt[:, None], lams))
    keep = 1.0 - entry
    zero = jnp.zeros_like(a[:, 0])
    cH, cU = keep * a[:, 0], keep * b[:, 0]
    cE = jnp.stack([c[:, 0], zero, zero], -1)
    hs, us, es = [cH], [cU], [cE]
    for i in (1, 2):
        src = [zero, zero, zero]
        src[i - 1], src[i] = b[:, i], c[:, i]
        cH, cU = a[:, i] * cH, a[:, i] * cU
        cE = a[:, i, :, None] * cE + jnp.stack(src, -1)
        hs.append(cH)
        us.append(cU)
        es.append(cE)
    return jnp.stack(hs, 1), jnp.stack(us, 1), jnp.stack(es, 1)


_SYM_WEIGHT = np.array([1.0, 2.0, 1.0])  # Q Mat3(e_c) Q^T : X = m_c (Q^T X Q)_c, X symmetric
_EPS = np.array([[0.0, 1.0], [-1.0, 0.0]])  # d cof(F)[i, j]/dF[k, l] = eps[i, k] eps[j, l]


def _element_residual_and_jacobian(z: Array, data: dict[str, Array], params: Any
                                   ) -> tuple[Array, Array]:
    """Residual of :func:`_element_residual` and its exact Jacobian ``(21 + 9K, 39 + 18K)``.

    Chain rule through the element structure, hand-coded (no AD; checked
    against ``jacfwd`` in tests/cover/test_cover_jacobian.py). With
    ``P = F S - pi cof(F)``, ``S = beta0 I + sum_k beta_k (E - Hc_k)``,
    ``dF_q = du_b (x) grad_qb`` and ``dEp_q/du`` from :func:`_strain_gradient`,
    the perturbation of ``S`` at point ``q = (j, i)`` is
    ``dS_q = sum_c B_qc D_qc`` (``B_qc = Q Mat3(e_c) Q^T``) with the local
    strain sensitivities marched along the row
    (:func:`_history_march_coefficients`)::

        D_qc = sum_k beta_k (dEp_qc - sum_n cE[j,i,k,n] dEp_(j,n)c
                             - cU[j,i,k] dEup_jc - cH[j,i,k] dHup_jkc)

    and, since ``w (F B_qc grad_a)_i = w m_c dEp_qc/du[a, i]`` (``m = 1, 2, 1``)::

        K_u.[ai, .]  = sum_q w_q (m_c dEp_qc/du[a,i]) D_qc
                       + delta_ik w (grad_a . S grad_b) - pi w eps_ik (grad_a x grad_b)
        K_up[ai, m]  = -sum_q w_q (cof(F_q) grad_qa)_i psi_qm = K_pu[m, ai]
        K_h. = I (H_out), -d H_(j,2) / d(u, uup, Hup) (the same march)

    plus the follower-pressure block of the top nodes (linear in u). Its speed
    against ``jacfwd``: docs/cover.md.
    """
    X, Xup, Q, Qup = data["X"], data["X_up"], data["Q"], data["Q_up"]
    dt, entry, p_edge = data["dt"], data["entry"], data["pressure"]
    u, pc, H_out, uup, Hup = _unpack(z)
    K = Hup.shape[1]
    nh = 9 * K
    lams, beta0, betas = params["lams"], params["beta0"], params["betas"]
    # the residual by the reference expressions (same operations, same round-off)
    r = _element_residual(z, data, params)
    xq, det, grad, F, H9 = _element_history(u, X, Q, uup, Xup, Qup, Hup, dt, entry, lams)
    psi = pressure_basis_physical(xq, X, jnp)  # (9, 3)
    pq = psi @ pc
    Hc = Q[:, None] @ _mat3(H9) @ jnp.swapaxes(Q, -1, -2)[:, None]  # (9, K, 2, 2)
    S = beta0 * jnp.eye(2) + jnp.einsum("k,qkij->qij", betas, green_strain(F)[:, None] - Hc)
    wdet = _WQ * det
    wg = wdet[:, None, None] * grad  # (q, a, j)
    scale = params["load"]

    # local strain sensitivities of the element's points and the upstream outflow points
    dE = _strain_gradient(F, Q, grad).reshape(3, 3, 3, 18)  # [j, i, c, bk]
    _, _, gup, Fup = _kinematics(uup, Xup)
    dEup = _strain_gradient(Fup[_LAST], Qup[_LAST], gup[_LAST]).reshape(3, 3, 18)  # [j, c, bk]
    cH, cU, cE = _history_march_coefficients(dt, entry, lams)
    Y = (wdet.reshape(3, 3, 1, 1) * _SYM_WEIGHT[:, None]) * dE  # [j, i, c, ai]
    M = jnp.sum(betas) * jnp.eye(3) - jnp.einsum("k,jikn->jin", betas, cE)
    Yu = jnp.einsum("jin,jicr->jncr", M, Y).reshape(27, 18)
    Yup = -jnp.einsum("ji,jicr->jcr", cU @ betas, Y).reshape(9, 18)
    k_mat = Yu.T @ dE.reshape(27, 18)
    k_u_uup = Yup.T @ dEup.reshape(9, 18)
    k_u_hup = -jnp.einsum("jicr,jik,k->rjkc", Y, cH, betas).reshape(18, nh)

    # geometric (delta_ik), pressure and follower-load (eps_ik) terms
    geo = jnp.einsum("qai,qij,qbj->ab", wg, S, grad)
    cr = jnp.einsum("qa,qb->ab", (wdet * pq)[:, None] * grad[:, :, 0], grad[:, :, 1])
    lin = scale * jnp.einsum("g,gn,gm->nm", _W1 * p_edge, _N1, _DN1)
    C = cr - cr.T + jnp.zeros((9, 9), cr.dtype).at[6:, 6:].set(lin)
    k_uu = jnp.stack([jnp.stack([geo, -C], -1), jnp.stack([C, geo], -1)], 1).reshape(18, 18)
    k_uu = k_uu + k_mat
    k_up = -jnp.einsum("qij,qaj,qm->aim", cofactor(F), wg, psi).reshape(18, 3)

    # outflow history rows
    k_hu = -jnp.einsum("jkn,jncd->jkcd", cE[:, 2], dE).reshape(nh, 18)
    k_h_uup = -jnp.einsum("jk,jcd->jkcd", cU[:, 2], dEup).reshape(nh, 18)
    k_h_hup = -jnp.diag(jnp.broadcast_to(cH[:, 2, :, None], (3, K, 3)).reshape(nh))

    dtype = k_uu.dtype
    rows_u = jnp.concatenate([k_uu, k_up, jnp.zeros((18, nh), dtype), k_u_uup, k_u_hup], 1)
    rows_p = jnp.concatenate([k_up.T, jnp.zeros((3, 21 + 2 * nh), dtype)], 1)
    rows_h = jnp.concatenate([k_hu, jnp.zeros((nh, 3), dtype), jnp.eye(nh, dtype=dtype),
                              k_h_uup, k_h_hup], 1)
    return r, jnp.concatenate([rows_u, rows_p, rows_h], 0)


#: Christensen's kernel: the hand-written Jacobian (fast path); ``residual_and_jacobian_ad``
#: is ``jacfwd`` of the same residual (the general path every law has)
_KERNEL = ElementKernel(_element_residual, value_and_jacobian=_element_residual_and_jacobian)
_KERNELS: dict[type, ElementKernel] = {Christensen: _KERNEL}
_FIELD_FUNCTIONS: dict[type, Callable[..., Any]] = {}


def law_kernel(law: CoverLaw | type[CoverLaw]) -> ElementKernel:
    """The element kernel of a law class (one per class, compiled once per element size).

    Christensen's carries its hand-written Jacobian; every other law's Jacobian is
    ``jacfwd`` of :func:`element_residual_of` (``residual_and_jacobian_ad`` is that
    for every law, the reference of a hand-written one).
    """
    cls = law if isinstance(law, type) else type(law)
    kernel = _KERNELS.get(cls)
    if kernel is None:
        kernel = ElementKernel(element_residual_of(cls))
        _KERNELS[cls] = kernel
    return kernel


def _fields_function(law: CoverLaw) -> Callable[..., Any]:
    cls = type(law)
    f = _FIELD_FUNCTIONS.get(cls)
    if f is None:
        fields = element_fields_of(cls)
        f = cached_jit(lambda z, dofs, data, params: jax.vmap(fields, (0, 0, None))(
            z[dofs], data, params))
        _FIELD_FUNCTIONS[cls] = f
    return f


def rigid_velocity(X: Array, geometry: str) -> Array:
    """Rigid material velocity W at reference points X (traceable; V = 1 at R = 1)."""
    if geometry == "strip":
        return jnp.stack([jnp.ones_like(X[..., 0]), jnp.zeros_like(X[..., 1])], -1)
    return jnp.stack([X[..., 1], -X[..., 0]], -1)  # Omega = -1 about e_z


def element_surface_kinematics(u_e: Array, X_e: Array, s_e: Array, xi: np.ndarray
                               ) -> dict[str, Array]:
    """Surface kinematics of one surface element at top-edge points ``xi`` (traceable).

    ``u_e, X_e (9, 2)`` nodal displacements and reference positions, ``s_e
    (3,)`` the surface coordinate of the top nodes 6, 7, 8 (``stations``),
    ``xi (n,)`` reference coordinates along the top edge (eta = 1). Returns
    reference points ``X``, deformed points ``x = X + u``, the deformed
    tangent ``dx/dxi`` and the material velocity ``v = Fh . W_h``, each
    ``(n, 2)``. ``W_h = (dX/dxi) / (ds/dxi)`` is the rigid velocity of the
    discrete geometry (material moves along the isoparametric rows with
    ``ds/dt = 1``); it differs from ``Omega e_z x X`` by the O(h^2) geometric
    error of the Q2 circle, and with it ``v = (dx/dxi) / (ds/dxi)`` is exactly
    tangent to the discrete deformed surface (no flux through it); ``|v|``
    is the surface stretch times ``|W_h|``.
    """
    N1, dN1 = lagrange_1d(np.asarray(xi, dtype=float))
    top = X_e[_TOP]
    X = jnp.asarray(N1) @ top
    x = X + jnp.asarray(N1) @ u_e[_TOP]
    tangent = jnp.asarray(dN1) @ (top + u_e[_TOP])
    ds = jnp.asarray(dN1) @ s_e
    return {"X": X, "x": x, "tangent": tangent, "velocity": tangent / ds[:, None],
            "rigid_velocity": (jnp.asarray(dN1) @ top) / ds[:, None]}


@lru_cache(maxsize=8)
def _surface_kinematics_at(xi: tuple[float, ...]) -> Callable[..., dict[str, Array]]:
    """:func:`element_surface_kinematics` at the edge points ``xi`` on every surface
    element, compiled once per ``xi`` and shape (a fresh ``vmap`` per call was traced
    again each time: 9 ms a result)."""
    points = np.asarray(xi, dtype=float)
    return cached_jit(lambda u, X, s_: jax.vmap(
        lambda u1, X1, s1: element_surface_kinematics(u1, X1, s1, points))(u, X, s_))


# --------------------------------------------------------------------------- problem


@dataclass(frozen=True)
class RollingCoverResult:
    """Solution of the rolling cover: fields, surface quantities and the Newton history.

    Surface arrays follow :attr:`CoverMesh.surface_nodes` (direction of
    motion). ``surface_normal_displacement`` is ``u . e_R`` (outward
    positive: the gap opening is its negative), ``surface_tangential_displacement``
    ``u . e_t``. Stresses in units of the law's stress scale (``beta0 + sum beta_k``
    for Christensen's law). ``material`` is the law's :class:`PronySeries` for
    Christensen's law, else None; ``law`` the :class:`CoverLaw` solved with.
    """

    mesh: CoverMesh
    material: PronySeries | None
    displacement: np.ndarray  # (n_nodes, 2)
    pi: np.ndarray  # (ne, 3) P1-disc coefficients of pi (value at the centre first)
    history: np.ndarray  # (ne, 9, K, 3) local (tt, tR, RR) components at the Gauss points
    stress: np.ndarray  # (ne, 9, 2, 2) Cauchy stress at the Gauss points (Cartesian)
    stress_local: np.ndarray  # (ne, 9, 2, 2) the same in the local basis (e_t, e_R) at X
    gauss_points: np.ndarray  # (ne, 9, 2) reference positions
    surface_s: np.ndarray
    surface_x: np.ndarray  # deformed surface positions (2 n_t + 1, 2)
    surface_normal_displacement: np.ndarray
    surface_tangential_displacement: np.ndarray
    surface_velocity: np.ndarray  # (2 n_t + 1, 2): Fh . W, element-averaged at the nodes
    max_strain: float  # max |principal stretch - 1| over the Gauss points
    newton: NewtonResult
    load_steps: tuple[NewtonResult, ...] = field(default=())
    law: CoverLaw | None = None

    @property
    def converged(self) -> bool:
        return self.newton.converged


@dataclass(frozen=True)
class CoverLoading:
    """The parameters of the cover's equations: the factor on the surface loads and the
    law's constants (None: the problem's :attr:`RollingCoverProblem.law`; another law
    must be of the same class and mode count). Every residual and Jacobian method of
    :class:`RollingCoverProblem` takes one (default ``CoverLoading()``)."""

    load: float = 1.0
    law: CoverLaw | None = None


#: supports of the sector's entry and exit faces: ``"clamped"`` (u = 0, the default)
#: or ``"free"`` (traction-free; the core stays bonded)
COVER_ENDS = ("clamped", "free")

#: element Jacobians of :class:`RollingCoverProblem`: the law's own (hand-written if it
#: has one, else ``jacfwd``) or always ``jacfwd`` of the element residual
ELEMENT_JACOBIANS = ("auto", "ad")


class RollingCoverProblem:
    """Discrete rolling-cover equations on a mesh: residual, exact sparse Jacobian, unpacking.

    Parameters
    ----------
    mesh:
        The reference sector (:func:`cover_mesh`).
    law:
        The constitutive law: a :class:`~rollnip.cover.CoverLaw` (``Christensen``,
        ``NeoHookean``, ``MooneyRivlin`` or your own) or a :class:`PronySeries`
        (Christensen's law), in its own stress scale (:meth:`CoverLaw.dimensionless`;
        loads are in that unit).
    pressure, shear:
        Optional surface loads ``f(s) -> array`` of the reference arc length ``s``
        (follower pressure, dead shear per reference length), in the law's unit.
    fixed:
        State index -> prescribed value; replaces the default supports (the bonded
        core and the sector ends, :data:`COVER_ENDS`) when given (patch tests).
    ends:
        The sector's entry and exit faces: ``"clamped"`` (u = 0) or ``"free"``
        (traction-free).
    element_jacobian:
        ``"auto"`` (the law's hand-written element Jacobian if it has one, Christensen's:
        the fast path) or ``"ad"`` (``jacfwd`` of the element residual: the general path).

    The state (:attr:`dofmap`, :mod:`rollnip.fem._dofs`: every unknown, prescribed
    ones with the rows ``z - g``)::

        z = [u (2 per node, node-major) | pi (3 per element) | H_out (ne, 3, K, 3)]

    (``H_out``: local history components at each element's outflow Gauss
    column). Loads are evaluated once at the surface Gauss points; the equations'
    parameters (:class:`CoverLoading`: the load factor, the law's constants) are the
    second argument of every residual and Jacobian method, so a continuation never
    changes the problem.

    Example (a neo-Hookean cover: the unloaded state solves the unloaded problem):

    >>> import numpy as np
    >>> from rollnip.cover import NeoHookean, cover_mesh
    >>> prob = RollingCoverProblem(cover_mesh(0.05, 8, 1, extent=0.3), NeoHookean(1.0))
    >>> bool(np.abs(prob.residual(prob.initial_guess())).max() < 1e-15)
    True
    >>> prob.jacobian(prob.initial_guess()).shape == (prob.n, prob.n)
    True
    """

    def __init__(self, mesh: CoverMesh, law: CoverLaw | PronySeries,
                 pressure: LoadFunction | None = None, shear: LoadFunction | None = None,
                 *, fixed: dict[int, float] | None = None,
                 element_jacobian: str = "auto", ends: str = "clamped") -> None:
        if ends not in COVER_ENDS:
            raise InputError("cover_ends", f"one of {COVER_ENDS}, got {ends!r}")
        self.ends = ends
        if element_jacobian not in ELEMENT_JACOBIANS:
            raise InputError("element_jacobian", f"one of {ELEMENT_JACOBIANS}, "
                                                 f"got {element_jacobian!r}")
        self.mesh = mesh
        self._law = as_law(law)
        self.element_jacobian = element_jacobian
        self._kernel = law_kernel(self._law)
        K = self._law.n_modes
        ne = mesh.n_elements
        self.n_modes = K
        self.n_u = 2 * mesh.n_nodes
        self.n_p = 3 * ne
        self.n_h = 9 * K * ne
        self.n = self.n_u + self.n_p + self.n_h

        X = mesh.nodes[mesh.elements]  # (ne, 9, 2)
        self.X = X
        xq = np.einsum("qa,eai->eqi", _SHAPE, X)
        self.gauss_points = xq
        _, Q = mesh.local_basis(xq)
        self.Q = Q
        # reference surface coordinate (= time along the rows, |Omega| = 1), interpolated
        # like the geometry so that it is consistent with the discrete rows
        it = 2 * (np.arange(ne) // mesh.n_r)[:, None] + np.arange(3)
        s_nodes = np.tile(mesh.stations[it], (1, 3))  # (ne, 9) in local node order
        self.s_nodes = s_nodes
        sq = np.einsum("qa,ea->eq", _SHAPE, s_nodes)
        et = np.arange(ne) // mesh.n_r
        er = np.arange(ne) % mesh.n_r
        up = np.where(et > 0, (et - 1) * mesh.n_r + er, np.arange(ne))
        self.up = up
        entry = (et == 0).astype(float)
        s_prev = np.empty_like(sq)
        s_prev[:, ~_FIRST] = sq[:, _PREV[~_FIRST]]
        s_up = sq[up][:, _LAST]
        s_prev[:, _FIRST] = np.where(entry[:, None] > 0, mesh.stations[0], s_up)
        dt = sq - s_prev  # |Omega| = V/R_B = 1: time = angle (annulus) or distance (strip)
        if np.any(dt <= 0):
            raise InputError("nodes", "Gauss points are not ordered along the motion")
        self.dt = dt
        self.entry = entry

        # dofs
        node_dofs = np.stack([2 * mesh.elements, 2 * mesh.elements + 1], -1).reshape(ne, 18)
        p_dofs = self.n_u + 3 * np.arange(ne)[:, None] + np.arange(3)
        h_dofs = (self.n_u + self.n_p + np.arange(self.n_h)).reshape(ne, 9 * K)
        h_up = h_dofs[up]
        self.dofs = np.concatenate([node_dofs, p_dofs, h_dofs, node_dofs[up], h_up], axis=1)
        row_dofs = np.concatenate([node_dofs, p_dofs, h_dofs], axis=1)

        if fixed is None:
            sup = np.unique(np.concatenate([mesh.core_nodes] + (
                [mesh.end_nodes] if ends == "clamped" else [])))
            fixed = {int(d): 0.0 for n in sup for d in (2 * n, 2 * n + 1)}
        prescribed = np.array(sorted(fixed), dtype=np.int64)
        if prescribed.size and (prescribed[0] < 0 or prescribed[-1] >= self.n):
            raise InputError("fixed", f"prescribed dofs must be in [0, {self.n})")
        #: the unknowns (fields ``u (nodes, 2)``, ``pi (elements, 3)``, ``history
        #: (elements, 9 K)``), their stations (:meth:`station_keys`) and the supports
        self.dofmap = DofMap.build(
            {"u": np.arange(self.n_u).reshape(-1, 2), "pi": p_dofs, "history": h_dofs},
            self._stations(), prescribed)
        #: prescribed values ``g`` (order of ``dofmap.prescribed``)
        self.prescribed_values = np.array([fixed[int(d)] for d in prescribed], dtype=float)
        self.rows = self.dofmap.element_rows(row_dofs)
        self.scatter = build_scatter(self.rows, self.dofs, (self.n, self.n), prescribed,
                                     prescribed)
        self._ones = np.ones(prescribed.size)

        # surface loads at the top-edge Gauss points of surface elements
        p_edge = np.zeros((ne, 3))
        t_edge = np.zeros((ne, 3))
        se = mesh.surface_elements
        st = np.einsum("gn,en->eg", _N1, s_nodes[se][:, _TOP])  # s at the edge Gauss points
        if pressure is not None:
            p_edge[se] = np.broadcast_to(np.asarray(pressure(st), dtype=float), st.shape)
        if shear is not None:
            t_edge[se] = np.broadcast_to(np.asarray(shear(st), dtype=float), st.shape)
        self.p_edge = p_edge
        self.t_edge = t_edge
        self._data = {k: jnp.asarray(v) for k, v in (
            ("X", X), ("X_up", X[up]), ("Q", Q), ("Q_up", Q[up]), ("dt", dt), ("entry", entry),
            ("pressure", p_edge), ("shear", t_edge))}
        self._jdofs = jnp.asarray(self.dofs)

    # ----------------------------------------------------------------- the law
    @property
    def law(self) -> CoverLaw:
        """The :class:`CoverLaw`; a new one must be of the same class and mode count."""
        return self._law

    @law.setter
    def law(self, law: CoverLaw | PronySeries) -> None:
        self._law = self._checked_law(law)

    @property
    def material(self) -> PronySeries | None:
        """Christensen's :class:`PronySeries` of :attr:`law` (None for another law);
        setting a PronySeries sets ``law = Christensen(series)``."""
        return self._law.series if isinstance(self._law, Christensen) else None

    @material.setter
    def material(self, material: CoverLaw | PronySeries) -> None:
        self.law = material

    def _checked_law(self, law: CoverLaw | PronySeries) -> CoverLaw:
        new = as_law(law)
        if type(new) is not type(self._law):
            raise InputError("law", f"this problem was built for {type(self._law).__name__}, "
                                    f"got {type(new).__name__}")
        if new.n_modes != self.n_modes:
            raise InputError("material", f"need {self.n_modes} mode(s), got {new.n_modes}")
        return new

    # ----------------------------------------------------------------- vectors

    def params(self, at: CoverLoading | None = None) -> dict[str, Any]:
        """Kernel parameters of ``at``: the law's constants and the load factor (JAX)."""
        at = CoverLoading() if at is None else at
        law = self._law if at.law is None else self._checked_law(at.law)
        # numpy arrays: the jitted kernels take them as they are (a jnp.asarray of each
        # constant at every call cost more than the cover's residual kernel)
        out = {k: np.asarray(v, dtype=float) for k, v in law.params().items()}
        out["load"] = np.asarray(at.load, dtype=float)
        return out

    def assembled_residual(self, x: np.ndarray, r_e: np.ndarray) -> np.ndarray:
        """The residual ``(n,)`` from element residuals ``r_e`` (:meth:`element_arrays`)
        at ``x``: the weak-form rows summed, ``z - g`` on the prescribed rows (a coupled
        problem that evaluates the cover's element arrays itself assembles them here)."""
        r = assemble_vector(r_e, self.rows, self.n)
        r[self.dofmap.prescribed] = self.dofmap.prescribed_residual(x, self.prescribed_values)
        return r

    def residual(self, x: np.ndarray, at: CoverLoading | None = None) -> np.ndarray:
        """Residual ``(n,)``: the weak form, and ``z - g`` on the prescribed rows."""
        x = np.asarray(x, dtype=float)
        return self.assembled_residual(x, self._kernel.residual(x, self._jdofs, self._data,
                                                        self.params(at)))

    def jacobian(self, x: np.ndarray, at: CoverLoading | None = None) -> Any:
        """Exact Jacobian (CSR; identity rows where prescribed)."""
        return self.scatter.assemble(self.element_arrays(x, at)[1], self._ones)

    def residual_and_jacobian(self, x: np.ndarray, at: CoverLoading | None = None
                              ) -> tuple[np.ndarray, Any]:
        """Residual and exact Jacobian (CSR) in one kernel call."""
        x = np.asarray(x, dtype=float)
        r_e, k_e = self.element_arrays(x, at)
        return self.assembled_residual(x, r_e), self.scatter.assemble(k_e, self._ones)

    def element_arrays(self, x: np.ndarray, at: CoverLoading | None = None
                       ) -> tuple[np.ndarray, np.ndarray]:
        """Element residuals ``(ne, nr)`` and Jacobians ``(ne, nr, nd)`` with :attr:`rows`
        (-1: prescribed) and :attr:`dofs`: for assembling the cover block into a
        coupled system at an offset. ``nr = 21 + 9K``, ``nd = 39 + 18K``."""
        f = (self._kernel.residual_and_jacobian if self.element_jacobian == "auto"
             else self._kernel.residual_and_jacobian_ad)
        return f(np.asarray(x, dtype=float), self._jdofs, self._data, self.params(at))

    def element_pattern(self) -> np.ndarray:
        """Structurally non-zero entries ``(ne, nr, nd)`` of the element Jacobians.

        Rows ``[r_u (18) | r_p (3) | r_h (9K)]``, columns ``[u (18) | pi (3) | H_out (9K) |
        u_up (18) | H_up (9K)]`` (:func:`_unpack`): ``r_p`` depends on ``u`` only,
        ``r_u`` not on ``H_out``, ``r_h = H_out - H_3rd(u, u_up, H_up)``; a law with
        ``diagonal_history`` (Christensen's exact update) couples ``H_out`` and
        ``H_up`` component by component. Entry elements, and every element of a
        law without history, have no upstream columns. Independent of the law's
        constants (the pattern survives a change of De or of the modes' weights).
        """
        K = self.n_modes
        nh = 9 * K
        o_h, o_uup, o_hup = 21, 21 + nh, 39 + nh
        nr, nd = 21 + nh, 39 + 2 * nh
        m = np.zeros((nr, nd), dtype=bool)
        m[:18, :21] = True
        m[18:21, :18] = True
        if K:
            m[:18, o_uup:] = True
            m[21:, :18] = True
            m[21:, o_uup:o_hup] = True
            eye = np.eye(nh, dtype=bool)
            m[21:, o_h:o_uup] = eye
            m[21:, o_hup:] = eye if self._law.diagonal_history else True
        out = np.broadcast_to(m, (self.mesh.n_elements, nr, nd)).copy()
        out[self.entry > 0, :, o_uup:] = False
        return out

    @property
    def surface_u_dofs(self) -> np.ndarray:
        """Full-vector dofs ``(2 n_t + 1, 2)`` of the surface nodes (direction of motion)."""
        sn = self.mesh.surface_nodes
        return np.stack([2 * sn, 2 * sn + 1], -1)

    @property
    def surface_element_data(self) -> dict[str, np.ndarray]:
        """What an interface kernel needs per surface element (direction of motion).

        ``u_dofs (n_t, 18)`` state indices of the u dofs of the 9 nodes (node-major, x
        then y), ``X
        (n_t, 9, 2)`` reference nodes, ``s (n_t, 3)`` surface coordinates of the
        top nodes 6, 7, 8 (the arguments of :func:`element_surface_kinematics`).
        """
        se = self.mesh.surface_elements
        el = self.mesh.elements[se]
        u_dofs = np.stack([2 * el, 2 * el + 1], -1).reshape(se.size, 18)
        return {"u_dofs": u_dofs, "X": self.X[se], "s": self.s_nodes[se][:, 6:9]}

    def surface_kinematics(self, x: np.ndarray, xi: np.ndarray | None = None
                           ) -> dict[str, np.ndarray]:
        """:func:`element_surface_kinematics` on every surface element: arrays ``(n_t, n, 2)``.

        ``xi`` defaults to the 3 Gauss points of the edge.
        """
        xi = _G1 if xi is None else np.asarray(xi, dtype=float)
        se = self.mesh.surface_elements
        u = self.displacement(x)[self.mesh.elements[se]]
        out = _surface_kinematics_at(tuple(float(v) for v in np.ravel(xi)))(
            jnp.asarray(u), jnp.asarray(self.X[se]), jnp.asarray(self.s_nodes[se][:, 6:9]))
        return {k: np.asarray(v) for k, v in out.items()}

    def displacement(self, x: np.ndarray) -> np.ndarray:
        """Nodal displacements ``(n_nodes, 2)``."""
        return np.asarray(x)[: self.n_u].reshape(-1, 2)

    def station_keys(self) -> np.ndarray:
        """Node column (along the motion) of every unknown (:attr:`dofmap`), for a band
        ordering.

        Displacements take their node column ``2 et + i``; an element's pressures
        ``2 et + 1`` (its middle column) and its outflow histories ``2 et + 2`` (its
        last column). Sorting the unknowns by these keys (stably) gives a narrow band:
        every equation couples an element with its upstream neighbour only.
        """
        return self.dofmap.stations

    def _stations(self) -> np.ndarray:
        mesh = self.mesh
        keys = np.empty(self.n)
        keys[: self.n_u] = np.repeat(np.arange(mesh.n_nodes) // (2 * mesh.n_r + 1), 2)
        et = np.arange(mesh.n_elements) // mesh.n_r
        keys[self.n_u: self.n_u + self.n_p] = np.repeat(2 * et + 1, 3)
        keys[self.n_u + self.n_p:] = np.repeat(2 * et + 2, 9 * self.n_modes)
        return keys

    def linear_solver(self, tol: float = 1e-9) -> LinearSolver:
        """The checked sparse solver of the cover alone: SuperLU with COLAMD
        (:mod:`rollnip.numerics.linear`; why not the band order of :meth:`station_keys`:
        docs/cover.md). The coupled nip orders the cover's unknowns by station."""
        return LinearSolver("superlu-colamd", tol=tol)

    def admissible(self, x: np.ndarray) -> bool:
        """No inverted element in the deformed reference mesh."""
        return mesh_is_valid(self.mesh.nodes + self.displacement(x), self.mesh.elements)

    def initial_guess(self) -> np.ndarray:
        """The unloaded state: u = 0, H = 0, pi = the law's unloaded pressure (sigma = 0
        exactly; ``beta0`` for Christensen's law)."""
        z = np.zeros(self.n)
        z[self.n_u: self.n_u + self.n_p: 3] = self._law.unloaded_pressure()
        z[self.dofmap.prescribed] = self.prescribed_values
        return z

    # ----------------------------------------------------------------- results

    def result(self, x: np.ndarray, newton_result: NewtonResult,
               steps: tuple[NewtonResult, ...] = (), law: CoverLaw | None = None
               ) -> RollingCoverResult:
        """:class:`RollingCoverResult` of the state ``x`` (fields from ``law``, default
        :attr:`law`: the law the state was solved with)."""
        mesh = self.mesh
        law = self._law if law is None else self._checked_law(law)
        z = np.asarray(x, dtype=float)
        u = z[: self.n_u].reshape(-1, 2)
        pc = z[self.n_u: self.n_u + self.n_p].reshape(-1, 3)
        F, sigma, _, H = (np.asarray(v) for v in _fields_function(law)(
            jnp.asarray(z), self._jdofs, self._data, self.params(CoverLoading(law=law))))
        C = np.swapaxes(F, -1, -2) @ F
        stretch = np.sqrt(np.linalg.eigvalsh(C))
        max_strain = float(np.max(np.abs(stretch - 1.0)))

        sn = mesh.surface_nodes
        Xs = mesh.nodes[sn]
        _, Qs = mesh.local_basis(Xs)
        us = u[sn]
        un = np.einsum("ni,ni->n", us, Qs[:, :, 1])
        ut = np.einsum("ni,ni->n", us, Qs[:, :, 0])
        vel = self._surface_velocity(x)
        sigma_local = np.swapaxes(self.Q, -1, -2) @ sigma @ self.Q
        series = law.series if isinstance(law, Christensen) else None
        return RollingCoverResult(mesh, series, u, pc, H, sigma, sigma_local,
                                  self.gauss_points,
                                  mesh.stations.copy(), Xs + us, un, ut, vel, max_strain,
                                  newton_result, steps, law)

    def quadrature_fields(self, x: np.ndarray, material: CoverLaw | PronySeries | None = None
                          ) -> dict[str, np.ndarray]:
        """Fields at the 3x3 Gauss points of every element (for output; numpy arrays).

        ``F (ne, 9, 2, 2)`` (``Fh``), ``cauchy (ne, 9, 2, 2)`` (``P Fh^T / det Fh``,
        in-plane), ``cauchy_zz (ne, 9)`` (``Pzz / det Fh - pi``), ``history (ne, 9, K, 3)``
        (local ``(tt, tR, RR)`` components, the row march of the residual), ``Q (ne, 9, 2,
        2)`` the local basis, ``pi (ne, 9)``, ``points (ne, 9, 2)`` reference positions and
        ``weights (ne, 9)`` (Gauss weight times the reference Jacobian determinant: ``sum
        weights = `` reference area). ``material`` (a law or PronySeries with the same
        mode count) replaces :attr:`law` for this call only (a result of a parameter
        continuation that shares this problem).
        """
        law = self._law if material is None else self._checked_law(material)
        z = np.asarray(x, dtype=float)
        F, sigma, szz, H = (np.asarray(v) for v in _fields_function(law)(
            jnp.asarray(z), self._jdofs, self._data, self.params(CoverLoading(law=law))))
        pc = z[self.n_u: self.n_u + self.n_p].reshape(-1, 3)
        psi = pressure_basis_physical(self.gauss_points, self.X, np)  # (ne, 9, 3)
        _, _, det, _ = map_to_physical(self.X, _SHAPE, _DSHAPE, np)
        return {"F": F, "cauchy": sigma, "cauchy_zz": szz, "history": H, "Q": self.Q.copy(),
                "pi": np.einsum("eqm,em->eq", psi, pc), "points": self.gauss_points.copy(),
                "weights": _WQ * det}

    def _surface_velocity(self, x: np.ndarray) -> np.ndarray:
        """``Fh . W_h`` at the surface nodes, averaged over the (one or two) adjacent elements."""
        n_t = self.mesh.n_t
        v = self.surface_kinematics(x, np.array([-1.0, 0.0, 1.0]))["velocity"]  # (n_t, 3, 2)
        out = np.zeros((2 * n_t + 1, 2))
        cnt = np.zeros(2 * n_t + 1)
        idx = 2 * np.arange(n_t)[:, None] + np.arange(3)
        np.add.at(out, idx, v)
        np.add.at(cnt, idx, 1.0)
        return out / cnt[:, None]


def solve_rolling_cover(mesh: CoverMesh, law: CoverLaw | PronySeries,
                        pressure: LoadFunction | None = None,
                        shear: LoadFunction | None = None, *, load_steps: int = 1,
                        options: NewtonOptions | None = None,
                        x0: np.ndarray | None = None) -> RollingCoverResult:
    """Steady rolling cover under a prescribed surface pressure (and shear) profile.

    ``law`` is a :class:`~rollnip.cover.CoverLaw` or a :class:`PronySeries`
    (Christensen's law), in its own stress scale (moduli over ``beta0 + sum beta_k``,
    times as ``De_k``; see :meth:`PronySeries.dimensionless`,
    :meth:`CoverLaw.dimensionless`); ``pressure(s)`` and ``shear(s)`` in that unit as
    functions of the reference arc length ``s`` from the nip (arrays in, arrays out).
    ``load_steps`` > 1 ramps the load linearly (Newton from the previous step).
    Newton uses the checked solver of :meth:`RollingCoverProblem.linear_solver`. Never
    raises on non-convergence: check ``result.converged``.

    >>> import numpy as np
    >>> from rollnip.cover import NeoHookean, cover_mesh
    >>> res = solve_rolling_cover(cover_mesh(0.05, 8, 1, extent=0.3), NeoHookean(1.0),
    ...                           lambda s: 1e-3 * np.exp(-(s / 0.05) ** 2))
    >>> res.converged, bool(res.surface_normal_displacement.min() < 0)
    (True, True)
    """
    if load_steps < 1:
        raise InputError("load_steps", f"must be >= 1, got {load_steps}")
    prob = RollingCoverProblem(mesh, law, pressure, shear)
    x = prob.initial_guess() if x0 is None else np.asarray(x0, dtype=float)
    steps: list[NewtonResult] = []
    res: NewtonResult | None = None
    for i in range(1, load_steps + 1):
        at = CoverLoading(load=i / load_steps)
        res = newton(partial(prob.residual, at=at), partial(prob.jacobian, at=at), x, options,
                     admissible=prob.admissible, linear_solver=prob.linear_solver(),
                     norm=vector_norm)
        steps.append(res)
        if not res.converged:
            break
        x = res.x
    assert res is not None
    return prob.result(res.x, res, tuple(steps))
