r"""The film-splitting nip on a deformable cover: liquid, free meniscus and cover, one Newton.

docs/physics.md, sections 3 and 3.7. The liquid and its free surface are the rigid
film split's (:mod:`rollnip.fem._film_split`: the two-block spine mesh, the capillary and
kinematic rows) with roll B's wall nodes on the cover's deformed surface, and the cover
is the submerged nip's (:mod:`._coupled`: the rolling cover of any law, the weak no-slip
on its material velocity, every cover edge without net flux, the cover loaded by ``Es``
times the liquid's consistent nodal reaction). One unknown vector::

    y = [u_L (velocity, pressure, spine lengths) | x_c (the cover's state) | mu (edges)]

Frame (liquid): roll A's centre at ``(0, 1 + H0)``, roll B's at ``(0, -1 - H0)``; the
cover's reference sector (centre at the origin, its surface stations the x of roll B's
wall nodes in the liquid mesh: the nip block's stations, then film B's base path) is
shifted by ``(0, -1 - H0)``, so roll B's wall node k sits at ``b_k = B_k + u_k`` with
``B_k`` the rigid film split's node and ``u_k`` the cover's surface displacement there.

The liquid's nodes follow ``b``: the nip block's and the cut's spines slide with their
wall node (roll A's node above the same x, as the submerged nip's sliding gap), film B's
spines start at their wall node in their fixed directions. The shape terms of every
element, of the free surface and of the prescribed rows along ``b`` are exact
(:meth:`FilmSplitProblem.residual_and_jacobians`); film B's outflow line keeps the rigid
rotation of roll B (the cover has recovered 15 gaps downstream; the surface
displacement there is reported as ``outflow_displacement``).

Scales: lengths R, velocity V_B, liquid stress mu V_B / R, cover stress in the law's
stress scale; ``Es = mu V_B / (G_scale R)`` as in :mod:`._coupled`.

The mesh is the rigid film split's, built around the rigid meniscus at the same gap and
Ca and rebuilt around the computed meniscus as the cover softens (continuation in Es
from the rigid solution). Small gaps and interferences, where rigid rolls give no start,
are reached from H0/R = ``GAP_START`` by closing the gap at the same Es.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from .._errors import ConvergenceError, InputError
from ..cover import CoverLaw, PronySeries, RollingCoverProblem, as_law, cover_mesh
from ..fem._film_split import (
    FILM_SPLIT_NEWTON,
    REMESH_TOL,
    FilmSplitMesh,
    FilmSplitOutputs,
    FilmSplitProblem,
    Meniscus,
    _counts,
    film_split_mesh,
    solve_film_split_fem,
    wall_and_meniscus,
)
from ..numerics import threads
from ..numerics.linear import LinearSolver, vector_norm
from ..numerics.newton import NewtonOptions, NewtonResult, holding, newton
from ._coupled import DEFAULT_COVER_ENDS
from ._interface import EdgeFluxConstraint, interface_matrices, line_flux

__all__ = ["DeformableFilmSplitProblem", "DeformableFilmSplitResult",
           "solve_film_split_nip"]

class DeformableFilmSplitProblem:
    """Residual and exact Jacobian of the film-splitting nip on a rolling cover.

    ``mesh`` the liquid's :class:`~rollnip.fem._film_split.FilmSplitMesh`, ``thickness``
    L/R, ``material`` the cover's law (a :class:`~rollnip.cover.CoverLaw` or a
    dimensionless :class:`PronySeries`), ``speed_ratio`` S, ``ca`` Ca, ``re`` Re;
    ``n_r`` cover elements across, ``radial_ratio`` their grading, ``cover_ends``
    ``"free"`` or ``"clamped"``. Every method takes the state and ``es``.
    """

    def __init__(self, mesh: FilmSplitMesh, thickness: float, material: CoverLaw | PronySeries,
                 *, speed_ratio: float = 1.0, ca: float, re: float = 0.0, n_r: int = 3,
                 radial_ratio: float = 1.0, cover_ends: str = DEFAULT_COVER_ENDS) -> None:
        if not 0.0 < thickness < 0.5:
            raise InputError("thickness", f"L/R must be in (0, 0.5), got {thickness}")
        self.mesh = mesh
        self.thickness = float(thickness)
        self._kw: dict[str, Any] = {
            "thickness": thickness, "material": material, "speed_ratio": speed_ratio,
            "ca": ca, "re": re, "n_r": n_r, "radial_ratio": radial_ratio,
            "cover_ends": cover_ends}
        self.liquid = FilmSplitProblem(mesh, speed_ratio, ca, re, impose_roll_b=False)
        liquid = self.liquid
        self.speed_ratio, self.ca, self.re = liquid.speed_ratio, liquid.ca, liquid.re
        self.bottom0 = liquid.bottom0
        sector = cover_mesh(thickness, n_r=n_r, x_stations=self.bottom0[:, 0],
                            radial_ratio=radial_ratio)
        self.cover = RollingCoverProblem(sector, as_law(material), ends=cover_ends)
        cover = self.cover
        n_b = self.bottom0.shape[0]
        self.n_b = n_b
        self.flux = EdgeFluxConstraint(n_b)
        self.n_liquid, self.n_cover, self.n_edges = liquid.n_dofs, cover.n, self.flux.n_edges
        self.n = self.n_liquid + self.n_cover + self.n_edges
        self.b_dofs = liquid.velocity_dofs[mesh.wall_b].reshape(-1)
        self.surface_dofs = cover.surface_u_dofs.reshape(-1)
        self.surface_rows = cover.dofmap.element_rows(self.surface_dofs)
        keep = self.surface_rows >= 0
        m2 = 2 * n_b
        self._P = sp.csr_matrix((np.ones(m2), (np.arange(m2), self.surface_dofs)),
                                shape=(m2, self.n_cover))
        self._P_load = sp.csr_matrix(
            (np.ones(int(keep.sum())), (np.flatnonzero(keep), self.surface_rows[keep])),
            shape=(m2, self.n_cover))
        self._E_B = sp.csr_matrix((np.ones(m2), (np.arange(m2), self.b_dofs)),
                                  shape=(m2, self.n_liquid))
        mask = np.ones(self.n_liquid)
        mask[self.b_dofs] = 0.0
        self._off_B = sp.diags(mask)
        mass, tangent = interface_matrices(sector.stations)
        self._mass_xy = sp.kron(mass, sp.eye(2), format="csr")
        self._tangent_xy = sp.kron(tangent, sp.eye(2), format="csr")
        self._solver: LinearSolver | None = None

    # ------------------------------------------------------------------ state
    def split(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        y = np.asarray(y, dtype=float)
        a, b = self.n_liquid, self.n_liquid + self.n_cover
        return y[:a], y[a:b], y[b:]

    def bottom(self, x_cover: np.ndarray) -> np.ndarray:
        """Roll B's wall nodes ``(n_b, 2)`` on the deformed cover (liquid frame)."""
        return self.bottom0 + np.asarray(x_cover)[self.surface_dofs].reshape(-1, 2)

    def initial_state(self, y_liquid: np.ndarray) -> np.ndarray:
        """A liquid state (e.g. the rigid film split's on this mesh), the cover unloaded."""
        return np.concatenate([np.asarray(y_liquid, dtype=float), self.cover.initial_guess(),
                               np.zeros(self.n_edges)])

    # ------------------------------------------------------------------ equations
    def residual_and_jacobian(self, y: np.ndarray, es: float
                              ) -> tuple[np.ndarray, sp.csr_matrix]:
        """Residual and exact Jacobian (CSR) at the elasticity number ``es``."""
        u, z, mu = self.split(y)
        b = self.bottom(z)
        # the liquid's and the cover's arrays at once where a solve has two threads
        (r_l, j_l, j_b), (r_c, j_c) = threads.on_two_threads(
            lambda: self.liquid.residual_and_jacobians(u, b),
            lambda: self.cover.residual_and_jacobian(z))
        r = self._coupled_residual(u, b, mu, r_l, r_c, es)
        v_B = u[self.b_dofs].reshape(-1, 2)
        # Jacobian: the liquid's columns, the cover's through its surface displacement
        j_lc = (j_b @ self._P).tocsr()
        E, P = self._E_B, self._P
        vals = self.flux.values(v_B, b, mu)
        pat = self.flux.pattern()
        # the constraint rows (roll B's velocity rows) and the flux rows, in local indices
        m2 = 2 * self.n_b
        v_x = sp.csr_matrix((vals["v_x"], pat["v_x"]), shape=(m2, m2))
        v_mu = sp.csr_matrix((vals["v_mu"], pat["v_mu"]), shape=(m2, self.n_edges))
        f_v = sp.csr_matrix((vals["flux_v"], pat["flux_v"]), shape=(self.n_edges, m2))
        f_x = sp.csr_matrix((vals["flux_x"], pat["flux_x"]), shape=(self.n_edges, m2))
        rows_B = [E.T @ (self._mass_xy @ E), E.T @ ((v_x - self._tangent_xy) @ P), E.T @ v_mu]
        blocks = [[self._off_B @ j_l + rows_B[0], self._off_B @ j_lc + rows_B[1], rows_B[2]],
                  [es * (self._P_load.T @ (E @ j_l)), j_c + es * (self._P_load.T @ (E @ j_lc)),
                   None],
                  [f_v @ E, f_x @ P, sp.csr_matrix((self.n_edges, self.n_edges))]]
        jac = sp.bmat(blocks, format="csr")
        assert jac.shape == (self.n, self.n)
        return r, jac

    def _coupled_residual(self, u: np.ndarray, b: np.ndarray, mu: np.ndarray,
                          r_l: np.ndarray, r_c: np.ndarray, es: float) -> np.ndarray:
        """The whole residual from the liquid's ``r_l`` and the cover's ``r_c`` (both
        changed): the cover loaded by ``es`` times roll B's rows, which become the weak
        no-slip rows, and the edges' flux rows."""
        keep = self.surface_rows >= 0
        r_B = r_l[self.b_dofs]
        np.add.at(r_c, self.surface_rows[keep], es * r_B[keep])
        r_l[self.b_dofs] = (self._mass_xy @ u[self.b_dofs] - self._tangent_xy @ b.reshape(-1)
                            + self.flux.velocity_rows(b, mu).reshape(-1))
        r_f = self.flux.fluxes(u[self.b_dofs].reshape(-1, 2), b)
        return np.concatenate([r_l, r_c, r_f])

    def residual(self, y: np.ndarray, es: float) -> np.ndarray:
        """The residual alone (no Jacobian kernels: a chord step's, a line search's)."""
        u, z, mu = self.split(y)
        b = self.bottom(z)
        r_l, r_c = threads.on_two_threads(lambda: self.liquid.residual(u, b),
                                          lambda: self.cover.residual(z))
        return self._coupled_residual(u, b, mu, np.array(r_l), np.array(r_c), es)

    def scaled(self, es: float) -> tuple[Any, Any]:
        """``residual_and_jacobian`` and ``residual`` at ``es`` with the cover's rows
        divided by ``es`` (liquid units, like the other rows): the same Newton steps, a
        line search that weighs the liquid's rows against the cover's (in the cover's
        unit, ``Es`` times smaller, they would hide them)."""
        w = np.ones(self.n)
        if es > 0.0:
            w[self.n_liquid:self.n_liquid + self.n_cover] = 1.0 / es
        scale = sp.diags(w)

        def both(y: np.ndarray) -> tuple[np.ndarray, sp.csr_matrix]:
            r, jac = self.residual_and_jacobian(y, es)
            return w * r, (scale @ jac).tocsr()
        return both, (lambda y: w * self.residual(y, es))

    def on(self, mesh: FilmSplitMesh, **changes: Any) -> DeformableFilmSplitProblem:
        """The same nip (cover, groups; ``changes`` to the constructor's keywords, e.g.
        ``ca``) on another liquid mesh."""
        return DeformableFilmSplitProblem(mesh, **{**self._kw, **changes})

    def same_nip(self, **kw: Any) -> bool:
        """Whether this problem's cover and groups other than H0 and Ca are ``kw``'s."""
        mine = {k: v for k, v in self._kw.items() if k != "ca"}
        return all(mine.get(k) == v for k, v in kw.items() if k != "ca")

    def holding(self, es: float, y_fixed: np.ndarray, hold: np.ndarray) -> tuple[Any, Any]:
        """:meth:`scaled` with the unknowns ``hold`` kept at their values in ``y_fixed``
        (rows ``y - y_fixed``): e.g. the flow in a given domain on a given cover."""
        both, resid = self.scaled(es)
        return holding(both, hold, np.asarray(y_fixed)[hold], residual=resid)

    def meniscus(self, y: np.ndarray) -> Meniscus:
        """The meniscus of a state: its free surface, tip and films (a new mesh's guess)."""
        u, z, _ = self.split(y)
        surf = self.liquid.nodes(u, self.bottom(z))[self.mesh.surface_nodes]
        h = self.liquid.heights(u)
        return Meniscus(float(surf[:, 0].min()), float(h[0]), float(h[-1]), surf, self.ca)

    def admissible(self, y: np.ndarray) -> bool:
        """Open films and valid liquid elements on the deformed cover, no inverted cover
        element."""
        u, z, _ = self.split(y)
        if not (np.all(np.isfinite(u)) and np.all(np.isfinite(z))):
            return False
        return self.liquid.admissible(u, self.bottom(z)) and self.cover.admissible(z)

    def linear_solver(self) -> LinearSolver:
        """SuperLU on the unknowns in reverse Cuthill-McKee order of the coupled pattern."""
        if self._solver is None:
            from scipy.sparse.csgraph import reverse_cuthill_mckee

            y0 = self.initial_state(self.liquid.initial_state(
                np.ones(self.mesh.n_spines) * 1e-3))
            pat = self.residual_and_jacobian(y0, 1.0)[1]
            pat = sp.csr_matrix((np.ones(pat.nnz), pat.indices, pat.indptr), shape=pat.shape)
            perm = reverse_cuthill_mckee(sp.csr_matrix(pat + pat.T), symmetric_mode=True)
            # SuperLU's partial pivoting, as for the rigid film split (fem/_film_split.py)
            self._solver = LinearSolver("superlu", permutation=np.asarray(perm))
        return self._solver

    # ------------------------------------------------------------------ outputs
    def nodes(self, y: np.ndarray) -> np.ndarray:
        u, z, _ = self.split(y)
        return self.liquid.nodes(u, self.bottom(z))


@dataclass(frozen=True)
class DeformableFilmSplitResult(FilmSplitOutputs):
    """A solved film-splitting nip on a deformable cover (:class:`~rollnip.fem.
    _film_split.FilmSplitOutputs`; the films' flux thicknesses from their outflow
    lines' fluxes). ``gap``: roll A to the deformed cover at ``x_wall``; ``deflection``
    the cover's inward surface displacement at its stations ``x_cover``."""

    es: float = 0.0
    #: the thinnest gap between roll A and the deformed cover, and where (between the
    #: nodes)
    h_min: float = math.nan
    x_h_min: float = math.nan
    max_deflection: float = 0.0
    #: the cover's displacement at film B's outflow line (the rigid rotation there
    #: assumes it recovered)
    outflow_displacement: float = 0.0
    gap: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    x_cover: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    deflection: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    state: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    problem: DeformableFilmSplitProblem | None = field(default=None, repr=False)
    newton: NewtonResult | None = field(default=None, repr=False)
    timings: dict[str, float] = field(default_factory=dict)
    #: the relative move of the films and the tip at the last rebuild of the mesh
    remesh_change: float = np.inf
    #: how often the mesh was rebuilt around the meniscus
    aimed: int = 0

    @property
    def meniscus(self) -> Meniscus:
        assert self.problem is not None
        return self.problem.meniscus(self.state)

    def write_vtu(self, prefix: str) -> tuple[str, str]:
        """``prefix_liquid.vtu`` (the liquid on its mesh with the free surface, over the
        deformed cover) and ``prefix_cover.vtu`` (the cover's fields, as the submerged
        nip's: :meth:`rollnip.ehl.NipResult.write_vtu`)."""
        from ._solve import write_cover_vtu

        prob = self.problem
        if prob is None:
            raise InputError("vtu", "this result carries no solution fields")
        u, z, _ = prob.split(self.state)
        f_l, f_c = f"{prefix}_liquid.vtu", f"{prefix}_cover.vtu"
        prob.liquid.write_vtu(f_l, u, prob.bottom(z))
        write_cover_vtu(f_c, prob.cover, z, (0.0, -1.0 - self.h0), prob.cover.law)
        return f_l, f_c


def _result(prob: DeformableFilmSplitProblem, y: np.ndarray, es: float, res: NewtonResult,
            timings: dict[str, float]) -> DeformableFilmSplitResult:
    from ..numerics.profiles import film_minimum

    liquid, m = prob.liquid, prob.mesh
    u, z, _ = prob.split(y)
    b = prob.bottom(z)
    x = liquid.nodes(u, b)
    v = u[liquid.velocity_dofs]
    h = liquid.heights(u)
    inlet = m.inlet_nodes
    flux = line_flux(x[inlet], v[inlet])
    # the outflow lines, base to surface (flux towards +x)
    line_a = np.concatenate([[m.wall_a[-1]], m.outflow_a])
    line_b = np.concatenate([[m.wall_b[-1]], m.outflow_b])
    path = m.roll_a_path
    x_w, p_w = x[path][:, 0], liquid.nodal_pressure(u, b)[path]
    gap = x[path][:, 1] - np.interp(x_w, b[:, 0], b[:, 1])  # roll A to the deformed cover
    x_hk, h_mn = film_minimum(x_w, gap)
    u_s = b - prob.bottom0
    radial = prob.bottom0 - np.array([0.0, -1.0 - m.h0])  # |radial| = 1
    deflection = -np.einsum("ij,ij->i", u_s, radial)  # inward
    return DeformableFilmSplitResult(
        h0=m.h0, es=float(es), ca=prob.ca, speed_ratio=prob.speed_ratio, re=prob.re,
        flux=flux, q_star=0.5 * flux,
        film_a=-line_flux(x[line_a], v[line_a]) / prob.speed_ratio,
        film_b=line_flux(x[line_b], v[line_b]), thickness_a=float(h[0]),
        thickness_b=float(h[-1]), **wall_and_meniscus(x_w, p_w, x[m.surface_nodes]),
        converged=res.converged, newton_iterations=res.iterations, x_wall=x_w, p_wall=p_w,
        surface=x[m.surface_nodes], h_min=h_mn, x_h_min=x_hk,
        max_deflection=float(np.max(np.abs(deflection))),
        outflow_displacement=float(np.linalg.norm(u_s[-1])),
        gap=gap, x_cover=prob.bottom0[:, 0],
        deflection=deflection, state=y, problem=prob, newton=res, timings=timings)


def _newton(prob: DeformableFilmSplitProblem, es: float, y: np.ndarray, opts: NewtonOptions,
            equations: tuple[Any, Any] | None = None) -> NewtonResult:
    both, resid = prob.scaled(es) if equations is None else equations
    return newton(resid, lambda v: both(v)[1], y, opts, linear_solver=prob.linear_solver(),
                  norm=vector_norm, residual_and_jacobian=both, admissible=prob.admissible)


def cover_state_on(old: RollingCoverProblem, z: np.ndarray, new: RollingCoverProblem
                   ) -> np.ndarray:
    """A cover state of ``old`` carried to ``new`` (the same radial levels and law, other
    stations along the surface): every radial level's displacements, every element row's
    pressures and histories interpolated in the surface coordinate (linear; held beyond
    the old sector), the prescribed values set. A start for Newton, not a projection."""
    a, b = old.mesh, new.mesh
    if (a.n_r, old.n_modes) != (b.n_r, new.n_modes):
        raise InputError("mesh", "the covers differ in radial elements or modes")
    z = np.asarray(z, dtype=float)

    def carry(values: np.ndarray, s_old: np.ndarray, s_new: np.ndarray) -> np.ndarray:
        flat = values.reshape(values.shape[0], -1)
        out = np.column_stack([np.interp(s_new, s_old, flat[:, k])
                               for k in range(flat.shape[1])])
        return out.reshape((s_new.size,) + values.shape[1:])

    rows = 2 * a.n_r + 1
    u = carry(z[:old.n_u].reshape(-1, rows, 2), a.stations, b.stations)
    pi = carry(z[old.n_u:old.n_u + old.n_p].reshape(a.n_t, a.n_r, 3), a.stations[1::2],
               b.stations[1::2])
    out = new.initial_guess()
    out[:new.n_u] = u.reshape(-1)
    out[new.n_u:new.n_u + new.n_p] = pi.reshape(-1)
    if old.n_h:
        hist = z[old.n_u + old.n_p:].reshape(a.n_t, a.n_r, -1)
        out[new.n_u + new.n_p:] = carry(hist, a.stations[1::2], b.stations[1::2]).reshape(-1)
    out[new.dofmap.prescribed] = new.prescribed_values
    return out


#: the (cut, focus) of the spine meshes tried around a deformed cover's meniscus, in gaps
#: (:func:`~rollnip.fem._film_split.film_split_mesh`): the rigid rolls' first; the others
#: if its worst element is thinner than MIN_QUALITY
SPINE_LAYOUTS = ((1.5, 6.0), (1.0, 10.0), (0.5, 20.0), (0.5, 40.0))
MIN_QUALITY = 0.25
#: a mesh whose worst element falls below this is rebuilt during the continuation
REBUILD_QUALITY = 0.1


def _quality(x: np.ndarray, elements: np.ndarray) -> float:
    """The worst element's least Jacobian determinant over its mean (1: affine)."""
    from ..fem._mesh import element_determinants

    d = element_determinants(x[elements])
    return float(np.min(d.min(axis=1) / d.mean(axis=1)))


def _remeshed(prob: DeformableFilmSplitProblem, y: np.ndarray, es: float,
              opts: NewtonOptions, h0: float | None = None, ca: float | None = None
              ) -> tuple[DeformableFilmSplitProblem, NewtonResult] | None:
    """The nip on a mesh built around the state's meniscus (:func:`film_split_mesh`:
    the cut, the stations, the spines; the layout of :data:`SPINE_LAYOUTS` whose worst
    element is best), the cover's state carried to its stations (:func:`cover_state_on`),
    solved from the flow in that domain on that cover; None if no mesh can be built or
    Newton fails there. ``h0``, ``ca``: another gap or capillary number (a neighbour's
    start)."""
    m = prob.mesh
    _, z, _ = prob.split(y)
    guess = prob.meniscus(y)
    h0 = m.h0 if h0 is None else float(h0)
    if (h0 != m.h0 and h0 > 0.0 and m.h0 > 0.0
            and float(np.abs(prob.bottom(z) - prob.bottom0).max()) < m.h0):
        # the nip's similarity: lengths along x as sqrt(H0), across as H0 (a cover
        # deflected by more than the gap keeps its meniscus: measured, x_m 0.1202 ->
        # 0.1196 from H0/R = 1e-3 to 5e-4 at Es = 1e-4)
        sx, sy = np.sqrt(h0 / m.h0), h0 / m.h0
        assert guess.surface is not None
        guess = Meniscus(guess.x_tip * sx, guess.t_a * sy, guess.t_b * sy,
                         guess.surface * np.array([sx, sy]), guess.ca)
    changes = {} if ca is None else {"ca": float(ca)}
    extent, counts = m.extent, m.counts
    best: tuple[float, Any] | None = None
    for cut, focus in SPINE_LAYOUTS:
        try:
            fm, _ = film_split_mesh(h0, guess, cut=cut, focus=focus, extent=extent,
                                    mesh=counts)
            new = prob.on(fm, **changes)
            z_new = cover_state_on(prob.cover, z, new.cover)
            bases = new.liquid.spine_bases(new.bottom(z_new))
            _, h = film_split_mesh(h0, guess, spine_bases=bases, cut=cut, focus=focus,
                                   extent=extent, mesh=counts)
        except InputError:
            continue
        y0 = np.concatenate([new.liquid.initial_state(h), z_new, np.zeros(new.n_edges)])
        quality = _quality(new.nodes(y0), fm.elements)
        if best is None or quality > best[0]:
            best = (quality, (new, y0))
        if quality >= MIN_QUALITY:
            break
    if best is None or best[0] <= 0.0:
        return None
    new, y0 = best[1]
    hold = np.concatenate([new.liquid.height_dofs, new.n_liquid + np.arange(new.n_cover)])
    start = _newton(new, es, y0, opts, new.holding(es, y0, hold))
    if not start.converged:
        return None
    res = _newton(new, es, start.x, opts)
    return (new, res) if res.converged else None


def _stepped(prob: DeformableFilmSplitProblem, y: np.ndarray, es: float, opts: NewtonOptions,
             h0_from: float, ca_from: float, h0: float, ca: float, depth: int = 4
             ) -> tuple[DeformableFilmSplitProblem, NewtonResult] | None:
    """:func:`_remeshed` at ``(h0, ca)`` from a solution at ``(h0_from, ca_from)``, through
    halfway points (H0 linearly, Ca geometrically) where the whole step fails, at most
    ``depth`` halvings deep; None if that fails. Where a halving is left, the whole step
    gives up once Newton stalls (:data:`STEP_STALL`): the two halves cost less than
    grinding on."""
    got = _remeshed(prob, y, es, dataclasses.replace(opts, stall=STEP_STALL) if depth else opts,
                    h0=h0, ca=ca)
    if got is not None or depth == 0:
        return got
    h_mid, c_mid = 0.5 * (h0_from + h0), math.sqrt(ca_from * ca)
    half = _stepped(prob, y, es, opts, h0_from, ca_from, h_mid, c_mid, depth - 1)
    if half is None:
        return None
    return _stepped(half[0], half[1].x, es, opts, h_mid, c_mid, h0, ca, depth - 1)


def _marched(prob: DeformableFilmSplitProblem, y: np.ndarray, es: float, opts: NewtonOptions,
             h0_from: float, h0: float, ca: float
             ) -> tuple[tuple[DeformableFilmSplitProblem, NewtonResult] | None, float]:
    """The nip at ``es`` carried from ``h0_from`` to ``h0`` in steps of at most
    :data:`GAP_STEP` (each through :func:`_stepped`); ``(None, the last gap reached)`` if a
    step fails."""
    n = max(1, math.ceil(abs(h0 - h0_from) / GAP_STEP - 1e-9))
    got: tuple[DeformableFilmSplitProblem, NewtonResult] | None = None
    here = h0_from
    for target in np.linspace(h0_from, h0, n + 1)[1:]:
        got = _stepped(prob, y, es, opts, here, ca, float(target), ca, depth=3)
        if got is None:
            return None, here
        prob, y, here = got[0], got[1].x, float(target)
    return got, here


def _newton_result(result: DeformableFilmSplitResult) -> NewtonResult:
    assert result.newton is not None
    return result.newton


def _tip_gap(h0: float, x_tip: float) -> float:
    return 2.0 * (h0 + x_tip * x_tip / (1.0 + np.sqrt(1.0 - x_tip * x_tip)))


#: a step in H0 or Ca that can still be halved gives up after this many damped Newton
#: steps in a row that did not halve the residual (NewtonOptions.stall): measured on the
#: elastic cover's meniscus curve of ``rollnip figures`` (default mesh), the two steps
#: that fail took 23 and 8 iterations of steps damped to 0.0005-0.12 before
STEP_STALL = 3
#: the spines are aimed anew when the meniscus tip has moved this many gaps from the
#: tip they were aimed at
REAIM = 0.3
#: a result is returned only if the last mesh rebuild moved the films and the tip by less
#: than this (relative; rebuilt towards REMESH_TOL): measured, settled solutions end at
#: 5e-7-9e-6, while 9.4e-4 (a 15:1 film split at S = 1, the air finger collapsed onto the
#: cover: Es = 1e-5, H0/R = -1e-3, coarse mesh), 6.5e-2 and rebuilds that fail mark a
#: meniscus the spine mesh does not follow
SETTLED = 1e-4
#: Newton iterations a step of the continuation in Es may take before it is cut back
#: (measured on the base case's cover at H0/R = 1e-3: converging steps took at most 9,
#: failing ones ground on to 30-40 iterations, 4 s each on the coarse mesh)
STEP_ITERATIONS = 12
#: below this H0/R the nip on a cover is solved at this gap first and the gap then closed
#: in steps of at most GAP_STEP (the rigid rolls' meniscus, the start at a gap, is
#: measured to solve down to H0/R = 3e-4; an interference has none)
GAP_START, GAP_STEP = 1e-3, 5e-4
#: the cover's elements across on the named meshes (the submerged nip's presets')
COVER_ELEMENTS = {"coarse": 2, "default": 3, "fine": 4}


def _thin(mesh: Any) -> str:
    """Why a film split on a cover stops at a small gap or an interference, and what may
    help (measured: the default mesh reaches further than the coarse one; the fine mesh
    was not mapped)."""
    why = "the spine mesh around the meniscus fails where the films are thin against the gap"
    return (f"{why}; the default --mesh reaches further" if mesh == "coarse"
            else f"{why} (docs/ehl.md, 'Reach')")


def solve_film_split_nip(h0: float, ca: float, es: float, *, thickness: float = 0.05,
                         material: CoverLaw | PronySeries | None = None,
                         speed_ratio: float = 1.0, re: float = 0.0, extent: float = 0.25,
                         mesh: str | tuple[int, int, int, int] = "default",
                         n_r: int | None = None,
                         cover_ends: str = DEFAULT_COVER_ENDS,
                         options: NewtonOptions | None = None, remesh: int = 6,
                         on_step: Any = None,
                         start: DeformableFilmSplitResult | None = None
                         ) -> DeformableFilmSplitResult:
    """The film-splitting nip on a rolling cover at H0/R ``h0``, ``ca``, ``es``.

    The rigid film split at the same gap and Ca (:func:`~rollnip.fem._film_split.
    solve_film_split_fem`, its mesh rebuilt to a fixed point) gives the mesh and the
    start; the cover then softens by continuation in Es (steps of at most a factor 4 from
    ``es / 256``, cut back on failure, a secant predictor). Whenever the meniscus tip has
    moved :data:`REAIM` gaps, and at the end up to ``remesh`` times until the films and
    the tip move by less than :data:`~rollnip.fem._film_split.REMESH_TOL`, the spines are
    aimed anew at the computed meniscus (the cut and the stations kept).
    ``material`` defaults to an elastic Christensen cover (``PronySeries.from_ratio(0,
    inf)``). ``on_step(es, state)`` is called at every converged step. ``start``: a
    solution of the same nip at another H0, Ca or Es (a trace's previous point), from
    which the mesh is built around its meniscus, its cover carried over and Es continued
    (from the rigid rolls if that fails; a step in H0 or Ca that fails is halved, at most
    4 times). Below H0/R = :data:`GAP_START`, and at an interference (``h0 <= 0``), the
    nip is solved at that gap first and the gap then closed in steps of at most
    :data:`GAP_STEP`. Raises :class:`ConvergenceError` naming the Es or the H0 reached.
    """
    if not (np.isfinite(es) and es >= 0.0):
        raise InputError("es", f"the elasticity number must be >= 0 and finite, got {es}")
    if h0 <= 0.0 and es == 0.0:
        raise InputError("h0", f"a cover with Es = 0 is rigid: it cannot take H0/R = {h0:g} "
                               "<= 0")
    if material is None:
        material = PronySeries.from_ratio(0.0, np.inf)
    if n_r is None:
        n_r = COVER_ELEMENTS.get(mesh, 3) if isinstance(mesh, str) else 3
    opts = options or FILM_SPLIT_NEWTON
    t0 = time.perf_counter()
    kw: dict[str, Any] = {"thickness": thickness, "material": material,
                          "speed_ratio": speed_ratio,
          "re": re, "n_r": n_r, "radial_ratio": 1.0, "cover_ends": cover_ends}
    warm = None
    if (start is not None and start.problem is not None and start.problem.same_nip(**kw)
            and start.problem.mesh.counts == _counts(mesh)
            and start.problem.mesh.extent == float(extent)):
        same = start.h0 == h0 and start.ca == ca
        warm = ((start.problem, _newton_result(start)) if same else
                _stepped(start.problem, start.state, start.es, opts, start.h0, start.ca,
                         h0, ca))
        if (warm is None and start.es == es and start.ca == ca
                and h0 < start.h0 <= GAP_START):
            # a lone solve would close the gap through the start's and fail there too
            # (measured: 74 s to fail so at Es = 1e-6, H0/R = -1e-3, default mesh)
            raise ConvergenceError(
                f"h0: the gap could not be closed from the previous point's H0/R = "
                f"{start.h0:g} to {h0:g} (Es = {es:g}, Ca = {ca:g}, L/R = {thickness:g}): "
                f"{_thin(mesh)}")
    es_warm = None if warm is None else float(start.es)  # type: ignore[union-attr]
    if warm is None and h0 < GAP_START and es > 0.0:
        # a small gap or an interference: the nip at GAP_START, then the gap closed
        first = solve_film_split_nip(GAP_START, ca, es, thickness=thickness,
                                     material=material, speed_ratio=speed_ratio, re=re,
                                     extent=extent, mesh=mesh, n_r=n_r,
                                     cover_ends=cover_ends, options=options, remesh=remesh)
        assert first.problem is not None and first.state is not None
        warm, reached = _marched(first.problem, first.state, es, opts, GAP_START, h0, ca)
        if warm is None:
            raise ConvergenceError(
                f"h0: closing the gap from H0/R = {GAP_START:g} to {h0:g}, the steps failed "
                f"beyond {reached:.4g} (an intermediate state, not a settled result; Es = "
                f"{es:g}, Ca = {ca:g}, L/R = {thickness:g}): {_thin(mesh)}")
        es_warm = es
    if warm is not None:
        prob, res = warm
        assert es_warm is not None
        y, es_now = res.x, es_warm
        t1 = time.perf_counter()
    else:
        rigid = solve_film_split_fem(h0, ca, speed_ratio=speed_ratio, re=re, extent=extent,
                                     mesh=mesh)
        assert rigid.problem is not None and rigid.state is not None
        prob = DeformableFilmSplitProblem(rigid.problem.mesh, ca=ca, **kw)
        t1 = time.perf_counter()
        y, es_now, res = prob.initial_state(rigid.state), 0.0, None
    tip_aimed = prob.meniscus(y).x_tip
    step_opts = dataclasses.replace(opts, max_iterations=min(opts.max_iterations,
                                                             STEP_ITERATIONS))
    y_prev: np.ndarray | None = None
    es_prev: float | None = None
    ratio, n_aimed, rebuilt = 4.0, 0, False
    while es_now != es or res is None:
        if es == 0.0 or es_now == 0.0:
            es_next = es if es == 0.0 else es / 256.0
        elif es > es_now:
            es_next = min(es, es_now * ratio)
        else:
            es_next = max(es, es_now / ratio)
        guess = y
        if y_prev is not None and es_prev is not None and es_now != es_prev:
            guess = y + (es_next - es_now) / (es_now - es_prev) * (y - y_prev)
            if not prob.admissible(guess):
                guess = y
        got = _newton(prob, es_next, guess, step_opts)
        if not got.converged and not rebuilt:
            # the mesh built around the last meniscus first, then shorter steps
            again = _remeshed(prob, y, es_now, opts)
            rebuilt = True
            if again is not None:
                prob, res = again
                y, y_prev, tip_aimed, n_aimed = res.x, None, prob.meniscus(res.x).x_tip, n_aimed + 1
            continue
        if not got.converged:
            ratio = np.sqrt(ratio)
            if ratio < 1.1:  # 4, 2, 1.41, 1.19, 1.09: steps of 9% failed too
                raise ConvergenceError(
                    f"es: the film split on the cover was followed to Es = {es_now:.4g} only, "
                    f"not to {es:g} (H0/R = {h0:g}, Ca = {ca:g}, L/R = {thickness:g})")
            continue
        y_prev, es_prev, y, es_now, res = y, es_now, got.x, es_next, got
        ratio, rebuilt = min(4.0, ratio * 1.5), False
        if on_step is not None:
            on_step(es_now, y)
        tip = prob.meniscus(y).x_tip
        if (abs(tip - tip_aimed) > REAIM * _tip_gap(h0, tip_aimed)
                or _quality(prob.nodes(y), prob.mesh.elements) < REBUILD_QUALITY):
            again = _remeshed(prob, y, es_now, opts)
            if again is not None:
                prob, res = again
                y, y_prev, tip_aimed, n_aimed = res.x, None, tip, n_aimed + 1
    change = np.inf
    for _ in range(int(remesh)):
        before = prob.meniscus(y)
        again = _remeshed(prob, y, es_now, opts)
        if again is None:
            break
        prob, res = again
        y, n_aimed = res.x, n_aimed + 1
        after = prob.meniscus(y)
        change = max(abs(after.t_a / before.t_a - 1.0), abs(after.t_b / before.t_b - 1.0),
                     abs(after.x_tip / before.x_tip - 1.0))
        if change < REMESH_TOL:
            break
    if int(remesh) > 0 and not change < SETTLED:
        raise ConvergenceError(
            f"h0: the mesh rebuilt around the meniscus did not settle at H0/R = {h0:g}, Es = "
            f"{es:g} (the films or the tip "
            + ("could not be solved on a mesh rebuilt around them" if change == np.inf else
               f"still moved by {change:.1e} at the last rebuild")
            + f"; Ca = {ca:g}, L/R = {thickness:g}): {_thin(mesh)}")
    t2 = time.perf_counter()
    assert res is not None
    out = _result(prob, y, es_now, res, {"rigid": t1 - t0, "cover": t2 - t1,
                                         "total": t2 - t0})
    return dataclasses.replace(out, remesh_change=float(change), aimed=n_aimed)
