r"""The monolithic elastohydrodynamic nip: liquid (Navier-Stokes) + rolling cover (any law).

docs/physics.md, section 3. One unknown vector ``y = [u_L | x_c]``:

* ``u_L``: every dof of the liquid (:class:`._liquid.SlidingGapProblem`, a
  :class:`~rollnip.fem.NavierStokesProblem` whose roll-A nodes stay above the
  cover's surface nodes; Q2 velocity, P1-disc pressure), roll B's velocity
  dofs left free (``impose_roll_b=False``);
* ``x_c``: the state of the :class:`~rollnip.cover.RollingCoverProblem`
  (displacement, solid pressure ``pi``, outflow histories of every mode).

Scales: lengths R, velocity V_B, liquid stress mu V / R, cover stress in the
cover law's stress scale G_scale (``beta0 + sum beta_k`` for Christensen's law,
``mu`` neo-Hookean, ``2 (c10 + c01)`` Mooney-Rivlin: :mod:`rollnip.cover._laws`);
cover stress = Es x liquid stress, ``Es = mu V / (G_scale R)``.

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

Jacobian: exact, sparse, assembled in one pass (:meth:`CoupledNipProblem.residual_and_jacobian`)
from the liquid's element Jacobians (derived from its pointwise weak form,
:mod:`rollnip.fem._forms`, checked against ``jacfwd``),
its shape Jacobian (6 JVPs per element through the spine map), the cover's element
Jacobians with their histories (for Christensen's law the hand-written chain rule of
``rollnip.cover._rolling._element_residual_and_jacobian``, checked against ``jacfwd``
of the same residual; for any other law ``jacfwd``), and the constant ``M`` and
``D``. ``dF/dH0`` is the shape Jacobian times the rigid shift ``(0, -2)`` of roll
B's nodes. The liquid's kernels and the cover's run at once, the cover's on the helper
thread, where a solve has two threads (:func:`rollnip.numerics.threads.on_two_threads`;
the two depend only on the state). Linear solves: :meth:`CoupledNipProblem.linear_solver`
(:mod:`rollnip.numerics.linear`, station order). Measurements: docs/ehl.md.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .._errors import InputError
from ..cover import CoverLaw, CoverLoading, PronySeries, RollingCoverProblem, as_law, cover_mesh
from ..fem import FlowOptions, GapMesh, nip_stations
from ..fem._assembly import ScatterMap, build_scatter
from ..fem._dofs import DofMap
from ..numerics import threads
from ..numerics.linear import LinearSolver
from ._interface import EdgeFluxConstraint, interface_matrices, line_flux
from ._liquid import SlidingGapProblem

__all__ = ["CoupledNipProblem", "NipGroups", "NipMesh", "MESH_PRESETS", "nip_mesh_spec",
           "cover_element_pattern", "DEFAULT_EXTENT", "DEFAULT_COVER_ENDS", "THICK_PRESETS",
           "THIN_COVER", "THICK_COVER", "PRESET_EXTENT"]

#: the 2D model's sector, x = -X ... +X (R), and its cover ends: free ends at X = 0.45
#: keep the end condition's effect on q* below 1e-4 (|clamped / free - 1| <= 4.1e-5 at
#: H0/R = -2e-3, 9.5e-5 at -5e-3), at the cost the clamped X = 0.3 sector had
#: (docs/ehl.md, "Cover ends")
DEFAULT_EXTENT = 0.45
DEFAULT_COVER_ENDS = "free"
#: the extent for which the presets' n_x are given (other extents scale n_x)
PRESET_EXTENT = 0.45

#: named meshes: (liquid/cover elements along x, liquid elements across, cover elements across)
MESH_PRESETS: dict[str, tuple[int, int, int]] = {
    "coarse": (40, 2, 2), "default": (80, 3, 3), "fine": (160, 4, 4)}
#: the presets for covers outside L/R = THIN_COVER ... THICK_COVER: a nested family, each
#: member's elements split in two in every direction in the next, more cover elements
#: across (docs/ehl.md, "Thick covers"; benchmarks/study_default_mesh.py)
THICK_PRESETS: dict[str, tuple[int, int, int]] = {
    "coarse": (40, 1, 2), "default": (80, 2, 4), "fine": (160, 4, 8)}
THIN_COVER = 0.03
THICK_COVER = 0.15


@dataclass(frozen=True)
class NipMesh:
    """Discretisation of the coupled nip: shared x-stations and the element counts.

    ``radial_ratio``: the cover's element thickness grows by this factor per element
    from the surface towards the core (1: uniform; > 1 grades the elements towards the
    loaded surface, for thick covers).
    """

    n_x: int
    n_y: int
    n_r: int
    extent: float
    nip_length: float
    radial_ratio: float = 1.0

    def __post_init__(self) -> None:
        if self.n_x < 4 or self.n_y < 1 or self.n_r < 1:
            raise InputError("mesh", f"need n_x >= 4, n_y >= 1, n_r >= 1, got "
                                     f"({self.n_x}, {self.n_y}, {self.n_r})")
        if not 0.0 < self.extent < 0.9:
            raise InputError("extent", f"must be in (0, 0.9) (lengths in R), got {self.extent}")
        if not 0.0 < self.nip_length <= self.extent:
            raise InputError("nip_length", f"must be in (0, extent], got {self.nip_length}")
        if not (np.isfinite(self.radial_ratio) and 0.1 <= self.radial_ratio <= 10.0):
            raise InputError("radial_ratio", f"must be in [0.1, 10], got {self.radial_ratio}")

    @property
    def stations(self) -> np.ndarray:
        return nip_stations(self.n_x, self.extent, self.nip_length)


def nip_mesh_spec(mesh: str | tuple[int, int, int] = "default",
                  extent: float = DEFAULT_EXTENT,
                  nip_length: float = 0.05, radial_ratio: float | None = None, *,
                  thickness: float | None = None,
                  preset_extent: float = PRESET_EXTENT) -> NipMesh:
    """:class:`NipMesh` from a preset name (:data:`MESH_PRESETS`) or ``(n_x, n_y, n_r)``.

    The presets' ``n_x`` are for ``preset_extent`` (:data:`PRESET_EXTENT`, 0.45) and
    scale with ``asinh(extent / l)`` for other extents (the same element sizes near the
    nip). For a cover (``thickness`` L/R) thinner than :data:`THIN_COVER` or thicker
    than :data:`THICK_COVER` a preset takes the thick-cover family
    (:data:`THICK_PRESETS`: fewer liquid elements across, more cover elements, graded
    towards the loaded surface with ``radial_ratio`` ``max(1, L/0.02)^(1/2^(k+1))`` for
    member k; docs/ehl.md, "Thick covers").

    ``nip_length`` grades the stations (``x = l sinh t``): element size ~``l dt``
    at the nip, growing like ``|x|``; the default 0.05 keeps the cover's surface
    elements below L/2 (docs/physics.md, docs/cover.md) across the contact at
    L/R = 0.05 on the default mesh. ``radial_ratio`` (default 1, or the thick
    preset's) grades the cover's elements (:class:`NipMesh`).

    >>> m = nip_mesh_spec("default", 0.45, thickness=0.3)
    >>> (m.n_x, m.n_y, m.n_r), round(m.radial_ratio, 3)
    ((80, 2, 4), 1.968)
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
        if thickness is not None and not THIN_COVER <= thickness <= THICK_COVER:
            n_x, n_y, n_r = THICK_PRESETS[mesh]
            if radial_ratio is None:
                member = list(THICK_PRESETS).index(mesh)  # coarse, default, fine
                radial_ratio = max(1.0, thickness / 0.02) ** (0.5 ** (member + 1))
        # keep the presets' element size at the nip for other extents
        l_ = min(nip_length, extent)
        n_x = 2 * max(2, round(0.5 * n_x * np.arcsinh(extent / l_)
                               / np.arcsinh(preset_extent / l_)))
    else:
        if len(mesh) != 3:
            raise InputError("mesh", f"give a preset name or (n_x, n_y, n_r), got {mesh}")
        n_x, n_y, n_r = (int(v) for v in mesh)
    return NipMesh(n_x, n_y, n_r, float(extent), float(min(nip_length, extent)),
                   1.0 if radial_ratio is None else float(radial_ratio))


def cover_element_pattern(cover: RollingCoverProblem) -> np.ndarray:
    """Structurally non-zero entries ``(ne, nr, nd)`` of the cover's element Jacobians
    (:meth:`RollingCoverProblem.element_pattern`, which depends on the law's history)."""
    return cover.element_pattern()


@dataclass(frozen=True)
class NipGroups:
    """The parameters of the coupled nip's equations: the gap ``h0`` (H0/R), the
    elasticity number ``es`` and the cover's ``law`` (its constants: Christensen's
    ratio and De, a Prony series, a hyperelastic law; same class and mode count as the
    problem's). Every residual and Jacobian method of :class:`CoupledNipProblem` takes
    one, so a continuation in any group changes this record, never the problem."""

    h0: float
    es: float
    law: CoverLaw

    def replace(self, **changes: Any) -> NipGroups:
        """A copy with some groups changed (``groups.replace(h0=-1e-3)``)."""
        return dataclasses.replace(self, **changes)


#: what the coupled problem's methods take: the groups, or H0/R alone (the problem's
#: own Es and law)
At = NipGroups | float


class CoupledNipProblem:
    """Discrete coupled nip: residual, exact Jacobian, ``dF/dH0``, admissibility, outputs.

    Parameters
    ----------
    mesh:
        The shared stations and element counts (:func:`nip_mesh_spec`).
    thickness:
        Cover thickness L/R, in (0, 0.5).
    material:
        The cover's law in its own stress scale: a :class:`~rollnip.cover.CoverLaw`
        (e.g. ``MooneyRivlin(c10, c01).dimensionless()``) or a dimensionless
        :class:`PronySeries` (Christensen's law, ``from_ratio(ratio, De)``; ``De = inf``
        is its elastic limit).
    es:
        Elasticity number ``mu V / (G_scale R)``, ``G_scale`` the law's stress scale
        (``beta0 + sum beta_k`` for Christensen's law, docs/cover.md); ``es = 0``: the
        cover is not loaded (a rigid roll B moving with the cover's discrete material
        velocity).
    re, speed_ratio:
        Reynolds number and S = V_A / V_B.
    cover_ends:
        The cover sector's entry and exit faces: ``"free"`` (traction-free, the
        default) or ``"clamped"`` (u = 0), :data:`rollnip.cover.COVER_ENDS`.
    no_penetration:
        True (default): the liquid's velocity on the cover is projected with zero net
        flux through every surface edge (:mod:`._interface`; one multiplier per edge is
        an unknown), so the flux is the same through every section to solver
        precision. False: the plain projection ``M v_B = D x_s`` (liquid crossed the
        kinked surface: section fluxes 1-1.7% apart on the default mesh).

    The unknowns are ``y = [u_liquid (n_liquid) | x_cover (n_cover)]`` (:meth:`split`,
    :attr:`dofmap`). Every method takes the state and the groups ``at``
    (:class:`NipGroups`, or H0/R alone with the problem's own ``es`` and law:
    :meth:`groups`), so a trace in any group reuses one problem.

    >>> from rollnip.cover import NeoHookean
    >>> problem = CoupledNipProblem(nip_mesh_spec((8, 1, 1)), 0.05, NeoHookean(1.0), 1e-4)
    >>> problem.n == problem.n_liquid + problem.n_cover + problem.n_edges
    True
    >>> bool(abs(problem.residual(problem.initial_state(), 3e-3)).max() > 0)  # roll A moves
    True
    """

    def __init__(self, mesh: NipMesh, thickness: float, material: CoverLaw | PronySeries,
                 es: float, *, re: float = 0.0, speed_ratio: float = 1.0,
                 cover_ends: str = DEFAULT_COVER_ENDS, no_penetration: bool = True) -> None:
        if not (np.isfinite(es) and es >= 0.0):
            raise InputError("es", f"the elasticity number must be >= 0 and finite, got {es}")
        if not (np.isfinite(speed_ratio) and speed_ratio >= 0.0):
            raise InputError("speed_ratio", f"S = V_A/V_B must be >= 0, got {speed_ratio}")
        if not 0.0 < thickness < 0.5:
            raise InputError("thickness", f"L/R must be in (0, 0.5), got {thickness}")
        self.spec = mesh
        self.thickness = float(thickness)
        self.es = float(es)
        self.re = float(re)
        self.speed_ratio = float(speed_ratio)
        x = mesh.stations
        self.stations = x
        n_columns = x.size
        self.n_columns = n_columns

        # cover: reference sector with the liquid's stations (surface node k = column k)
        sector = cover_mesh(thickness, n_r=mesh.n_r, x_stations=x,
                            radial_ratio=mesh.radial_ratio)
        self.cover = RollingCoverProblem(sector, as_law(material), ends=cover_ends)
        self.X_surface = sector.nodes[sector.surface_nodes]  # (n_columns, 2), cover frame
        # liquid: roll A fixed (centre (0, 1)); built on a valid (open) B boundary,
        # evaluated later on any deformed boundary through nodes_for
        bottom0 = self._bottom(np.zeros((n_columns, 2)), 0.05)
        s = np.linspace(0.0, 1.0, 2 * mesh.n_y + 1)
        gap = GapMesh(mesh.n_x, mesh.n_y, bottom0, SlidingGapProblem.top_for(bottom0), s)
        self.liquid = SlidingGapProblem(gap, speed_ratio, FlowOptions(re=re))
        liquid = self.liquid
        self.n_liquid = liquid.n_dofs
        self.n_cover = self.cover.n
        #: zero net flux through every cover edge (None: the plain projection)
        self.flux = EdgeFluxConstraint(n_columns) if no_penetration else None
        self.n_edges = 0 if self.flux is None else self.flux.n_edges
        self.n = self.n_liquid + self.n_cover + self.n_edges
        #: the unknowns: ``liquid.velocity``, ``liquid.pressure``, ``cover.u``, ``cover.pi``,
        #: ``cover.history``, ``interface.flux`` (the edges' flux multipliers)
        #: (:class:`rollnip.fem._dofs.DofMap`: every unknown in the state, prescribed ones
        #: with identity rows; within a station the liquid, the cover, the multipliers)
        parts = {"liquid": liquid.dofmap, "cover": self.cover.dofmap}
        if self.flux is not None:
            # an edge's multiplier just before the edge's first node column (the stack adds
            # 0.5): the least fill of the placements measured (nnz of L + U at the base
            # case, default mesh: 2,099,332 against 2,096,729 without the multipliers and
            # 2,126,501 after the middle column)
            parts["interface"] = DofMap.build({"flux": np.arange(self.n_edges)},
                                              2.0 * np.arange(self.n_edges) - 0.6)
        self.dofmap = DofMap.stack(parts, tie_break=0.25)

        # interface index maps
        n_b = 2 * n_columns
        self.b_dofs = liquid.velocity_dofs[gap.roll_b_nodes].reshape(-1)  # (2 ncol,) rows
        surface_dofs = self.cover.surface_u_dofs.reshape(-1)  # (2 ncol,) cover state indices
        #: the cover rows the liquid's reaction on the surface loads: the surface dofs,
        #: -1 where prescribed (the two fixed end nodes carry it as a support reaction)
        self.surface_rows = self.cover.dofmap.element_rows(surface_dofs)
        #: cover state -> surface node displacements ``(2 ncol, n_cover)`` (``P`` in
        #: docs/ehl.md)
        self.surface_map = sp.csr_matrix(
            (np.ones(n_b), (np.arange(n_b), surface_dofs)), shape=(n_b, self.n_cover))
        keep = self.surface_rows >= 0
        #: the same without the prescribed dofs: ``P_load^T`` sends the liquid's reaction
        #: to the cover rows it loads
        self._surface_load = sp.csr_matrix(
            (np.ones(int(keep.sum())), (np.flatnonzero(keep), self.surface_rows[keep])),
            shape=(n_b, self.n_cover))
        self._roll_b_rows = sp.csr_matrix((np.ones(n_b), (np.arange(n_b), self.b_dofs)),
                                          shape=(n_b, self.n_liquid))  # E_B
        mask = np.ones(self.n_liquid)
        mask[self.b_dofs] = 0.0
        self._off_roll_b = sp.diags(mask)
        #: ``M_ab = int N_a N_b dS`` and ``D_ab = int N_a dN_b/dxi dxi`` over the surface
        #: nodes (scalar, ``(n_columns, n_columns)``): the weak no-slip ``M v_B = D x_s``
        self.interface_mass, self.interface_tangent = self._interface_matrices()
        self._mass_xy = sp.kron(self.interface_mass, sp.eye(2), format="csr")
        self._tangent_xy = sp.kron(self.interface_tangent, sp.eye(2), format="csr")
        self._constraint_liquid = (self._roll_b_rows.T @ self._mass_xy
                                   @ self._roll_b_rows).tocsr()
        self._constraint_cover = (-(self._roll_b_rows.T @ self._tangent_xy
                                    @ self.surface_map)).tocsr()
        self._dbottom_dh0 = np.tile([0.0, -2.0], n_columns)  # a change of H0 shifts roll B
        self.perm = self.dofmap.band_order()
        self.timings: dict[str, float] = {}
        self._scatter: Any = None
        self._solvers: dict[float, LinearSolver] = {}
        self._last_shape: tuple[bytes, Any] = (b"", None)

    # ------------------------------------------------------------------ the groups
    @property
    def law(self) -> CoverLaw:
        """The cover's :class:`~rollnip.cover.CoverLaw` this problem was built with."""
        return self.cover.law

    @property
    def material(self) -> PronySeries | None:
        """Christensen's :class:`PronySeries` of :attr:`law` (None for another law)."""
        return self.cover.material

    def groups(self, h0: float) -> NipGroups:
        """The groups at H0/R = ``h0`` with the problem's own ``es`` and law."""
        return NipGroups(float(h0), self.es, self.law)

    def _at(self, at: At) -> NipGroups:
        return at if isinstance(at, NipGroups) else self.groups(float(at))

    def _cover_at(self, at: NipGroups) -> CoverLoading | None:
        return None if at.law is self.law else CoverLoading(law=at.law)

    # ------------------------------------------------------------------ geometry
    def _bottom(self, u_surface: np.ndarray, h0: float) -> np.ndarray:
        return self.X_surface + u_surface + np.array([0.0, -1.0 - 2.0 * h0])

    def split(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(u_liquid, x_cover)`` views of the coupled state ``y``."""
        y = np.asarray(y, dtype=float)
        return y[: self.n_liquid], y[self.n_liquid: self.n_liquid + self.n_cover]

    def multipliers(self, y: np.ndarray) -> np.ndarray:
        """The edges' flux multipliers ``mu (n_edges,)`` of the state (empty without the
        no-penetration constraint)."""
        return np.asarray(y, dtype=float)[self.n_liquid + self.n_cover:]

    def surface_displacement(self, x_cover: np.ndarray) -> np.ndarray:
        """Displacements ``(n_columns, 2)`` of the cover's surface nodes."""
        return np.asarray(x_cover)[self.cover.surface_u_dofs]

    def bottom(self, y: np.ndarray, at: At) -> np.ndarray:
        """Roll B boundary nodes of the liquid mesh (deformed cover surface, liquid frame)."""
        return self._bottom(self.surface_displacement(self.split(y)[1]), self._at(at).h0)

    def _interface_matrices(self) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """``M_ab = int N_a N_b dS`` (reference arc length), ``D_ab = int N_a dN_b/dxi dxi``."""
        return interface_matrices(self.cover.mesh.stations)

    # ------------------------------------------------------------------ state
    def initial_state(self) -> np.ndarray:
        """Liquid at rest except roll A, cover unloaded (u = 0, H = 0, pi = the law's
        unloaded pressure, ``beta0`` for Christensen's law)."""
        return np.concatenate([self.liquid.initial_state(), self.cover.initial_guess(),
                               np.zeros(self.n_edges)])

    # ------------------------------------------------------------------ equations
    def residual(self, y: np.ndarray, at: At) -> np.ndarray:
        """Coupled residual ``(n,)`` at the state ``y`` and the groups ``at`` (docs/ehl.md
        rows)."""
        at = self._at(at)
        u_liquid, x_cover = self.split(y)
        u_surface = self.surface_displacement(x_cover)
        bottom = self._bottom(u_surface, at.h0)
        loading = self._cover_at(at)
        r_liquid, r_cover = threads.on_two_threads(
            lambda: self.liquid.residual(u_liquid, bottom),
            lambda: self.cover.residual(x_cover, loading))
        r_liquid, r_cover = self._couple_residuals(r_liquid, r_cover, u_liquid, u_surface,
                                                   at.es, self.multipliers(y))
        return np.concatenate([r_liquid, r_cover, self._flux_rows(u_liquid, u_surface)])

    def residual_and_jacobian(self, y: np.ndarray, at: At) -> tuple[np.ndarray, Any]:
        """Residual and exact Jacobian (CSR), assembled in one pass from element arrays.

        The liquid's volume, edge and shape element matrices, the cover's element
        matrices and the constant interface rows go through one precomputed
        scatter map (:meth:`_coupled_scatter`): liquid rows of roll B are sent to
        the cover's surface rows with weight ``Es``, shape columns to the cover's
        surface dofs. Same matrix as :meth:`residual_and_jacobian_blocks` (the
        readable block formula, checked against it in the tests), without the
        sparse products. Adds ``element_arrays`` and ``assembly`` seconds to
        :attr:`timings`.
        """
        t0 = time.perf_counter()
        at = self._at(at)
        u_liquid, x_cover = self.split(y)
        u_surface = self.surface_displacement(x_cover)
        bottom = self._bottom(u_surface, at.h0)
        liquid, cover = self.liquid, self.cover
        loading = self._cover_at(at)

        def liquid_arrays() -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
            return (liquid.residual_and_element_jacobians(u_liquid, bottom),
                    liquid.shape_element_jacobians(u_liquid, bottom))
        ((r_liquid, k_volume, k_edge), k_shape), (r_cover_e, k_cover) = threads.on_two_threads(
            liquid_arrays, lambda: cover.element_arrays(x_cover, loading))
        # dF/dH0 at this point reuses the shape matrices
        self._last_shape = (self._state_key(u_liquid, bottom), k_shape)
        roll_a_shape_values = liquid.shape_dirichlet(bottom)[2]
        t1 = time.perf_counter()
        r_cover = cover.assembled_residual(x_cover, r_cover_e)
        mu = self.multipliers(y)
        r_liquid, r_cover = self._couple_residuals(r_liquid, r_cover, u_liquid, u_surface,
                                                   at.es, mu)
        scatter, on_roll_b, constant_values = self._coupled_scatter()
        weight = np.where(on_roll_b, at.es, 1.0)[:, :, None]
        n_volume = k_volume.shape[0]
        J = scatter.assemble([k_volume * weight[:n_volume], k_edge * weight[n_volume:],
                              k_shape * weight, k_cover],
                             np.concatenate([constant_values[0], roll_a_shape_values,
                                             constant_values[1],
                                             self._flux_values(u_liquid, u_surface, mu)]))
        t2 = time.perf_counter()
        self.timings["element_arrays"] = self.timings.get("element_arrays", 0.0) + t1 - t0
        self.timings["assembly"] = self.timings.get("assembly", 0.0) + t2 - t1
        return np.concatenate([r_liquid, r_cover, self._flux_rows(u_liquid, u_surface)]), J

    # ------------------------------------------------------------------ no penetration
    def _surface_positions(self, u_surface: np.ndarray) -> np.ndarray:
        return self.X_surface + u_surface

    def _flux_rows(self, u_liquid: np.ndarray, u_surface: np.ndarray) -> np.ndarray:
        """The edges' net fluxes (the multipliers' rows)."""
        if self.flux is None:
            return np.zeros(0)
        v = u_liquid[self.b_dofs].reshape(-1, 2)
        return self.flux.fluxes(v, self._surface_positions(u_surface))

    def _flux_values(self, u_liquid: np.ndarray, u_surface: np.ndarray, mu: np.ndarray
                     ) -> np.ndarray:
        """Jacobian values of the constraint, in the order of :meth:`_flux_pattern`."""
        if self.flux is None:
            return np.zeros(0)
        v = u_liquid[self.b_dofs].reshape(-1, 2)
        vals = self.flux.values(v, self._surface_positions(u_surface), mu)
        return np.concatenate([vals[k] for k in ("v_x", "v_mu", "flux_v", "flux_x")])

    def _flux_pattern(self) -> tuple[np.ndarray, np.ndarray]:
        """Global (rows, cols) of the constraint's Jacobian entries: roll B's velocity
        rows x the cover surface and the multipliers, the flux rows x roll B's
        velocities and the cover surface."""
        if self.flux is None:
            empty = np.zeros(0, dtype=np.int64)
            return empty, empty
        pat = self.flux.pattern()
        surface = self.n_liquid + self.cover.surface_u_dofs.reshape(-1)
        mu0 = self.n_liquid + self.n_cover
        rows = [self.b_dofs[pat["v_x"][0]], self.b_dofs[pat["v_mu"][0]],
                mu0 + pat["flux_v"][0], mu0 + pat["flux_x"][0]]
        cols = [surface[pat["v_x"][1]], mu0 + pat["v_mu"][1],
                self.b_dofs[pat["flux_v"][1]], surface[pat["flux_x"][1]]]
        return np.concatenate(rows), np.concatenate(cols)

    @staticmethod
    def _state_key(u_liquid: np.ndarray, bottom: np.ndarray) -> bytes:
        return (np.asarray(u_liquid, dtype=float).tobytes()
                + np.asarray(bottom, dtype=float).tobytes())

    def _couple_residuals(self, r_liquid: np.ndarray, r_cover: np.ndarray,
                          u_liquid: np.ndarray, u_surface: np.ndarray, es: float,
                          mu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cover rows ``+= Es r_B``; roll B's liquid rows ``:= M v_B - D x_s (+ sum_e mu_e
        c_e)`` (in place)."""
        keep = self.surface_rows >= 0
        np.add.at(r_cover, self.surface_rows[keep], es * r_liquid[self.b_dofs][keep])
        x_surface = self._surface_positions(u_surface)
        r_liquid[self.b_dofs] = (self._mass_xy @ u_liquid[self.b_dofs]
                                 - self._tangent_xy @ x_surface.reshape(-1))
        if self.flux is not None:
            r_liquid[self.b_dofs] += self.flux.velocity_rows(x_surface, mu).reshape(-1)
        return r_liquid, r_cover

    def _coupled_scatter(self) -> tuple[ScatterMap, np.ndarray, tuple[np.ndarray, np.ndarray]]:
        """Scatter map of the coupled matrix (built once), the liquid element rows that
        belong to roll B ``(ne + n_edge, 21)`` and the constant extra values
        (Dirichlet identity, interface constraint rows)."""
        if self._scatter is not None:
            return self._scatter
        liquid, cover, n_liquid = self.liquid, self.cover, self.n_liquid

        def shifted(idx: np.ndarray) -> np.ndarray:
            return np.where(idx >= 0, n_liquid + idx, -1)

        row_map = np.arange(n_liquid)
        row_map[self.b_dofs] = shifted(self.surface_rows)  # roll B's rows load the cover
        liquid_rows = np.concatenate([liquid.rows, liquid.rows[liquid.edge_elements]])
        is_b = np.zeros(n_liquid, dtype=bool)
        is_b[self.b_dofs] = True
        on_roll_b = (liquid_rows >= 0) & is_b[np.maximum(liquid_rows, 0)]
        liquid_rows = np.where(liquid_rows >= 0, row_map[np.maximum(liquid_rows, 0)], -1)
        liquid_cols = np.concatenate([liquid.dofs, liquid.dofs[liquid.edge_elements]])
        surface_dofs = cover.surface_u_dofs.reshape(-1)
        shape_cols = shifted(surface_dofs[liquid.shape_columns])
        cover_rows, cover_cols = shifted(cover.rows), shifted(cover.dofs)

        def coo(r: np.ndarray, c: np.ndarray, keep: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
            shape = r.shape + c.shape[1:]
            rr = np.broadcast_to(r[:, :, None], shape)
            if keep is not None:  # structural zeros of the element matrices: dropped
                rr = np.where(keep, rr, -1)
            return rr.reshape(-1), np.broadcast_to(c[:, None, :], shape).reshape(-1)
        n_volume = liquid.dofs.shape[0]
        # SuperLU factorises explicit zeros too: keep the liquid's zero pressure-pressure
        # blocks and the cover's zero blocks out of the pattern
        no_pp = np.ones((21, 21), dtype=bool)
        no_pp[18:, 18:] = False
        blocks = [coo(liquid_rows[:n_volume], liquid_cols[:n_volume], no_pp),
                  coo(liquid_rows[n_volume:], liquid_cols[n_volume:], no_pp),
                  coo(liquid_rows, shape_cols),
                  coo(cover_rows, cover_cols, cover.element_pattern())]
        a_rows, a_cols, _ = liquid.shape_dirichlet()
        constraint = sp.hstack([self._constraint_liquid, self._constraint_cover]).tocoo()
        cover_fixed = shifted(cover.dofmap.prescribed)
        flux_rows, flux_cols = self._flux_pattern()
        extra_rows = np.concatenate([liquid.dirichlet, a_rows, constraint.row, cover_fixed,
                                     flux_rows])
        extra_cols = np.concatenate([liquid.dirichlet, shifted(surface_dofs[a_cols]),
                                     constraint.col, cover_fixed, flux_cols])
        rows = np.concatenate([b[0] for b in blocks])
        cols = np.concatenate([b[1] for b in blocks])
        scatter = build_scatter(rows[:, None], cols[:, None], (self.n, self.n), extra_rows,
                                extra_cols)
        self._scatter = (scatter, on_roll_b, (np.ones(liquid.dirichlet.size),
                                              np.concatenate([constraint.data,
                                                              np.ones(cover_fixed.size)])))
        return self._scatter

    def residual_and_jacobian_blocks(self, y: np.ndarray, at: At
                                     ) -> tuple[np.ndarray, Any]:
        """Reference: the coupled Jacobian from the liquid, shape and cover matrices by
        the block formula of docs/ehl.md (sparse products and ``bmat``)."""
        at = self._at(at)
        u_liquid, x_cover = self.split(y)
        u_surface = self.surface_displacement(x_cover)
        bottom = self._bottom(u_surface, at.h0)
        r_liquid, jac_liquid = self.liquid.residual_and_jacobian(u_liquid, bottom)
        shape_liquid = self.liquid.shape_jacobian(u_liquid, bottom)  # (n_liquid, 2 ncol)
        r_cover, jac_cover = self.cover.residual_and_jacobian(x_cover, self._cover_at(at))
        mu = self.multipliers(y)
        r_liquid, r_cover = self._couple_residuals(r_liquid, r_cover, u_liquid, u_surface,
                                                   at.es, mu)
        P, P_load, E_B = self.surface_map, self._surface_load, self._roll_b_rows
        shape_cover = shape_liquid @ P  # liquid rows w.r.t. the cover's state
        blocks = [[self._off_roll_b @ jac_liquid + self._constraint_liquid,
                   self._off_roll_b @ shape_cover + self._constraint_cover, None],
                  [at.es * (P_load.T @ (E_B @ jac_liquid)),
                   jac_cover + at.es * (P_load.T @ (E_B @ shape_cover)), None],
                  [None, None, sp.csr_matrix((self.n_edges, self.n_edges))]]
        if not self.n_edges:
            blocks = [row[:2] for row in blocks[:2]]
        rows, cols = self._flux_pattern()
        flux = sp.csr_matrix((self._flux_values(u_liquid, u_surface, mu), (rows, cols)),
                             shape=(self.n, self.n))
        return (np.concatenate([r_liquid, r_cover, self._flux_rows(u_liquid, u_surface)]),
                (sp.bmat(blocks, format="csr") + flux).tocsr())

    def jacobian(self, y: np.ndarray, at: At) -> Any:
        """Exact Jacobian (CSR) of :meth:`residual`."""
        return self.residual_and_jacobian(y, at)[1]

    def dF_dh0(self, y: np.ndarray, at: At) -> np.ndarray:
        """``dF/dH0`` at fixed y: the shape sensitivity to the rigid shift (0, -2) of roll B."""
        at = self._at(at)
        u_liquid, x_cover = self.split(y)
        bottom = self._bottom(self.surface_displacement(x_cover), at.h0)
        key, mats = self._last_shape
        d = self.liquid.shape_derivative(
            u_liquid, self._dbottom_dh0, bottom,
            mats if key == self._state_key(u_liquid, bottom) else None)
        d_cover = np.zeros(self.n_cover)
        keep = self.surface_rows >= 0
        np.add.at(d_cover, self.surface_rows[keep], at.es * d[self.b_dofs][keep])
        d[self.b_dofs] = 0.0  # the interface rows do not move with a rigid shift
        return np.concatenate([d, d_cover, np.zeros(self.n_edges)])

    def dF_des(self, y: np.ndarray, at: At) -> np.ndarray:
        """``dF/dEs`` at fixed y: ``[0; P_load^T r_B]``, the liquid's reaction on the cover rows."""
        u_liquid, x_cover = self.split(y)
        r_liquid = self.liquid.residual(u_liquid, self._bottom(
            self.surface_displacement(x_cover), self._at(at).h0))
        out = np.zeros(self.n)
        keep = self.surface_rows >= 0
        np.add.at(out, self.n_liquid + self.surface_rows[keep], r_liquid[self.b_dofs][keep])
        return out

    def admissible(self, y: np.ndarray, at: At) -> bool:
        """No inverted element in the liquid mesh (film open) nor in the deformed cover."""
        u_liquid, x_cover = self.split(y)
        if not (np.all(np.isfinite(u_liquid)) and np.all(np.isfinite(x_cover))):
            return False
        h0 = self._at(at).h0
        return (self.liquid.admissible(self._bottom(self.surface_displacement(x_cover), h0))
                and self.cover.admissible(x_cover))

    # ------------------------------------------------------------------ linear solver
    def linear_solver(self, tol: float = 1e-8) -> LinearSolver:
        """The checked default solver (:func:`~rollnip.numerics.linear.default_solver`).

        One :class:`~rollnip.numerics.linear.LinearSolver` per tolerance and problem,
        so the gather index of the station-ordered CSC is built once for the
        coupled pattern. Matrices of ``n + k`` unknowns (the pseudo-arclength row and
        column, the load row of a prescribed load, or both) are solved by block
        elimination with the factors of ``J``. Its timings accumulate in
        :attr:`timings` (``factor``, ``backsolve``, ``check``).
        """
        solver = self._solvers.get(tol)
        if solver is None:
            solver = LinearSolver(permutation=self.perm, tol=tol, refine=3,
                                  timings=self.timings)
            self._solvers[tol] = solver
        return solver

    # ------------------------------------------------------------------ outputs
    def interface_force(self, y: np.ndarray, at: At, full: np.ndarray | None = None
                        ) -> np.ndarray:
        """Consistent nodal force ``(ncol, 2)`` of the liquid on the cover (liquid units);
        ``full``: the liquid's :func:`~rollnip.fem._outputs.reactions` at this state, if
        already evaluated (roll B's rows are free rows of the liquid's residual)."""
        if full is None:
            u_liquid, x_cover = self.split(y)
            full = self.liquid.residual(u_liquid, self._bottom(
                self.surface_displacement(x_cover), self._at(at).h0))
        return -full[self.b_dofs].reshape(-1, 2)

    def interface_traction(self, y: np.ndarray, at: At, full: np.ndarray | None = None
                           ) -> np.ndarray:
        """The multiplier ``lambda (ncol, 2)``: traction on the cover per reference length
        (liquid units, ``mu V / R``; the cover carries ``Es`` times it); ``full`` as for
        :meth:`interface_force`."""
        f = self.interface_force(y, at, full)
        mass = self.interface_mass.tocsc()
        return np.column_stack([spla.spsolve(mass, f[:, c]) for c in range(2)])

    def surface_flux(self, y: np.ndarray, at: At) -> float:
        """``int_B v . m ds`` of the liquid through the deformed cover surface (3-pt Gauss)."""
        u_liquid, x_cover = self.split(y)
        b = self._bottom(self.surface_displacement(x_cover), self._at(at).h0)
        return -line_flux(b, u_liquid[self.b_dofs].reshape(-1, 2))
