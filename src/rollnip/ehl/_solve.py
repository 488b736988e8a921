"""Drivers of the coupled nip: :func:`solve_nip`, :func:`trace_nip` and the frozen results.

Outputs in the lubrication models' units: q* = Q / (2 V R), load = int p dx
along roll A (mu V, signed), pressure in mu V / R, lengths in R. The cover
is ``"elastic"`` (Christensen at De -> inf: ``sigma = -pi I + beta0 B +
beta1 Fh Eh Fh^T``, so ``ratio`` still matters; ratio 0 is neo-Hookean),
``"viscoelastic"`` (one mode ``De``, or a :class:`PronySeries` via
``modes``) or ``"rigid"`` (the same coupled system with Es = 0). Any other
cover law (:class:`rollnip.cover.CoverLaw`: ``NeoHookean``, ``MooneyRivlin``,
``Christensen`` or your own) goes in through ``law=``; it is taken in its own
stress scale (:func:`make_law`), so ``Es = mu V / (G_scale R)``.

Reaching an interference: Newton from the liquid at rest and the unloaded
cover converges at positive gaps; otherwise :func:`trace_nip` continues in
H0 (the shared pseudo-arclength core, landing on each requested gap) from a
large positive gap. Failures (an inverted element, Newton divergence) cut
the step back; if that does not help, :class:`ConvergenceError` names the
last converged gap and carries every point already computed (``.trace``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from .._errors import ConvergenceError, InputError
from .._summary import core_summary
from ..cover import Christensen, CoverLaw, PronySeries, as_law
from ..fem import _outputs as outputs
from ..numerics import progress
from ..numerics.continuation import ContinuationOptions, continuation
from ..numerics.linear import vector_norm
from ..numerics.newton import NewtonOptions, NewtonResult, newton
from ..numerics.profiles import film_minimum, wall_pressure_peak
from ._coupled import (
    DEFAULT_COVER_ENDS,
    DEFAULT_EXTENT,
    At,
    CoupledNipProblem,
    NipGroups,
    NipMesh,
    nip_mesh_spec,
)

CoverKind = Literal["rigid", "elastic", "viscoelastic"]

__all__ = ["NipResult", "NipTrace", "make_law", "make_material", "resume_nip", "solve_nip",
           "trace_nip", "trace_parameter", "PARAMETER_GROUPS", "DEFAULT_NEWTON"]

#: Newton tolerances of the coupled solve (absolute floor set by the pressure's round-off)
DEFAULT_NEWTON = NewtonOptions(atol=1e-9, rtol=1e-11, step_tol=1e-12, max_iterations=30)
#: the continuations' correctors: chord steps with the last factorisation while the residual
#: falls 10x a step (rollnip.numerics.newton): the Fig. 5 curve 9.4 -> 4.9 s, 107 -> 37
#: factorisations, q* equal to 1e-11 (docs/ehl.md); single solves keep full Newton
TRACE_NEWTON = dataclasses.replace(DEFAULT_NEWTON, chord=True)


def make_material(cover: CoverKind, ratio: float, de: float | None,
                  modes: PronySeries | None = None) -> PronySeries:
    """Dimensionless :class:`PronySeries` of a cover kind (validated)."""
    if cover not in ("rigid", "elastic", "viscoelastic"):
        raise InputError("cover", f"one of rigid, elastic, viscoelastic; got {cover!r}")
    if modes is not None:
        if cover != "viscoelastic":
            raise InputError("modes", "a Prony table needs cover='viscoelastic'")
        # a table in relative moduli and Deborah numbers; moduli are normalised to sum 1
        return modes.dimensionless() if abs(modes.total - 1.0) > 1e-12 else modes
    if not (np.isfinite(ratio) and 0.0 <= ratio < 1.0):
        raise InputError("ratio", f"beta1/(beta0+beta1) must be in [0, 1), got {ratio}")
    if cover == "viscoelastic":
        if de is None or not (de > 0.0):
            raise InputError("de", f"the viscoelastic cover needs De > 0, got {de}")
        return PronySeries.from_ratio(ratio, float(de))
    return PronySeries.from_ratio(ratio, math.inf)


def make_law(cover: CoverKind, ratio: float = 0.0, de: float | None = None,
             modes: PronySeries | None = None, law: CoverLaw | PronySeries | None = None
             ) -> CoverLaw:
    """The cover's :class:`~rollnip.cover.CoverLaw` in its own stress scale (validated).

    Without ``law``: Christensen's law of :func:`make_material` (``ratio``, ``de``,
    ``modes``: nothing changes). With ``law`` (a ``CoverLaw`` or a ``PronySeries``):
    that law divided by its stress scale (:meth:`CoverLaw.dimensionless`), so the
    constants given are relative (``MooneyRivlin(0.3, 0.1)`` is
    ``MooneyRivlin(0.375, 0.125)``) and ``Es`` is ``mu V / (G_scale R)``; ``de`` and
    ``modes`` must then be None and ``ratio`` 0 (they describe Christensen's law).

    >>> from rollnip.cover import MooneyRivlin
    >>> law = make_law("elastic", law=MooneyRivlin(0.3, 0.1))
    >>> law.name, round(law.c10, 12), round(law.c01, 12)
    ('mooney-rivlin', 0.375, 0.125)
    >>> make_law("viscoelastic", 0.3, 1e-2).series.betas
    (0.3,)
    """
    if law is None:
        return Christensen(make_material(cover, ratio, de, modes))
    if cover not in ("rigid", "elastic", "viscoelastic"):
        raise InputError("cover", f"one of rigid, elastic, viscoelastic; got {cover!r}")
    if de is not None or modes is not None or ratio != 0.0:
        raise InputError("law", "give either a cover law or Christensen's ratio/de/modes, "
                                f"not both (ratio = {ratio}, de = {de}, modes = {modes})")
    out = as_law(law).dimensionless()
    if cover != "rigid" and cover != _law_kind(out):
        raise InputError("cover", f"a {out.name} law with relaxation={out.relaxes} is a "
                                  f"{_law_kind(out)!r} cover, not {cover!r}")
    return out


def _law_kind(law: CoverLaw) -> CoverKind:
    return "viscoelastic" if law.relaxes else "elastic"


def _cover_kind(cover: CoverKind | None, de: float | None, modes: PronySeries | None,
                law: CoverLaw | PronySeries | None) -> CoverKind:
    """``cover`` if given; else the law's kind, else viscoelastic with ``de`` or ``modes``."""
    if cover is not None:
        return cover
    if law is not None:
        return _law_kind(as_law(law))
    return "viscoelastic" if (de is not None or modes is not None) else "elastic"


def _json_de(times: tuple[float, ...]) -> float | list[float | None] | None:
    """Deborah number(s) for JSON: None for a mode that never relaxes (elastic)."""
    vals: list[float | None] = [None if math.isinf(t) else float(t) for t in times]
    return vals[0] if len(vals) == 1 else vals


@dataclass(frozen=True)
class NipResult:
    """A solved coupled nip. Profiles follow the shared x-stations (roll A's nodes).

    Units: lengths in R, pressure and traction in mu V / R, ``q_star`` = Q / (2 V R),
    ``load`` = int p dx along roll A in mu V; cover fields in the law's stress scale.
    ``material`` is the cover's :class:`PronySeries` for Christensen's law (None for
    another law); ``law`` the :class:`~rollnip.cover.CoverLaw` solved with.
    """

    h0: float
    cover: str
    es: float
    material: PronySeries | None
    thickness: float
    extent: float
    re: float
    speed_ratio: float
    mesh: tuple[int, int, int]
    q_star: float  # flux through the section at the nip line x = 0, / 2
    q_star_sections: np.ndarray
    load: float
    force_a: np.ndarray
    p_max: float
    x_p_max: float
    h_min: float
    x_h_min: float
    nip_width: float
    surface_flux: float
    max_strain: float
    converged: bool
    newton_iterations: int
    newton: NewtonResult = field(repr=False)
    x: np.ndarray = field(repr=False)
    pressure: np.ndarray = field(repr=False)  # on roll A at its nodes
    film: np.ndarray = field(repr=False)  # spine length at every station
    surface: np.ndarray = field(repr=False)  # deformed cover surface (liquid frame)
    surface_normal_displacement: np.ndarray = field(repr=False)  # outward, cover
    traction: np.ndarray = field(repr=False)  # multiplier: traction on the cover
    n_unknowns: int = 0
    timings: dict[str, float] = field(default_factory=dict, repr=False)
    state: np.ndarray | None = field(default=None, repr=False)
    problem: CoupledNipProblem | None = field(default=None, repr=False)
    law: CoverLaw | None = field(default=None, repr=False)
    #: the cover sector's end faces: "clamped" or "free"
    cover_ends: str = DEFAULT_COVER_ENDS
    #: the cover elements' thickness ratio from the surface inwards (:class:`NipMesh`)
    radial_ratio: float = 1.0

    @property
    def film_min(self) -> float:
        return self.h_min

    def summary(self) -> dict[str, Any]:
        """Scalars with the lubrication models' JSON keys plus the 2D extras (strict JSON).

        ``ratio`` and ``de`` describe Christensen's law (None for another law); ``law``
        is the law's description (``{"name": ..., constants}``, constants in the law's
        stress scale).
        """
        m = self.material
        return {
            **core_summary(self, "fem", self.cover, self.h0),
            "nip_width": self.nip_width, "es": self.es,
            "ratio": None if m is None else m.ratio,
            "de": None if m is None else _json_de(m.times),
            "law": {"name": "christensen"} if self.law is None else self.law.describe(),
            "thickness": self.thickness, "extent": self.extent, "re": self.re,
            "speed_ratio": self.speed_ratio, "mesh": list(self.mesh),
            "radial_ratio": self.radial_ratio,
            "cover_ends": self.cover_ends, "n_unknowns": self.n_unknowns,
            "q_star_spread": float(np.ptp(self.q_star_sections) / abs(self.q_star)),
            "surface_flux": self.surface_flux, "max_strain": self.max_strain,
        }

    def write_vtu(self, prefix: str) -> tuple[str, str]:
        """``prefix_liquid.vtu`` (deformed gap) and ``prefix_cover.vtu`` (deformed cover).

        Liquid: point data ``velocity``, ``pressure`` (P1-disc at the nodes, averaged),
        cell data ``pressure_centre``; units V, mu V / R. Cover (liquid frame, deformed
        positions): point data ``displacement`` (nodal, Q2); cell data, the
        quadrature-weighted element means of the Gauss-point fields
        (:mod:`rollnip.ehl._fields`), tensors as 9 components (3x3 row-major, plane
        strain): ``cauchy_stress`` (true stress, deformed configuration, zz =
        ``Pzz / J - pi``, ``beta0 / J - pi`` for Christensen's law),
        ``green_lagrange_strain`` ``(F^T F - I) / 2`` (reference configuration),
        ``history_mode_k`` (the history ``H_k`` of relaxation mode k, Cartesian
        components, a strain of the reference configuration; zeros for an elastic
        mode; none for a law without history), ``solid_pressure`` (the
        incompressibility multiplier ``pi``; the law's unloaded pressure when unloaded).
        **Cover stresses are in units of the law's stress scale** (``beta0 + sum
        beta_k`` for Christensen's law; divide by Es for mu V / R: the cover carries
        Es times the liquid traction).
        """
        from ..fem import VTK_QUAD9

        if self.problem is None or self.state is None:
            raise InputError("vtu", "this result carries no solution fields")
        import meshio

        problem, y = self.problem, self.state
        u_liquid, x_cover = problem.split(y)
        f_l, f_c = f"{prefix}_liquid.vtu", f"{prefix}_cover.vtu"
        liquid, gap = problem.liquid, problem.liquid.mesh
        b = problem.bottom(y, self.h0)
        nodes = liquid.nodes_for(b)  # the sliding spines (GapMesh.nodes_for keeps roll A fixed)
        zeros = np.zeros((gap.n_nodes, 1))
        meshio.Mesh(np.hstack([nodes, zeros]), [("quad9", gap.elements[:, VTK_QUAD9])],
                    point_data={"velocity": np.hstack([liquid.velocity(u_liquid), zeros]),
                                "pressure": liquid.nodal_pressure(u_liquid, b)},
                    cell_data={"pressure_centre": [liquid.pressure_coefficients(u_liquid)[:, 0]]},
                    ).write(f_l)
        write_cover_vtu(f_c, problem.cover, x_cover, (0.0, -1.0 - 2.0 * self.h0),
                        self.law or self.material)
        return f_l, f_c


def write_cover_vtu(path: str, cover: Any, x_cover: np.ndarray, offset: tuple[float, float],
                    law: Any) -> None:
    """A rolling cover's state as a VTU (the fields of :meth:`NipResult.write_vtu`), its
    reference sector shifted by ``offset`` into the liquid's frame."""
    import meshio

    from ..fem import VTK_QUAD9
    from ._fields import cell_data, cover_fields

    sector = cover.mesh
    u = cover.displacement(x_cover)
    pts = sector.nodes + u + np.asarray(offset)
    cells = cell_data(cover_fields(cover, x_cover, law))
    meshio.Mesh(np.column_stack([pts, np.zeros(sector.n_nodes)]),
                [("quad9", sector.elements[:, VTK_QUAD9])],
                point_data={"displacement": np.column_stack([u, np.zeros(sector.n_nodes)])},
                cell_data={k: [v] for k, v in cells.items()},
                ).write(path)


@dataclass(frozen=True)
class NipTrace:
    """Results at the requested gaps reached (in order) and how the continuation ended."""

    results: tuple[NipResult, ...]
    completed: bool
    message: str
    last_converged: float
    folds: tuple[float, ...] = ()
    steps: int = 0
    rejected_steps: int = 0

    @property
    def h0(self) -> np.ndarray:
        return np.array([r.h0 for r in self.results])

    @property
    def q_star(self) -> np.ndarray:
        return np.array([r.q_star for r in self.results])


def _nip_width(x: np.ndarray, p: np.ndarray, level: float = 0.1,
               p_max: float | None = None) -> float:
    """Length of the x-range where p >= level * p_max (linear interpolation at the ends).

    ``p_max`` defaults to the largest nodal value (give the interpolated peak to
    measure the level from it).

    >>> _nip_width(np.array([-2.0, -1.0, 0.0, 1.0, 2.0]), np.array([0.0, 0.5, 1.0, 0.5, 0.0]),
    ...            level=0.5)
    2.0
    """
    pm = float(np.max(p)) if p_max is None else float(p_max)
    if not pm > 0:
        return 0.0
    above = np.flatnonzero(p >= level * pm)
    i0, i1 = above[0], above[-1]
    c = level * pm

    def cross(i: int, j: int) -> float:
        if j < 0 or j >= p.size:
            return float(x[i])
        return float(x[j] + (c - p[j]) * (x[i] - x[j]) / (p[i] - p[j]))
    return cross(i1, i1 + 1) - cross(i0, i0 - 1)


def groups_of(result: NipResult) -> NipGroups:
    """The groups a result was solved at (H0/R, Es, the cover's law)."""
    if result.law is not None:
        return NipGroups(result.h0, result.es, result.law)
    if result.material is None:
        raise InputError("start", "the result carries neither a law nor a material")
    return NipGroups(result.h0, result.es, Christensen(result.material))


def _result(problem: CoupledNipProblem, y: np.ndarray, at: At, res: NewtonResult,
            cover: str, timings: dict[str, float]) -> NipResult:
    at = problem._at(at)
    h0 = at.h0
    u_liquid, x_cover = problem.split(y)
    b = problem.bottom(y, at)
    liquid = problem.liquid
    q = 0.5 * outputs.section_fluxes(liquid, u_liquid, b)
    nip_section = int(np.argmin(np.abs(problem.stations[0::2])))  # element end nearest x = 0
    x_w, p_w = outputs.wall_pressure_a(liquid, u_liquid, b)
    film = liquid.gap(b)
    # extremes between the nodes: the pressure through the element ends (its P1
    # vertices), the film per element (rollnip.numerics.profiles)
    x_pk, p_pk = wall_pressure_peak(x_w, p_w)
    x_hk, h_mn = film_minimum(x_w, film)
    cover_result = problem.cover.result(x_cover, res, law=at.law)
    full = outputs.reactions(liquid, u_liquid, b)  # roll A's force and the cover's load
    spec = problem.spec
    material = at.law.series if isinstance(at.law, Christensen) else None
    return NipResult(
        h0=float(h0), cover=cover, es=at.es, material=material,
        thickness=problem.thickness, extent=spec.extent, re=problem.re,
        speed_ratio=problem.speed_ratio, mesh=(spec.n_x, spec.n_y, spec.n_r),
        q_star=float(q[nip_section]), q_star_sections=q,
        load=outputs.load_a(liquid, u_liquid, b),
        force_a=outputs.wall_force(liquid, u_liquid, "a", b, full),
        p_max=p_pk, x_p_max=x_pk, h_min=h_mn, x_h_min=x_hk,
        nip_width=_nip_width(x_w, p_w, p_max=p_pk), surface_flux=problem.surface_flux(y, at),
        max_strain=cover_result.max_strain, converged=res.converged,
        newton_iterations=res.iterations, newton=res, x=x_w, pressure=p_w, film=film,
        surface=b, surface_normal_displacement=cover_result.surface_normal_displacement,
        traction=problem.interface_traction(y, at, full), n_unknowns=problem.n,
        timings=dict(timings), state=y.copy(), problem=problem, law=at.law,
        cover_ends=problem.cover.ends, radial_ratio=spec.radial_ratio)


def _problem(cover: CoverKind, es: float, ratio: float, de: float | None, thickness: float,
             extent: float, re: float, speed_ratio: float,
             mesh: str | tuple[int, int, int] | NipMesh, nip_length: float | None,
             modes: PronySeries | None, law: CoverLaw | PronySeries | None = None,
             cover_ends: str = DEFAULT_COVER_ENDS) -> CoupledNipProblem:
    cover_law = make_law(cover, ratio, de, modes, law)
    if cover == "rigid":
        es = 0.0
    if isinstance(mesh, NipMesh):
        spec = mesh
    else:
        spec = nip_mesh_spec(mesh, extent, 0.05 if nip_length is None else nip_length,
                             thickness=thickness)
    return CoupledNipProblem(spec, thickness, cover_law, es, re=re, speed_ratio=speed_ratio,
                             cover_ends=cover_ends)


def newton_at(problem: CoupledNipProblem, at: At, y0: np.ndarray,
              options: NewtonOptions | None = None) -> NewtonResult:
    """Newton on the coupled system at fixed groups ``at`` (:class:`NipGroups`, or H0/R
    with the problem's Es and law) from ``y0`` (never raises; check ``.converged``), with
    the problem's checked linear solver and admissibility."""
    at = problem._at(at)
    return newton(lambda y: problem.residual(y, at), lambda y: problem.jacobian(y, at), y0,
                  options or DEFAULT_NEWTON, linear_solver=problem.linear_solver(),
                  admissible=lambda y: problem.admissible(y, at), norm=vector_norm,
                  residual_and_jacobian=lambda y: problem.residual_and_jacobian(y, at))


def trace_nip(h0_values: Any, es: float, ratio: float = 0.0, de: float | None = None,
              thickness: float = 0.05, *, cover: CoverKind | None = None,
              extent: float = DEFAULT_EXTENT, re: float = 0.0, speed_ratio: float = 1.0,
              mesh: str | tuple[int, int, int] | NipMesh = "default",
              nip_length: float | None = None, modes: PronySeries | None = None,
              law: CoverLaw | PronySeries | None = None, cover_ends: str = DEFAULT_COVER_ENDS,
              start_h0: float | None = None, guess: NipResult | None = None,
              options: ContinuationOptions | None = None, y_scale: float = 1.0,
              raise_on_failure: bool = True,
              on_result: Callable[[NipResult], None] | None = None) -> NipTrace:
    """Continue the coupled nip in H0 through ``h0_values`` (in the order given).

    Parameters are those of :func:`solve_nip`. Starts from ``guess`` (a converged
    :class:`NipResult` of the same problem) or from Newton at ``start_h0`` (default
    ``max(h0_values[0], 4e-3)``, a nearly rigid positive gap) from the liquid at rest.
    ``cover`` defaults to the law's kind, else ``"viscoelastic"`` when ``de`` or
    ``modes`` is given, else ``"elastic"``. ``y_scale`` multiplies ``||y0||``, the
    state's scale in the arclength (larger: steps measured more in H0). On failure
    raises :class:`ConvergenceError` naming the last converged gap, with the points
    already computed in ``.trace`` (or returns the partial trace if
    ``raise_on_failure=False``). ``on_result`` receives each result as soon as it is
    solved (a study stores it at once). Returns a :class:`NipTrace`.
    """
    t0 = time.perf_counter()
    values = [float(v) for v in np.atleast_1d(np.asarray(h0_values, dtype=float))]
    if not values or not all(np.isfinite(values)):
        raise InputError("h0", f"need finite gaps, got {h0_values}")
    kind = _cover_kind(cover, de, modes, law)
    if guess is not None and guess.problem is not None and guess.state is not None:
        problem, y, lam = guess.problem, guess.state, guess.h0
        base = groups_of(guess)
        found = guess.newton
    else:
        problem = _problem(kind, es, ratio, de, thickness, extent, re, speed_ratio, mesh,
                           nip_length, modes, law, cover_ends)
        lam = float(start_h0 if start_h0 is not None else max(values[0], 4e-3))
        if not lam > 0:
            raise InputError("start_h0", f"the start of a trace must be a positive gap, got {lam}")
        base = problem.groups(lam)
        res0 = newton_at(problem, base, problem.initial_state())
        if not res0.converged:
            raise ConvergenceError(f"coupled Newton failed at the start gap H0/R = {lam:g}: "
                                   f"{res0.message}", None)
        y, found = res0.x, res0
    # max_step 0.5 with the rescaled state: a step changes the state by at most ~half
    # its norm (1.0: the landing Newton started from residual 47, damped, 8 iterations).
    # fold_threshold 0.1: a stiff cover's state moves fast with H0 (the tangent's H0 share
    # 0.10-0.30 on the Es = 1e-5 curve of Fig. 5, no fold), and natural steps there cost
    # less than arclength steps and their landings (measured: that curve 57 factorisations
    # against 85 at 0.2, the viscoelastic curve of the cross-model view 27 against 39, q*
    # the same to 2e-12)
    opts = options or ContinuationOptions(initial_step=0.1, max_step=0.5, min_step=1e-4,
                                          newton=TRACE_NEWTON, easy_iterations=5,
                                          rescale_state=True, fold_threshold=0.1)
    results: list[NipResult] = []
    timings: dict[str, float] = {}

    def at(h0: float) -> NipGroups:
        return base.replace(h0=float(h0))

    def on_point(pt: Any) -> None:
        results.append(_result(problem, pt.y, at(pt.lam), pt.newton, kind, timings))
        if on_result is not None:
            on_result(results[-1])

    with progress.stage("H0/R"):
        branch = continuation(lambda y, h: problem.residual(y, at(h)),
                              lambda y, h: problem.jacobian(y, at(h)),
                              lambda y, h: problem.dF_dh0(y, at(h)), y, lam, values, opts,
                              admissible=lambda y, h: problem.admissible(y, at(h)),
                              linear_solver=problem.linear_solver(), on_point=on_point,
                              y_scale=y_scale * float(np.linalg.norm(y)), start_newton=found)
    timings["total"] = time.perf_counter() - t0
    trace = NipTrace(tuple(results), branch.completed, branch.message, branch.last_converged,
                     branch.folds, branch.steps, branch.rejected_steps)
    if not branch.completed and raise_on_failure:
        why = branch.message
        if "not admissible" in why:
            why += ("; beyond this gap a liquid or cover element inverts (the film closes "
                    "or the cover is squeezed too far for this mesh)")
        strain = (f"; max cover strain {results[-1].max_strain:.2f} at H0/R = "
                  f"{results[-1].h0:.6g}" if results else "")
        head = "coupled nip: continuation in H0/R stopped"
        if branch.folds:  # the branch turned back: its last point lies on the way back
            head += (f": the branch turned back at H0/R = {branch.folds[0]:.4g}, the deepest "
                     "gap reached (no solution beyond it on this mesh; a finer mesh may "
                     "pass); on the way back it stopped")
        err = ConvergenceError(
            f"{head}; last converged gap H0/R = {branch.last_converged:.6g}{strain} ({why})",
            branch.last_converged)
        err.trace = trace  # type: ignore[attr-defined]
        raise err
    return trace


def solve_nip(h0: float, es: float, ratio: float = 0.0, de: float | None = None,
              thickness: float = 0.05, *, cover: CoverKind | None = None,
              extent: float = DEFAULT_EXTENT, re: float = 0.0, speed_ratio: float = 1.0,
              mesh: str | tuple[int, int, int] | NipMesh = "default",
              nip_length: float | None = None, modes: PronySeries | None = None,
              law: CoverLaw | PronySeries | None = None, cover_ends: str = DEFAULT_COVER_ENDS,
              guess: NipResult | None = None, start_h0: float = 4e-3,
              vtu: str | None = None) -> NipResult:
    """The coupled elastohydrodynamic nip at H0/R = ``h0`` (docs/physics.md, section 3).

    Parameters
    ----------
    h0:
        Half the undeformed gap at x = 0 over R (< 0: interference).
    es:
        Elasticity number ``mu V / (G_scale R)`` (``G_scale`` the law's stress scale:
        ``beta0 + sum beta_k`` for Christensen's law).
    ratio, de, modes:
        Christensen's law: ``beta1 / (beta0 + beta1)``, the Deborah number of one mode,
        or a :class:`PronySeries` (relative moduli, Deborah numbers) for several.
    thickness:
        Cover thickness L/R.
    cover:
        ``"elastic"``, ``"viscoelastic"`` or ``"rigid"`` (Es = 0); default from
        ``law`` / ``de`` / ``modes``.
    extent, re, speed_ratio, mesh, nip_length:
        Synthetic inlet/outlet at ``x = +-extent`` (R), Reynolds number, V_A / V_B,
        mesh preset or ``(n_x, n_y, n_r)``, station grading length.
    law:
        Any other cover law (:class:`~rollnip.cover.CoverLaw`: ``NeoHookean(mu)``,
        ``MooneyRivlin(c10, c01)``, ...), taken in its own stress scale
        (:func:`make_law`); ``ratio`` must then be 0 and ``de``, ``modes`` None.
    cover_ends:
        The cover sector's entry and exit faces, ``"free"`` (the default) or ``"clamped"``
        (:class:`CoupledNipProblem`).
    guess, start_h0, vtu:
        A converged result of the same problem to start from; the positive gap a
        continuation starts from; write ``{vtu}_liquid.vtu`` and ``{vtu}_cover.vtu``.

    Newton directly (from ``guess`` or, at a positive gap, from the liquid at
    rest); if that fails or the gap is not positive, continuation in H0 from
    ``start_h0``. Returns a :class:`NipResult`; raises :class:`ConvergenceError`
    naming the last converged gap, :class:`InputError` naming a bad parameter.
    """
    if not np.isfinite(h0):
        raise InputError("h0", f"must be finite, got {h0}")
    t0 = time.perf_counter()
    kind = _cover_kind(cover, de, modes, law)
    timings: dict[str, float] = {}
    out: NipResult | None = None
    y0: np.ndarray | None
    if guess is not None and guess.problem is not None and guess.state is not None:
        problem, y0 = guess.problem, guess.state
        at = groups_of(guess).replace(h0=float(h0))
    else:
        problem = _problem(kind, es, ratio, de, thickness, extent, re, speed_ratio, mesh,
                           nip_length, modes, law, cover_ends)
        y0 = problem.initial_state() if h0 > 0 else None
        at = problem.groups(h0)
    if y0 is not None:
        res = newton_at(problem, at, y0)
        if res.converged:
            out = _result(problem, res.x, at, res, kind, timings)
    if out is None:
        start = None if guess is not None else max(start_h0, h0)
        if guess is not None:
            tr = trace_nip([h0], es, guess=guess)
        else:
            tr = trace_nip([h0], es, cover=kind, start_h0=start,
                           mesh=problem.spec, thickness=thickness, ratio=ratio, de=de,
                           modes=modes, law=law, re=re, speed_ratio=speed_ratio,
                           cover_ends=cover_ends)
        out = tr.results[-1]
    out.timings.update(timings)
    out.timings["total"] = time.perf_counter() - t0
    if vtu is not None:
        out.write_vtu(vtu)
    return out


def resume_nip(state: np.ndarray, h0: float, es: float, ratio: float = 0.0,
               de: float | None = None, thickness: float = 0.05, *,
               cover: CoverKind | None = None, extent: float = DEFAULT_EXTENT, re: float = 0.0,
               speed_ratio: float = 1.0, mesh: str | tuple[int, int, int] | NipMesh = "default",
               nip_length: float | None = None, modes: PronySeries | None = None,
               law: CoverLaw | PronySeries | None = None,
               cover_ends: str = DEFAULT_COVER_ENDS) -> NipResult | None:
    """Newton at H0/R = ``h0`` from a stored state vector of the same problem (a study
    resuming a branch; parameters as :func:`solve_nip`); None if the state does not fit
    the problem or Newton fails."""
    kind = _cover_kind(cover, de, modes, law)
    problem = _problem(kind, es, ratio, de, thickness, extent, re, speed_ratio, mesh,
                       nip_length, modes, law, cover_ends)
    if np.asarray(state).shape != (problem.n,):
        return None
    res = newton_at(problem, h0, np.asarray(state, dtype=float))
    return _result(problem, res.x, h0, res, kind, {}) if res.converged else None


#: groups :func:`trace_parameter` continues in (Es and De in log scale)
PARAMETER_GROUPS = ("es", "ratio", "de")


def trace_parameter(start: NipResult, group: str, values: Any, *,
                    options: ContinuationOptions | None = None,
                    raise_on_failure: bool = True,
                    on_result: Callable[[NipResult], None] | None = None) -> NipTrace:
    """Continue a converged nip at fixed H0 in ``es``, ``ratio`` or ``de`` through ``values``.

    ``es`` and ``de`` are continued in their logarithm (uniform steps per decade).
    ``dF/dEs = [0; P^T r_B]`` is exact; for ``ratio`` and ``de`` (single-mode
    Christensen covers) ``dF/dlam`` is a central difference (it only steers the
    predictor and the bordered corrector). The start's problem object is reused (the
    groups are an argument of its equations, :class:`NipGroups`, so it never changes)
    and the same start can seed several traces; every result keeps its own groups.
    Raises :class:`ConvergenceError` naming the last value reached.
    """
    if group not in PARAMETER_GROUPS:
        raise InputError("group", f"one of {PARAMETER_GROUPS}, got {group!r}")
    if start.problem is None or start.state is None:
        raise InputError("start", "the start result carries no state")
    problem = start.problem
    h0 = start.h0
    vals = [float(v) for v in np.atleast_1d(np.asarray(values, dtype=float))]
    log = group in ("es", "de")
    if log and not all(v > 0 for v in vals):
        raise InputError(group, f"{group} must be > 0 for a continuation, got {values}")
    start_groups = groups_of(start)
    series0 = start.material if isinstance(start_groups.law, Christensen) else None
    if group in ("ratio", "de") and (series0 is None or series0.n_modes != 1):
        raise InputError(group, f"continuation in {group} needs a single-mode Christensen "
                                "cover")
    if group == "ratio" and not all(0.0 <= v < 1.0 for v in vals):
        raise InputError("ratio", f"must be in [0, 1), got {values}")
    kind = start.cover

    def at(lam: float) -> NipGroups:
        """The groups with the continued one at ``lam`` (its log for Es, De)."""
        v = math.exp(lam) if log else lam
        if group == "es":
            return start_groups.replace(es=v)
        assert series0 is not None
        ratio = series0.ratio if group == "de" else v
        de = series0.times[0] if group == "ratio" else v
        return start_groups.replace(law=Christensen(PronySeries.from_ratio(ratio, de)))

    def F(y: np.ndarray, lam: float) -> np.ndarray:
        return problem.residual(y, at(lam))

    def J(y: np.ndarray, lam: float) -> Any:
        return problem.jacobian(y, at(lam))

    def F_lam(y: np.ndarray, lam: float) -> np.ndarray:
        if group == "es":  # d/d(log Es) = Es d/dEs
            groups = at(lam)
            return groups.es * problem.dF_des(y, groups)
        d = 1e-6 * max(1.0, abs(lam))
        return (F(y, lam + d) - F(y, lam - d)) / (2 * d)

    if group == "es":
        lam0 = math.log(start_groups.es)
    elif group == "de":
        assert series0 is not None
        lam0 = math.log(series0.times[0])
        if not np.isfinite(lam0):
            raise InputError("de", "the start is elastic (De = inf): start from a finite De")
    else:
        assert series0 is not None
        lam0 = series0.ratio
    targets = [math.log(v) if log else v for v in vals]
    opts = options or ContinuationOptions(initial_step=0.1, max_step=1.0, min_step=1e-4,
                                          newton=TRACE_NEWTON, easy_iterations=5)
    results: list[NipResult] = []

    def on_point(pt: Any) -> None:
        results.append(_result(problem, pt.y, at(pt.lam), pt.newton, kind, {}))
        if on_result is not None:
            on_result(results[-1])

    with progress.stage(group, math.exp if log else float):
        branch = continuation(F, J, F_lam, start.state, lam0, targets, opts,
                              admissible=lambda y, lam: problem.admissible(y, h0),
                              linear_solver=problem.linear_solver(), on_point=on_point,
                              start_newton=start.newton)
    last = math.exp(branch.last_converged) if log else branch.last_converged
    trace = NipTrace(tuple(results), branch.completed, branch.message, last, branch.folds,
                     branch.steps, branch.rejected_steps)
    if not branch.completed and raise_on_failure:
        err = ConvergenceError(f"coupled nip: continuation in {group} at H0/R = {h0:g} stopped;"
                               f" last converged {group} = {last:.6g} ({branch.message})", last)
        err.trace = trace  # type: ignore[attr-defined]
        raise err
    return trace
