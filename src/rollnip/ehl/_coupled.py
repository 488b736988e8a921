r"""The monolithic elastohydrodynamic nip: liquid (Navier-Stokes) + rolling cover (Christensen).

docs/physics.md, section 3. One unknown vector ``y = [u_L | x_c]``:

* ``u_L``: every dof of the liquid (:class:`._liquid.SlidingGapProblem`, a
  :class:`~rollnip.fem.NavierStokesProblem` whose roll-A nodes stay above the
  cover's surface nodes; Q2 velocity, P1-disc pressure), roll B's velocity
  dofs left free (``impose_roll_b=False``);
* ``x_c``: the free dofs of the :class:`~rollnip.cover.RollingCoverProblem`
  (displacement, solid pressure ``pi``, outflow histories of every mode).

Scales: lengths R, velocity V_B, liquid stress mu V / R, cover stress
beta0 + sum beta_k; cover stress = Es x liquid stress.

Frame (liquid): roll A's centre fixed at ``(0, 1)``, roll B's at
``(0, -1 - 2 H0)``; the cover's reference sector (centre at the origin) is
shifted by ``(0, -1 - 2 H0)``. The undeformed surfaces are ``2 H0`` apart at
x = 0 (H0 < 0: interference), as in the paper; only roll B moves with H0, so
a change of H0 is a rigid shift of the cover surface in the liquid mesh.

Equations (``v_B`` liquid velocity at roll B's nodes, ``x_s = X_s + u_s`` the
deformed cover surface nodes, shared with the liquid mesh's B boundary):

1. liquid rows off roll B: the Navier-Stokes weak form on the mesh whose B
   boundary is ``x_s + (0, -1 - 2 H0)`` (vertical spines, roll A's nodes at
   the same x, :meth:`SlidingGapProblem.nodes_for`);
2. no slip on the cover's material velocity ``v_c = Fh . W_h`` imposed weakly
   with an interface traction multiplier ``lambda`` in the Q2 trace space:
   ``int_B mu . (v_B - v_c) dS = 0`` for every ``mu``, with ``dS`` the
   reference arc length (a legitimate, positive weight). Because
   ``v_c dS/dxi = dx_s/dxi`` (:func:`element_surface_kinematics`), the
   constraint is ``M v_B - D x_s = 0``, ``M_ab = int N_a N_b dS``,
   ``D_ab = int N_a dN_b/dxi dxi``: *linear*, exact with 3 Gauss points;
3. momentum of the liquid at roll B's nodes: ``R_B(u_L, x_s) + M lambda = 0``
   (``R_B`` the weak-form rows of roll B's velocity dofs, minus the
   consistent nodal force of the liquid on the cover);
4. cover: ``R_c(x_c) - Es M lambda = 0`` on the cover's momentum rows, the
   multiplier carried on the shared surface nodes (the liquid traction loads
   the cover through the same term that imposes no slip).

``M`` is regular, so ``lambda = -M^-1 R_B`` is eliminated exactly: the cover
rows become ``R_c + Es R_B = 0`` (the consistent nodal reaction of the
liquid loads the cover) and roll B's liquid rows hold the constraint. No
extra unknowns, no zero diagonal block. The traction is recovered as
``lambda = -M^-1 R_B`` (:meth:`CoupledNipProblem.interface_traction`).
The two fixed end nodes of the cover surface (``u = 0`` at the sector ends)
take their share of the load as a support reaction.

Jacobian: exact, sparse: liquid Jacobian and shape Jacobian
(``NavierStokesProblem.shape_jacobian``, through the spine map), cover
Jacobian (JAX ``jacfwd`` of the element residual with its histories), the
constant ``M`` and ``D``. ``dF/dH0`` is the shape Jacobian times the rigid
shift ``(0, -2)`` of roll B's nodes.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .._errors import InputError
from ..cover import PronySeries, RollingCoverProblem, cover_mesh
from ..fem import FlowOptions, GapMesh, gauss_legendre, lagrange_1d, nip_stations
from ..fem._assembly import ScatterMap, assemble_vector, build_scatter
from ..fem._linear import vector_norm
from ._liquid import SlidingGapProblem

__all__ = ["CoupledNipProblem", "NipMesh", "MESH_PRESETS", "nip_mesh_spec", "band_permutation",
           "cover_element_pattern"]

#: named meshes: (liquid/cover elements along x, liquid elements across, cover elements across)
MESH_PRESETS: dict[str, tuple[int, int, int]] = {
    "coarse": (40, 2, 2), "default": (80, 3, 3), "fine": (160, 4, 4)}


@dataclass(frozen=True)
class NipMesh:
    """Discretisation of the coupled nip: shared x-stations and the element counts."""

    n_x: int
    n_y: int
    n_r: int
    extent: float
    nip_length: float

    def __post_init__(self) -> None:
        if self.n_x < 4 or self.n_y < 1 or self.n_r < 1:
            raise InputError("mesh", f"need n_x >= 4, n_y >= 1, n_r >= 1, got "
                                     f"({self.n_x}, {self.n_y}, {self.n_r})")
        if not 0.0 < self.extent < 0.9:
            raise InputError("extent", f"must be in (0, 0.9) (lengths in R), got {self.extent}")
        if not 0.0 < self.nip_length <= self.extent:
            raise InputError("nip_length", f"must be in (0, extent], got {self.nip_length}")

    @property
    def stations(self) -> np.ndarray:
        return nip_stations(self.n_x, self.extent, self.nip_length)


def nip_mesh_spec(mesh: str | tuple[int, int, int] = "default", extent: float = 0.3,
                  nip_length: float = 0.05) -> NipMesh:
    """:class:`NipMesh` from a preset name (:data:`MESH_PRESETS`) or ``(n_x, n_y, n_r)``.

    The presets' ``n_x`` are for extent 0.3 and scale with ``asinh(extent / l)``
    for other extents (the same element sizes near the nip).

    ``nip_length`` grades the stations (``x = l sinh t``): element size ~``l dt``
    at the nip, growing like ``|x|``; the default 0.05 keeps the cover's surface
    elements below L/2 (docs/physics.md, docs/cover.md) across the contact at
    L/R = 0.05 on the default mesh.
    """
    if not 0.0 < extent < 0.9:
        raise InputError("extent", f"must be in (0, 0.9) (lengths in R), got {extent}")
    if not nip_length > 0.0:
        raise InputError("nip_length", f"must be > 0, got {nip_length}")
    if isinstance(mesh, str):
        if mesh not in MESH_PRESETS:
            raise InputError("mesh", f"unknown mesh {mesh!r}; choose one of "
                                     f"{sorted(MESH_PRESETS)} or give (n_x, n_y, n_r)")
        n_x, n_y, n_r = MESH_PRESETS[mesh]
        # presets are for extent 0.3; keep the element size at the nip for other extents
        l_ = min(nip_length, extent)
        n_x = 2 * max(2, round(0.5 * n_x * np.arcsinh(extent / l_) / np.arcsinh(0.3 / l_)))
    else:
        if len(mesh) != 3:
            raise InputError("mesh", f"give a preset name or (n_x, n_y, n_r), got {mesh}")
        n_x, n_y, n_r = (int(v) for v in mesh)
    return NipMesh(n_x, n_y, n_r, float(extent), float(min(nip_length, extent)))


def cover_element_pattern(cover: RollingCoverProblem) -> np.ndarray:
    """Structurally non-zero entries ``(ne, nr, nd)`` of the cover's element Jacobians.

    Rows ``[r_u (18) | r_p (3) | r_h (9K)]``, columns ``[u (18) | pi (3) | H_out (9K) |
    u_up (18) | H_up (9K)]`` (:func:`rollnip.cover._rolling._unpack`): ``r_p`` depends
    on ``u`` only, ``r_u`` not on ``H_out``, ``r_h = H_out - H_3rd(u, u_up, H_up)`` on
    ``H_out`` and ``H_up`` component by component (the exact update is diagonal in the
    mode and the component); entry elements have no upstream element. Material
    independent (the pattern survives a change of De or of the modes' weights).
    """
    K = cover.n_modes
    nh = 9 * K
    o_h, o_uup, o_hup = 21, 21 + nh, 39 + nh
    nr, nd = 21 + nh, 39 + 2 * nh
    m = np.zeros((nr, nd), dtype=bool)
    m[:18, :21] = True
    m[:18, o_uup:] = True
    m[18:21, :18] = True
    m[21:, :18] = True
    m[21:, o_uup:o_hup] = True
    eye = np.eye(nh, dtype=bool)
    m[21:, o_h:o_uup] = eye
    m[21:, o_hup:] = eye
    out = np.broadcast_to(m, (cover.mesh.n_elements, nr, nd)).copy()
    out[cover.entry > 0, :, o_uup:] = False
    return out


def band_permutation(keys: np.ndarray) -> np.ndarray:
    """Stable ordering of unknowns by station key (a narrow band for SuperLU NATURAL)."""
    return np.argsort(keys, kind="stable")


class CoupledNipProblem:
    """Discrete coupled nip: residual, exact Jacobian, ``dF/dH0``, admissibility, outputs.

    ``material``: dimensionless :class:`PronySeries` (``from_ratio(ratio, De)``;
    ``De = inf`` is Christensen's elastic limit), ``es`` the elasticity number
    ``mu V / ((beta0 + sum beta_k) R)`` (``es = 0``: the cover is not loaded,
    i.e. a rigid roll B moving with the cover's discrete material velocity).
    """

    def __init__(self, mesh: NipMesh, thickness: float, material: PronySeries, es: float, *,
                 re: float = 0.0, speed_ratio: float = 1.0) -> None:
        if not (np.isfinite(es) and es >= 0.0):
            raise InputError("es", f"the elasticity number must be >= 0 and finite, got {es}")
        if not (np.isfinite(speed_ratio) and speed_ratio >= 0.0):
            raise InputError("speed_ratio", f"S = V_A/V_B must be >= 0, got {speed_ratio}")
        if not 0.0 < thickness < 0.5:
            raise InputError("thickness", f"L/R must be in (0, 0.5), got {thickness}")
        self.spec = mesh
        self.thickness = float(thickness)
        self.material = material
        self.es = float(es)
        self.re = float(re)
        self.speed_ratio = float(speed_ratio)
        x = mesh.stations
        self.stations = x
        ncol = x.size
        self.n_columns = ncol

        # cover: reference sector with the liquid's stations (surface node k = column k)
        cm = cover_mesh(thickness, n_r=mesh.n_r, x_stations=x)
        self.cover = RollingCoverProblem(cm, material)
        self.X_surface = cm.nodes[cm.surface_nodes]  # (ncol, 2), cover frame
        # liquid: roll A fixed (centre (0, 1)); built on a valid (open) B boundary,
        # evaluated later on any deformed boundary through nodes_for
        bottom0 = self._bottom(np.zeros((ncol, 2)), 0.05)
        s = np.linspace(0.0, 1.0, 2 * mesh.n_y + 1)
        gm = GapMesh(mesh.n_x, mesh.n_y, bottom0, SlidingGapProblem.top_for(bottom0), s)
        self.liquid = SlidingGapProblem(gm, speed_ratio, FlowOptions(re=re))
        lq = self.liquid
        self.n_liquid = lq.n_dofs
        self.n_cover = self.cover.n_free
        self.n = self.n_liquid + self.n_cover

        # interface index maps
        self.b_dofs = lq.velocity_dofs[gm.roll_b_nodes].reshape(-1)  # (2 ncol,) liquid rows
        sdofs = self.cover.surface_u_dofs.reshape(-1)  # full cover numbering
        self.s_free = self.cover.free_map[sdofs]  # (2 ncol,) free cover index or -1
        keep = self.s_free >= 0
        self._P = sp.csr_matrix((np.ones(int(keep.sum())), (np.flatnonzero(keep),
                                 self.s_free[keep])), shape=(2 * ncol, self.n_cover))
        self._EB = sp.csr_matrix((np.ones(2 * ncol), (np.arange(2 * ncol), self.b_dofs)),
                                 shape=(2 * ncol, self.n_liquid))
        mask = np.ones(self.n_liquid)
        mask[self.b_dofs] = 0.0
        self._off_b = sp.diags(mask)
        self._M, self._D = self._interface_matrices()
        self._Mk = sp.kron(self._M, sp.eye(2), format="csr")
        self._Dk = sp.kron(self._D, sp.eye(2), format="csr")
        self._constraint_rows_L = (self._EB.T @ self._Mk @ self._EB).tocsr()
        self._constraint_rows_c = (-(self._EB.T @ self._Dk @ self._P)).tocsr()
        self._shift_dir = np.tile([0.0, -2.0], ncol)  # d bottom / d H0
        self.perm = band_permutation(self._station_keys())
        self.timings: dict[str, float] = {}
        self._scatter: Any = None
        self._csc: Any = None
        self._last_shape: tuple[bytes, Any] = (b"", None)

    # ------------------------------------------------------------------ geometry
    def _bottom(self, us: np.ndarray, h0: float) -> np.ndarray:
        return self.X_surface + us + np.array([0.0, -1.0 - 2.0 * h0])

    def split(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        y = np.asarray(y, dtype=float)
        return y[: self.n_liquid], y[self.n_liquid:]

    def surface_displacement(self, xc: np.ndarray) -> np.ndarray:
        return self.cover.full(xc)[self.cover.surface_u_dofs]

    def bottom(self, y: np.ndarray, h0: float) -> np.ndarray:
        """Roll B boundary nodes of the liquid mesh (deformed cover surface, liquid frame)."""
        return self._bottom(self.surface_displacement(self.split(y)[1]), h0)

    def _interface_matrices(self) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """``M_ab = int N_a N_b dS`` (reference arc length), ``D_ab = int N_a dN_b/dxi dxi``."""
        g, w = gauss_legendre(3)
        N, dN = lagrange_1d(g)  # (3 gauss, 3 nodes)
        s = self.cover.mesh.stations
        n_e = (s.size - 1) // 2
        idx = 2 * np.arange(n_e)[:, None] + np.arange(3)  # (n_e, 3) columns
        dsdxi = s[idx] @ dN.T  # (n_e, 3 gauss)
        Me = np.einsum("g,eg,ga,gb->eab", w, dsdxi, N, N)
        De = np.broadcast_to(np.einsum("g,ga,gb->ab", w, N, dN), Me.shape)
        rows = np.broadcast_to(idx[:, :, None], Me.shape).reshape(-1)
        cols = np.broadcast_to(idx[:, None, :], Me.shape).reshape(-1)
        shape = (s.size, s.size)
        M = sp.csr_matrix((Me.reshape(-1), (rows, cols)), shape=shape)
        D = sp.csr_matrix((np.asarray(De).reshape(-1), (rows, cols)), shape=shape)
        return M, D

    def _station_keys(self) -> np.ndarray:
        """Station (column) of every unknown, for the band ordering of the linear solver."""
        lq, gm = self.liquid, self.liquid.mesh
        key_l = np.empty(self.n_liquid)
        key_l[lq.velocity_dofs.reshape(-1)] = np.repeat(np.arange(gm.n_nodes) // gm.n_rows, 2)
        key_l[lq.pressure_dofs.reshape(-1)] = np.repeat(2 * (np.arange(gm.n_elements)
                                                            // gm.n_y) + 1, 3)
        cov, cm = self.cover, self.cover.mesh
        key_full = np.empty(cov.n_full)
        key_full[: cov.n_u] = np.repeat(np.arange(cm.n_nodes) // (2 * cm.n_r + 1), 2)
        et = np.arange(cm.n_elements) // cm.n_r
        key_full[cov.n_u: cov.n_u + cov.n_p] = np.repeat(2 * et + 1, 3)
        key_full[cov.n_u + cov.n_p:] = np.repeat(2 * et + 2, 9 * cov.n_modes)
        # small offsets keep liquid before cover within a column (any fixed tie-break works)
        return np.concatenate([key_l, key_full[cov.free] + 0.5])

    # ------------------------------------------------------------------ state
    def initial_state(self) -> np.ndarray:
        """Liquid at rest except roll A, cover unloaded (u = 0, pi = beta0, H = 0)."""
        return np.concatenate([self.liquid.initial_state(), self.cover.initial_guess()])

    # ------------------------------------------------------------------ equations
    def residual(self, y: np.ndarray, h0: float) -> np.ndarray:
        uL, xc = self.split(y)
        us = self.surface_displacement(xc)
        bottom = self._bottom(us, h0)
        rL = self.liquid.residual(uL, bottom)
        rL, rc = self._couple_residuals(rL, self.cover.residual(xc), uL, us)
        return np.concatenate([rL, rc])

    def residual_and_jacobian(self, y: np.ndarray, h0: float) -> tuple[np.ndarray, Any]:
        """Residual and exact Jacobian (CSR), assembled in one pass from element arrays.

        The liquid's volume, edge and shape element matrices, the cover's element
        matrices and the constant interface rows go through one precomputed
        scatter map (:meth:`_coupled_scatter`): liquid rows of roll B are sent to
        the cover's surface rows with weight ``Es``, shape columns to the cover's
        surface dofs. Same matrix as :meth:`residual_and_jacobian_blocks` (the
        readable block formula, checked against it in the tests), without the
        sparse products.
        """
        t0 = time.perf_counter()
        uL, xc = self.split(y)
        us = self.surface_displacement(xc)
        bottom = self._bottom(us, h0)
        lq, cov = self.liquid, self.cover
        rL, kv, kb = lq.residual_and_element_jacobians(uL, bottom)
        ks = lq.shape_element_jacobians(uL, bottom)
        self._last_shape = (self._state_key(uL, bottom), ks)  # dF/dH0 at this point reuses it
        d_vals = lq.shape_dirichlet(bottom)[2]
        rc_e, kc = cov.element_arrays(xc)
        t1 = time.perf_counter()
        rc = assemble_vector(rc_e, cov.rows, cov.n_free)
        rL, rc = self._couple_residuals(rL, rc, uL, us)
        scatter, b_rows, extra = self._coupled_scatter()
        w = np.where(b_rows, self.es, 1.0)[:, :, None]
        nv = kv.shape[0]
        J = scatter.assemble([kv * w[:nv], kb * w[nv:], ks * w, kc],
                             np.concatenate([extra[0], d_vals, extra[1]]))
        t2 = time.perf_counter()
        self.timings["element_arrays"] = self.timings.get("element_arrays", 0.0) + t1 - t0
        self.timings["assembly"] = self.timings.get("assembly", 0.0) + t2 - t1
        return np.concatenate([rL, rc]), J

    @staticmethod
    def _state_key(uL: np.ndarray, bottom: np.ndarray) -> bytes:
        return np.asarray(uL, dtype=float).tobytes() + np.asarray(bottom, dtype=float).tobytes()

    def _couple_residuals(self, rL: np.ndarray, rc: np.ndarray, uL: np.ndarray,
                          us: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cover rows ``+= Es r_B``; roll B's liquid rows ``:= M v_B - D x_s`` (in place)."""
        keep = self.s_free >= 0
        np.add.at(rc, self.s_free[keep], self.es * rL[self.b_dofs][keep])
        xs = (self.X_surface + us).reshape(-1)
        rL[self.b_dofs] = self._Mk @ uL[self.b_dofs] - self._Dk @ xs
        return rL, rc

    def _coupled_scatter(self) -> tuple[ScatterMap, np.ndarray, tuple[np.ndarray, np.ndarray]]:
        """Scatter map of the coupled matrix (built once), the liquid element rows that
        belong to roll B ``(ne + n_edge, 21)`` and the constant extra values
        (Dirichlet identity, interface constraint rows)."""
        if self._scatter is not None:
            return self._scatter
        lq, cov, nL = self.liquid, self.cover, self.n_liquid

        def shifted(idx: np.ndarray) -> np.ndarray:
            return np.where(idx >= 0, nL + idx, -1)

        row_map = np.arange(nL)
        row_map[self.b_dofs] = shifted(self.s_free)  # roll B's rows load the cover
        lrows = np.concatenate([lq.rows, lq.rows[lq.edge_elements]])
        is_b = np.zeros(nL, dtype=bool)
        is_b[self.b_dofs] = True
        b_rows = (lrows >= 0) & is_b[np.maximum(lrows, 0)]
        lrows = np.where(lrows >= 0, row_map[np.maximum(lrows, 0)], -1)
        lcols = np.concatenate([lq.dofs, lq.dofs[lq.edge_elements]])
        scols = shifted(self.s_free[lq.shape_columns])
        crows, ccols = shifted(cov.rows), shifted(cov.cols)

        def coo(r: np.ndarray, c: np.ndarray, keep: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
            shape = r.shape + c.shape[1:]
            rr = np.broadcast_to(r[:, :, None], shape)
            if keep is not None:  # structural zeros of the element matrices: dropped
                rr = np.where(keep, rr, -1)
            return rr.reshape(-1), np.broadcast_to(c[:, None, :], shape).reshape(-1)
        nv = lq.dofs.shape[0]
        # SuperLU factorises explicit zeros too: keep the liquid's zero pressure-pressure
        # blocks and the cover's zero blocks out of the pattern
        no_pp = np.ones((21, 21), dtype=bool)
        no_pp[18:, 18:] = False
        blocks = [coo(lrows[:nv], lcols[:nv], no_pp), coo(lrows[nv:], lcols[nv:], no_pp),
                  coo(lrows, scols), coo(crows, ccols, cover_element_pattern(cov))]
        d_rows, d_bcols, _ = lq.shape_dirichlet()
        con = sp.hstack([self._constraint_rows_L, self._constraint_rows_c]).tocoo()
        extra_r = np.concatenate([lq.dirichlet, d_rows, con.row])
        extra_c = np.concatenate([lq.dirichlet, shifted(self.s_free[d_bcols]), con.col])
        rows = np.concatenate([b[0] for b in blocks])
        cols = np.concatenate([b[1] for b in blocks])
        scatter = build_scatter(rows[:, None], cols[:, None], (self.n, self.n), extra_r, extra_c)
        self._scatter = (scatter, b_rows, (np.ones(lq.dirichlet.size), con.data))
        return self._scatter

    def residual_and_jacobian_blocks(self, y: np.ndarray, h0: float
                                     ) -> tuple[np.ndarray, Any]:
        """Reference: the coupled Jacobian from the liquid, shape and cover matrices by
        the block formula of docs/ehl.md (sparse products and ``bmat``)."""
        uL, xc = self.split(y)
        us = self.surface_displacement(xc)
        bottom = self._bottom(us, h0)
        rL, JL = self.liquid.residual_and_jacobian(uL, bottom)
        SL = self.liquid.shape_jacobian(uL, bottom)  # (nL, 2 ncol)
        rc, Jc = self.cover.residual_and_jacobian(xc)
        rL, rc = self._couple_residuals(rL, rc, uL, us)
        P, EB = self._P, self._EB
        SLP = SL @ P
        J_LL = self._off_b @ JL + self._constraint_rows_L
        J_Lc = self._off_b @ SLP + self._constraint_rows_c
        J_cL = self.es * (P.T @ (EB @ JL))
        J_cc = Jc + self.es * (P.T @ (EB @ SLP))
        J = sp.bmat([[J_LL, J_Lc], [J_cL, J_cc]], format="csr")
        return np.concatenate([rL, rc]), J

    def jacobian(self, y: np.ndarray, h0: float) -> Any:
        return self.residual_and_jacobian(y, h0)[1]

    def dF_dh0(self, y: np.ndarray, h0: float) -> np.ndarray:
        """``dF/dH0`` at fixed y: the shape sensitivity to the rigid shift (0, -2) of roll B."""
        uL, xc = self.split(y)
        bottom = self._bottom(self.surface_displacement(xc), h0)
        key, mats = self._last_shape
        d = self.liquid.shape_derivative(uL, self._shift_dir, bottom,
                                         mats if key == self._state_key(uL, bottom) else None)
        fc = np.zeros(self.n_cover)
        keep = self.s_free >= 0
        np.add.at(fc, self.s_free[keep], self.es * d[self.b_dofs][keep])
        d[self.b_dofs] = 0.0
        return np.concatenate([d, fc])

    def admissible(self, y: np.ndarray, h0: float) -> bool:
        """No inverted element in the liquid mesh (film open) nor in the deformed cover."""
        uL, xc = self.split(y)
        if not (np.all(np.isfinite(uL)) and np.all(np.isfinite(xc))):
            return False
        return (self.liquid.admissible(self._bottom(self.surface_displacement(xc), h0))
                and self.cover.admissible(xc))

    # ------------------------------------------------------------------ linear solver
    def linear_solver(self, tol: float = 1e-8) -> Any:
        """SuperLU (natural order) on the station-ordered matrix, with a checked residual.

        A bordered matrix ``[[J, c], [r^T, d]]`` (one extra row and column, the
        pseudo-arclength system of the continuation) is solved by block
        elimination with the factors of ``J``: factorising it whole puts a
        dense row in the band, and partial pivoting on it destroyed the band
        (measured 0.83 s against 0.057 s per factorisation at 7.8k unknowns).
        """
        perm = self.perm
        acc = self.timings
        m = perm.size

        def factor(a: Any) -> Any:
            t0 = time.perf_counter()
            lu = spla.splu(self._band_csc(a), permc_spec="NATURAL")
            acc["factor"] = acc.get("factor", 0.0) + time.perf_counter() - t0

            def solve_j(b: np.ndarray) -> np.ndarray:
                x = np.empty_like(b)
                x[perm] = lu.solve(b[perm])
                return x
            return solve_j

        def solve(a: Any, b: np.ndarray) -> np.ndarray:
            a = sp.csr_matrix(a)
            n = a.shape[0]
            if n == m:
                sj = factor(a)

                def apply(rhs: np.ndarray) -> np.ndarray:
                    return sj(rhs)
            elif n == m + 1:
                sj = factor(a[:m, :m])
                c = a[:m, m].toarray().ravel()
                rr = a[m, :m].toarray().ravel()
                d = float(a[m, m])
                z = sj(c)
                den = d - rr @ z

                def apply(rhs: np.ndarray) -> np.ndarray:
                    x1 = sj(rhs[:m])
                    xn = (rhs[m] - rr @ x1) / den
                    return np.concatenate([x1 - z * xn, [xn]])
            else:
                raise ValueError(f"matrix of size {n} for a problem of {m} unknowns")
            t1 = time.perf_counter()
            x = apply(b)
            bn = vector_norm(b) or 1.0
            res = b - a @ x
            k = 0
            while vector_norm(res) > tol * bn and k < 3:
                x = x + apply(res)
                res = b - a @ x
                k += 1
            acc["backsolve"] = acc.get("backsolve", 0.0) + time.perf_counter() - t1
            if vector_norm(res) > tol * bn:
                raise RuntimeError(f"linear solve: relative residual {vector_norm(res) / bn:.2e}")
            return x
        return solve

    def _band_csc(self, a: sp.csr_matrix) -> sp.csc_matrix:
        """``a`` in the station order, CSC. For the matrices of :meth:`residual_and_jacobian`
        (one sparsity pattern) this is one gather of the data array (index built once)."""
        scatter = self._scatter[0] if self._scatter is not None else None
        if (scatter is not None and a.shape == scatter.shape and a.nnz == scatter.nnz
                and (a.indices is scatter.indices or (
                    np.array_equal(a.indptr, scatter.indptr)
                    and np.array_equal(a.indices, scatter.indices)))):
            if self._csc is None:
                marker = sp.csr_matrix((np.arange(1.0, scatter.nnz + 1.0), scatter.indices,
                                        scatter.indptr), shape=scatter.shape)
                b = marker[self.perm][:, self.perm].tocsc()
                b.sort_indices()
                self._csc = (b.data.astype(np.int64) - 1, b.indices, b.indptr)
            idx, indices, indptr = self._csc
            return sp.csc_matrix((a.data[idx], indices, indptr), shape=a.shape)
        return a[self.perm][:, self.perm].tocsc()

    # ------------------------------------------------------------------ outputs
    def interface_force(self, y: np.ndarray, h0: float) -> np.ndarray:
        """Consistent nodal force ``(ncol, 2)`` of the liquid on the cover (liquid units)."""
        uL, xc = self.split(y)
        rL = self.liquid.residual(uL, self._bottom(self.surface_displacement(xc), h0))
        return -rL[self.b_dofs].reshape(-1, 2)

    def interface_traction(self, y: np.ndarray, h0: float) -> np.ndarray:
        """The multiplier ``lambda (ncol, 2)``: traction on the cover per reference length."""
        f = self.interface_force(y, h0)
        return np.column_stack([spla.spsolve(self._M.tocsc(), f[:, c]) for c in range(2)])

    def surface_flux(self, y: np.ndarray, h0: float) -> float:
        """``int_B v . m ds`` of the liquid through the deformed cover surface (3-pt Gauss)."""
        uL, xc = self.split(y)
        b = self._bottom(self.surface_displacement(xc), h0)
        v = uL[self.b_dofs].reshape(-1, 2)
        g, w = gauss_legendre(3)
        N, dN = lagrange_1d(g)
        n_e = (b.shape[0] - 1) // 2
        idx = 2 * np.arange(n_e)[:, None] + np.arange(3)
        vq = np.einsum("ga,eai->egi", N, v[idx])
        tq = np.einsum("ga,eai->egi", dN, b[idx])
        return float(np.sum(w * (vq[..., 1] * tq[..., 0] - vq[..., 0] * tq[..., 1])))
