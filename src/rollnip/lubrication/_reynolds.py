"""Lubrication (Reynolds equation) models of a fully submerged forward-roll nip.

Equations (docs/physics.md, section 2), lengths scaled by R = R_B, pressure by mu V/R:

    q = U h - (h^3 / 12) dp/dx  (constant),   U = (1 + S)/2,   p(-X) = p(+X) = 0,
    h(x) = 2 H0 + r_A (1 - sqrt(1 - (x/r_A)^2)) + (1 - sqrt(1 - x^2)) + d(x),

q* = q / 2, r_A = R_A/R_B, and d the cover's deflection (gap opening positive):

* ``rigid``       d = 0
* ``spring``      d = Es p                                  (Coyle's Winkler cover)
* ``sls``         d = Es p + ratio dh,  De d(dh)/dx = d - dh,  dh(-X) = 0
                  (radially oriented standard linear solid; material moves at V_B = 1)
* ``thin-layer``  d = -(1/3) (L/R)^3 Es_G p''  (bonded incompressible layer, Es_G = mu V/(G R))
* ``layer``       the exact bonded incompressible layer, the 2D cover linearised (dense
                  operators, no internal unknowns; :mod:`._layer`, docs/physics.md 2.3.1)

Discretisation. Nodes x_0 < ... < x_N graded towards the nip (x = c sinh(beta s)).
Unknowns: the interior nodal pressures, q, and the cover's internal variables z
(``sls``: dh at every node). The deflection is linear in them,
``d = Dp p + Dz z``, and so are the cover's own equations ``Gz z + Gd d = 0``.
The flux equation is integrated exactly over each cell,

    p_{i+1} - p_i = int_{x_i}^{x_{i+1}} 12 (U h^-2 - q h^-3) dx,

by 3-point Gauss with d linear over the cell: a conservative scheme (one q through
every cell), exact up to quadrature for rigid rolls and second order with a
deformable cover. The dashpot ODE uses the exact exponential update for d linear
over a cell, so the limits De -> 0 and De -> inf hold at the discrete level.
The Jacobian is exact and sparse. Newton's step is halved while the film would not
stay positive at every node and Gauss point. Newton's linear solves: the local covers'
Jacobian as a band (:mod:`._banded`), the layer's by FGMRES with its exact product
(:class:`._layer.LayerLinearSolver`); :func:`reference_paths` builds problems on the
straightforward ones (SuperLU; the layer's dense Jacobian and LU every iteration), which
the tests compare with the fast ones.

Range (refused before any work, one-line :class:`InputError`; :func:`check_model_range`):

* grid: the nip must be resolved. The grading c is 0.03 unless the nip's film
  (:func:`nip_film_scale`) is too thin for it, then the c that integrates that film
  best (:meth:`LubricationOptions.grading_for`): with 400 cells rigid rolls give q* to
  1e-13 down to H0/R = 1e-12 (with c fixed at 0.03 it was 850x too large there). A nip
  whose film integrals the grid gets wrong by more than ``RESOLUTION_TOL`` = 1e-6, or
  (spring, sls) whose inlet is narrower than ``INLET_CELLS_MIN`` = 0.25 of a cell, is
  refused, naming what would resolve it.
* thin layer: its equations depend on L and Es only through kappa = (L/R)^3 Es/3, and
  their solution oscillates from node to node on every grid where the softness
  Sigma = 12 U kappa sqrt(c) / (2 H0)^3.5 (deflection over film) exceeds ~0.5
  (:func:`thin_layer_softness`), whatever the nip half-width over L: so never at an
  interference. Interference is refused, and Sigma > 3; in between the solver tries and
  reports the oscillation it meets.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg  # noqa: F401  (sp.linalg)

from .._errors import ConvergenceError, InputError
from .._params import NipParameters
from .._summary import core_summary
from ..numerics.newton import NewtonOptions, NewtonResult, default_linear_solver, newton
from ..numerics.profiles import parabolic_peak
from ._outlet import OUTLETS, FilmSplitRows, check_outlet, films

Cover = Literal["rigid", "spring", "sls", "thin-layer", "layer"]
COVERS: tuple[str, ...] = ("rigid", "spring", "sls", "thin-layer", "layer")
GapShape = Literal["circle", "parabola"]

_GAUSS_XI = np.array([0.5 - math.sqrt(15.0) / 10.0, 0.5, 0.5 + math.sqrt(15.0) / 10.0])
_GAUSS_W = np.array([5.0, 8.0, 5.0]) / 18.0

#: build problems on the reference paths (:func:`reference_paths`)
_REFERENCE = False


@contextmanager
def reference_paths(on: bool = True) -> Iterator[None]:
    """Within the block, new :class:`LubricationProblem` objects take the readable
    reference paths instead of the fast ones: the sparse Jacobian assembled from its
    triplets and a sparse LU every Newton iteration (SuperLU through
    :func:`rollnip.numerics.default_linear_solver`); for the ``layer`` cover the dense
    Jacobian and a dense LU every iteration (instead of Krylov solves with the exact
    product, :class:`rollnip.lubrication._layer.LayerLinearSolver`). The tests compare
    the two, the benchmarks time them."""
    global _REFERENCE
    before, _REFERENCE = _REFERENCE, on
    try:
        yield
    finally:
        _REFERENCE = before


#: grading c of the grid (x = c sinh(beta s)) unless the nip is narrower than it can resolve
DEFAULT_GRADING = 0.03
#: the largest relative q* error of the film integrals (3-point Gauss per cell, estimated
#: against the same rule on bisected cells) for which a grid is said to resolve a nip.
#: Measured on rigid rolls against adaptive quadrature, whatever n_cells and c: one cell
#: across the nip half-width gives 1e-3, 2 cells 1e-5, 3.4 cells 5e-9, 5.6 cells 1e-14
RESOLUTION_TOL = 1e-6
#: automatic grading keeps c = 0.03 while its estimated film-integral error is below this
_KEEP_DEFAULT_TOL = 1e-10


@dataclass(frozen=True)
class LubricationOptions:
    """Discretisation and solver options of the lubrication models.

    ``grading`` is c of x = c sinh(beta s) (cells are finest over |x| < c). ``None``
    (the default) means 0.03 unless the nip is too narrow for that (tiny gaps of nearly
    rigid rolls): then the c that integrates its film best (:meth:`grading_for`).

    The ``layer`` cover (docs/physics.md, section 2.3.1) also reads: ``memory``
    (``"relaxed"``: the rubber enters at x = -X undeformed, as in the 2D model;
    ``"periodic"``: the cover is a ring of circumference ``circumference`` R, 2 pi by
    default, that re-enters with the memory of its last pass), ``shear_traction`` and
    ``surface_stretch`` (the first-order corrections: the liquid's shear on the cover,
    the cover surface moving at V times its stretch; on by default), ``geometry``
    (``"ring"``: the 2D model's annulus on the roll, default; ``"flat"``: the flat layer,
    curvature left out) and ``modes`` (a
    relaxation spectrum, :class:`rollnip.PronySeries` in relative moduli and Deborah
    numbers, instead of ratio and De).
    """

    n_cells: int = 400
    grading: float | None = None
    gap_shape: GapShape = "circle"
    newton: NewtonOptions = field(
        default_factory=lambda: NewtonOptions(atol=1e-13, rtol=1e-11, step_tol=1e-11))
    memory: str = "relaxed"
    shear_traction: bool = True
    surface_stretch: bool = True
    geometry: str = "ring"
    modes: Any = None
    circumference: float = 2.0 * math.pi
    #: ``"submerged"`` (p = 0 at x = +X) or ``"film-split"`` (a meniscus at Reynolds'
    #: separation point, :mod:`._outlet`)
    outlet: str = "submerged"

    def __post_init__(self) -> None:
        if self.n_cells < 8:
            raise InputError("n_cells", f"must be >= 8, got {self.n_cells}")
        if self.grading is not None and not self.grading > 0.0:
            raise InputError("grading", f"must be > 0, got {self.grading}")
        if self.gap_shape not in ("circle", "parabola"):
            raise InputError("gap_shape", f"must be 'circle' or 'parabola', got {self.gap_shape!r}")
        if self.memory not in ("relaxed", "periodic"):
            raise InputError("memory", f"must be 'relaxed' or 'periodic', got {self.memory!r}")
        if self.geometry not in ("ring", "flat"):
            raise InputError("geometry", f"must be 'ring' or 'flat', got {self.geometry!r}")
        for name in ("shear_traction", "surface_stretch"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(name, f"must be true or false, got {getattr(self, name)!r}")
        if not (math.isfinite(self.circumference) and self.circumference > 0.0):
            raise InputError("circumference", f"must be > 0, got {self.circumference}")
        if self.outlet not in OUTLETS:
            raise InputError("outlet", f"one of {', '.join(OUTLETS)}, got {self.outlet!r}")

    def grading_for(self, extent: float, half_width: float | None,
                    radius_ratio: float = 1.0) -> float:
        """The grading c used for a nip of half-width ``half_width`` (:func:`nip_half_width`):
        the user's value if set; else 0.03 while it integrates the nip's film to 1e-10
        (400 cells: every nip with H0/R >= ~2e-6, rigid rolls), and otherwise the c of 25
        candidates in [half-width / 30, 0.03] with the smallest estimated error
        (:func:`resolution_error`): with 400 cells rigid rolls then keep q* to 1e-13 down
        to H0/R = 1e-12."""
        if self.grading is not None:
            return self.grading
        return _automatic_grading(float(extent), half_width, float(radius_ratio),
                                  self.n_cells, self.gap_shape)


@functools.lru_cache(maxsize=256)
def _automatic_grading(extent: float, half_width: float | None, radius_ratio: float,
                       n_cells: int, gap_shape: GapShape) -> float:
    """:meth:`LubricationOptions.grading_for` without a user's grading (kept: a branch
    checks every one of its points on the grid graded for its narrowest nip)."""
    if half_width is None or not half_width > 0.0:
        return DEFAULT_GRADING
    h0 = 0.5 * 0.5 * (1.0 + 1.0 / radius_ratio) * half_width**2  # film 2 H0 = c w^2

    def error(c: float) -> float:
        x = graded_nodes(extent, n_cells, c)
        return abs(_quadrature_ratio(x, h0, radius_ratio, gap_shape, 1)
                   / _quadrature_ratio(x, h0, radius_ratio, gap_shape, 2) - 1.0)

    if half_width >= DEFAULT_GRADING or error(DEFAULT_GRADING) <= _KEEP_DEFAULT_TOL:
        return DEFAULT_GRADING
    candidates = np.geomspace(half_width / 30.0, DEFAULT_GRADING, 25)
    return float(min(candidates, key=error))


def graded_nodes(extent: float, n_cells: int, grading: float) -> np.ndarray:
    """Nodes on [-extent, extent], x = c sinh(beta s), s uniform; uniform if c >= extent."""
    s = np.linspace(-1.0, 1.0, n_cells + 1)
    if grading >= extent:
        return extent * s
    beta = math.asinh(extent / grading)
    x = grading * np.sinh(beta * s)
    x[0], x[-1] = -extent, extent
    return x


def rigid_gap(x: np.ndarray, h0: float, radius_ratio: float = 1.0,
              shape: GapShape = "circle") -> np.ndarray:
    """Gap between the undeformed rolls, 2 H0 + sag of A + sag of B (scaled by R_B)."""
    x2 = x * x
    if shape == "parabola":
        return 2.0 * h0 + 0.5 * x2 * (1.0 + 1.0 / radius_ratio)
    ra = radius_ratio
    # 1 - sqrt(1 - t^2) written without cancellation
    return (2.0 * h0 + x2 / (ra * (1.0 + np.sqrt(1.0 - x2 / (ra * ra))))
            + x2 / (1.0 + np.sqrt(1.0 - x2)))


def rigid_flow_rate_closed_form(h0: float, xi: float, speed_ratio: float = 1.0) -> float:
    """q* of rigid rolls with the parabolic gap h = 2 H0 + x^2 on |x| <= xi sqrt(2 H0)."""
    i2 = xi / (2.0 * (1.0 + xi**2)) + math.atan(xi) / 2.0
    i3 = (xi / (4.0 * (1.0 + xi**2) ** 2) + 3.0 * xi / (8.0 * (1.0 + xi**2))
          + 3.0 * math.atan(xi) / 8.0)
    return (1.0 + speed_ratio) / 2.0 * h0 * i2 / i3


def rigid_flow_rate_quadrature(params: NipParameters, shape: GapShape = "circle") -> float:
    """q* of rigid rolls by adaptive quadrature: q = U int h^-2 dx / int h^-3 dx."""
    from scipy.integrate import quad

    if params.h0 <= 0.0:
        raise InputError("h0", "rigid rolls need a positive gap")

    def h(x: float) -> float:
        return float(rigid_gap(np.array([x]), params.h0, params.radius_ratio, shape)[0])

    pts = [0.0]
    i2 = quad(lambda x: h(x) ** -2, -params.extent, params.extent, points=pts, limit=200,
              epsabs=0.0, epsrel=1e-12)[0]
    i3 = quad(lambda x: h(x) ** -3, -params.extent, params.extent, points=pts, limit=200,
              epsabs=0.0, epsrel=1e-12)[0]
    return 0.5 * (1.0 + params.speed_ratio) / 2.0 * i2 / i3


def curvature(params: NipParameters) -> float:
    """c of the undeformed gap near the nip, 2 H0 + c x^2: (1 + R_B/R_A) / 2."""
    return 0.5 * (1.0 + 1.0 / params.radius_ratio)


def nip_film_scale(params: NipParameters, cover: str) -> float:
    """The film thickness scale of a nip (for the grid's grading and resolution check):
    2|H0| for rigid rolls (and the thin layer, whose deflection is below the film where
    it runs), at least the elastic film of a Winkler cover closed to H0 = 0,
    h_el = (U Es)^0.4 c^-0.2 (relaxed Es for sls; from h ~ Es p, p ~ 12 U sqrt(h/c)/h^2;
    2 q* at H0 = 0 is 1.3-1.5 h_el for Es = 1e-9 .. 1e-4) for spring and sls; for the
    layer the same with the Winkler Es of its compliance at k L = 0.65,
    Es 0.080 (L/R) / (1 - ratio/2) (the nip's wavenumber at the base case; 2 q* at H0 = 0
    is 1.6 h_el at Es = 1e-4, L/R = 0.05)."""
    h = 2.0 * abs(params.h0)
    if cover in ("spring", "sls", "layer") and params.es > 0.0:
        es = params.es / (1.0 - params.ratio) if cover == "sls" else params.es
        if cover == "layer":
            es = 0.080 * params.thickness * params.es / (1.0 - 0.5 * params.ratio)
        u = 0.5 * (1.0 + params.speed_ratio)
        h = max(h, (u * es) ** 0.4 * curvature(params) ** -0.2)
    return h


def nip_half_width(params: NipParameters, cover: str) -> float:
    """sqrt(film scale / c): the length over which the film doubles near the nip."""
    return math.sqrt(nip_film_scale(params, cover) / curvature(params))


def contact_film(params: NipParameters) -> tuple[float, float, float]:
    """(h_c, a, delta) of a Winkler cover (spring, sls; Es > 0) pressed onto the other roll:
    the nearly uniform film h_c = sqrt(U Es / (c a)) over the half-width
    a = sqrt((h_c - 2 H0) / c) where the undeformed gap is below it (the inlet balance
    12 U / h^2 ~ dp/dx ~ 2 c a / Es, solved as a fixed point), and the width of the inlet
    delta = h_c / (2 c a) over which the undeformed gap rises by h_c."""
    u = 0.5 * (1.0 + params.speed_ratio)
    c = curvature(params)
    h0 = params.h0

    def half_width(log_hc: float) -> float:
        return math.sqrt(max(math.exp(log_hc) - 2.0 * h0, 1e-300) / c)

    def excess(log_hc: float) -> float:  # increasing in h_c; its root is h_c
        return log_hc - 0.5 * math.log(u * params.es / (c * half_width(log_hc)))

    lo = math.log(max(2.0 * h0, 0.0) + 1e-300)
    hi = 0.0
    while excess(hi) < 0.0:
        hi += math.log(10.0)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if excess(mid) < 0.0 else (lo, mid)
        if hi - lo < 1e-12:
            break
    a = half_width(hi)
    hc = math.exp(hi)
    return hc, a, hc / (2.0 * c * a)


#: spring, sls: the fewest cells across the inlet width delta (:func:`contact_film`) for a
#: resolved nip. Measured against 6400 cells (spring, H0/R = -2e-3 .. -2e-2, Es = 1e-10 ..
#: 1e-8): delta/dx = 1.0, 0.5, 0.3, 0.25 -> q* error 4e-4, 1.5e-4, 2e-3, 1e-3; 0.2, 0.15,
#: 0.11 -> 6e-3, 2e-2, 5e-3; 0.02 -> 25% (Newton converges there, to a wrong q*); below ~0.2
#: Newton mostly finds no admissible state
INLET_CELLS_MIN = 0.25


#: thin layer: the largest softness (:func:`thin_layer_softness`) with a smooth solution,
#: measured (continuation in Es at H0/R = 1e-2 .. 2e-4, speed ratio 0.3 .. 3, R_A/R_B 0.5,
#: 100 .. 3200 cells): the last resolved point lies at 0.48 .. 0.60 on every grid
THIN_LAYER_SOFTNESS_ONSET = 0.5
#: thin layer: refused before any work above this softness (every case measured there had
#: no solution from the rigid rolls and every continuation stopped below 0.85); between the
#: onset and this bound the solver tries and reports the node-to-node oscillation it meets
THIN_LAYER_SOFTNESS_MAX = 3.0


def thin_layer_softness(params: NipParameters) -> float:
    """Sigma = 12 U kappa sqrt(c) / (2 H0)^3.5 with kappa = (L/R)^3 Es_G / 3: the thin
    layer's deflection kappa p'' at the rigid-roll pressure, relative to the film 2 H0
    (inf at an interference). The thin-layer equations depend on L and Es only through
    kappa; their discrete solution oscillates from node to node above Sigma ~ 0.5 on every
    grid (100 .. 3200 cells: the onset does not move), whatever the nip half-width over
    L: at L/R = 0.005 and 0.05 the onset is the same Sigma (Es scaled by 1000), so it is
    not the nip narrowing to ~L but the deflection growing to ~1/3 of the film (measured,
    max |d| / h_min = 0.29 .. 0.37 at the last resolved point)."""
    if params.h0 <= 0.0:
        return math.inf if params.es > 0.0 else 0.0
    kappa = params.thickness**3 * params.es / 3.0
    u = 0.5 * (1.0 + params.speed_ratio)
    return 12.0 * u * kappa * math.sqrt(curvature(params)) / (2.0 * params.h0) ** 3.5


def _quadrature_ratio(x: np.ndarray, h0: float, radius_ratio: float, shape: GapShape,
                      split: int) -> float:
    """int h^-2 / int h^-3 of the undeformed gap at ``h0`` by 3-point Gauss on every cell
    of ``x`` cut into ``split`` equal parts (the rule the cell equations use)."""
    parts = np.arange(split) / split
    xs = np.append((x[:-1, None] + np.diff(x)[:, None] * parts[None, :]).ravel(), x[-1])
    dx = np.diff(xs)
    xg = xs[:-1, None] + dx[:, None] * _GAUSS_XI[None, :]
    inv = 1.0 / rigid_gap(xg, h0, radius_ratio, shape)
    w = dx[:, None] * _GAUSS_W[None, :]
    return float((w * inv**2).sum() / (w * inv**3).sum())


def resolution_error(x: np.ndarray, params: NipParameters, cover: str,
                     shape: GapShape = "circle") -> float:
    """Estimated relative q* error of the film integrals on the nodes ``x`` for the
    nip's film scale: the undeformed gap with 2 H0 replaced by :func:`nip_film_scale`,
    integrated as the cell equations do (3-point Gauss per cell) against the same rule on
    bisected cells. For rigid rolls it is the q* error itself (checked against adaptive
    quadrature: 1e-3 with one cell across the nip half-width, 5e-9 with 3.4)."""
    h0 = 0.5 * nip_film_scale(params, cover)
    a = _quadrature_ratio(x, h0, params.radius_ratio, shape, 1)
    b = _quadrature_ratio(x, h0, params.radius_ratio, shape, 2)
    return abs(a / b - 1.0)


def check_thin_layer_range(params: NipParameters, cover: str, parameter: str = "es") -> None:
    """Refuse a thin-layer nip outside the model's range (one-line :class:`InputError`
    naming ``parameter`` and what to use instead): an interference, or a softness
    (:func:`thin_layer_softness`) above ``THIN_LAYER_SOFTNESS_MAX``."""
    if cover != "thin-layer" or params.es == 0.0:
        return
    use = "use the 2D model (--model fem: elastic or viscoelastic cover) or the spring/sls covers"
    if params.h0 <= 0.0:
        raise InputError("h0", f"the thin-layer cover cannot take an interference (H0/R = "
                               f"{params.h0:g} <= 0): its deflection would be many times the "
                               "film, where its equations have no smooth solution (softness > "
                               f"{THIN_LAYER_SOFTNESS_ONSET:g}, docs/architecture.md 'thin-layer "
                               f"folds'); {use}")
    sigma = thin_layer_softness(params)
    if sigma > THIN_LAYER_SOFTNESS_MAX:
        es_max = THIN_LAYER_SOFTNESS_ONSET * params.es / sigma
        h0_min = params.h0 * (sigma / THIN_LAYER_SOFTNESS_ONSET) ** (1.0 / 3.5)
        raise InputError(parameter, f"the thin-layer cover is too soft for this gap: softness "
                                    f"12 U kappa sqrt(c)/(2 H0)^3.5 = {sigma:.3g} > "
                                    f"{THIN_LAYER_SOFTNESS_MAX:g} at H0/R = {params.h0:g}, Es = "
                                    f"{params.es:g}, L/R = {params.thickness:g} (kappa = "
                                    "(L/R)^3 Es/3); above "
                                    f"{THIN_LAYER_SOFTNESS_ONSET:g} its deflection oscillates "
                                    "from node to node on every grid: below it (Es <= "
                                    f"{es_max:.3g} at this gap, or H0/R >= {h0_min:.3g} at "
                                    f"this Es) its solutions are smooth; otherwise {use}")


def check_resolution(params: NipParameters, cover: str,
                     options: LubricationOptions | None = None,
                     half_width: float | None = None) -> None:
    """Refuse a nip narrower than the grid resolves: estimated q* error of the film
    integrals (:func:`resolution_error`) above ``RESOLUTION_TOL`` (one-line
    :class:`InputError` on ``h0`` with the smallest |H0| the grid resolves). With the
    automatic grading (400 cells) rigid rolls are resolved down to H0/R = 1e-12 (q* error
    1e-13); with a fixed c = 0.03 down to H0/R ~ 1e-6 (5e-9; 7.5e-4 at 1e-7).
    ``half_width``: the one the grid was graded for (a branch's narrowest), if not this
    nip's own."""
    opts = options or LubricationOptions()

    def error(p: NipParameters, hw: float) -> tuple[float, np.ndarray, float]:
        c = opts.grading_for(p.extent, hw, p.radius_ratio)
        x = graded_nodes(p.extent, opts.n_cells, c)
        return resolution_error(x, p, cover, opts.gap_shape), x, c

    own = nip_half_width(params, cover)
    err, x, c = error(params, half_width if half_width is not None else own)
    if cover in ("spring", "sls") and params.es > 0.0:
        _, a, delta = contact_film(params)
        i = min(max(int(np.searchsorted(x, -a)), 1), x.size - 1)
        cells = delta / (x[i] - x[i - 1])
        if cells < INLET_CELLS_MIN:
            need = int(math.ceil(opts.n_cells * INLET_CELLS_MIN / cells / 100.0)) * 100
            raise InputError("n_cells", f"the grid does not resolve the inlet of this nip "
                                        f"({cover} cover, H0/R = {params.h0:g}, Es = "
                                        f"{params.es:g}): its width ~{delta:.2g} R is "
                                        f"{cells:.3f} of the cell there (n_cells = "
                                        f"{opts.n_cells}, grading c = {c:.3g}), below "
                                        f"{INLET_CELLS_MIN:g} (measured: q* off by 0.5-25% "
                                        f"there); use n_cells >= ~{need}")
    if err <= RESOLUTION_TOL:
        return
    lo, hi = -14.0, math.log10(0.4)
    for _ in range(16):  # the smallest |H0| this grid resolves (the error falls with |H0|)
        mid = 0.5 * (lo + hi)
        trial = params.replace(h0=math.copysign(10.0**mid, params.h0 or 1.0))
        ok = error(trial, nip_half_width(trial, cover))[0] <= RESOLUTION_TOL
        lo, hi = (lo, mid) if ok else (mid, hi)
    dx0 = float(np.diff(x).min())
    fix = ("leave grading unset (automatic) or increase n_cells" if opts.grading is not None
           else "increase n_cells")
    raise InputError("h0", f"H0/R = {params.h0:g} is below what the grid resolves: the nip "
                           f"half-width {own:.2g} R spans {own / dx0:.2g} cells (n_cells = "
                           f"{opts.n_cells}, grading c = {c:.3g}"
                           f"{'' if opts.grading is not None else ', automatic'}), estimated q* "
                           f"error {err:.1g} > {RESOLUTION_TOL:g}; this grid resolves |H0/R| >= "
                           f"{10.0**hi:.2g}; {fix}")


def check_model_range(params: NipParameters, cover: str,
                      options: LubricationOptions | None = None, parameter: str = "es",
                      half_width: float | None = None) -> None:
    """Refuse, before any work, a nip the model or its grid cannot represent:
    :func:`check_thin_layer_range`, then :func:`check_resolution`."""
    check_thin_layer_range(params, cover, parameter)
    check_resolution(params, cover, options, half_width)


@dataclass(frozen=True)
class LubricationResult:
    """A solved lubrication nip. Lengths in R, pressure in mu V/R, load in mu V."""

    params: NipParameters
    cover: str
    x: np.ndarray
    p: np.ndarray
    h: np.ndarray
    d: np.ndarray
    q_star: float
    load: float
    p_max: float
    x_p_max: float
    h_min: float
    x_h_min: float
    newton: NewtonResult
    state: np.ndarray = field(repr=False)
    #: the sub-ambient loop: the smallest pressure and where (between the nodes)
    p_min: float = 0.0
    x_p_min: float = 0.0
    #: the film-split outlet's: films far downstream on roll A and roll B (/R) and the
    #: meniscus (None for a submerged nip)
    film_a: float | None = None
    film_b: float | None = None
    x_meniscus: float | None = None

    @property
    def converged(self) -> bool:
        return self.newton.converged

    @property
    def deflection_oscillation(self) -> tuple[float, float]:
        """(share of nodes where the second difference of d changes sign, its largest
        size relative to max |d|), over the loaded part of the nip. A smooth deflection
        gives (~0.01, O(dx^2)); the thin layer's node-to-node oscillation below
        H0/R ~ 1.2e-3 (Es_G = 1e-6, L/R = 0.05) gives (0.3-0.8, O(1)) on every grid."""
        d, p = self.d, self.p
        if not np.any(d):
            return 0.0, 0.0
        s2 = d[:-2] - 2.0 * d[1:-1] + d[2:]
        loaded = np.abs(p[1:-1]) > 1e-2 * np.abs(p).max()
        s2 = s2[loaded]
        if s2.size < 3:
            return 0.0, 0.0
        sign = np.sign(s2)
        return (float(np.mean(sign[1:] != sign[:-1])),
                float(np.abs(s2).max() / np.abs(d).max()))

    @property
    def resolved(self) -> bool:
        """False where the deflection oscillates from node to node (no trustworthy q*)."""
        alternation, size = self.deflection_oscillation
        return not (alternation > 0.25 and size > 0.1)

    def summary(self) -> dict[str, Any]:
        """The scalar results (the CLI's JSON keys)."""
        return {
            **core_summary(self, "lubrication", self.cover, self.params.h0),
            "p_min": self.p_min, "x_p_min": self.x_p_min,
            "outlet": "submerged" if self.x_meniscus is None else "film-split",
            "film_a": self.film_a, "film_b": self.film_b, "x_meniscus": self.x_meniscus,
            "n_cells": int(self.x.size - 1),
            # the thin-layer model needs the nip (half-width ~ sqrt(2 |H0| R)) wide
            # compared with the cover thickness L
            "nip_half_width_over_thickness": math.sqrt(2.0 * abs(self.params.h0))
            / self.params.thickness,
            "resolved": self.resolved,
        }


class LubricationProblem:
    """The discrete equations of one cover model on one grid, for any set of groups.

    ``residual(y, params)`` and ``jacobian(y, params)`` act on the unknown vector
    ``y = [p_1 .. p_{N-1}, q, z]``; ``d_residual_d_h0`` is the exact derivative with
    respect to H0 (continuation and prescribed load).
    """

    def __init__(self, cover: str, extent: float, options: LubricationOptions | None = None,
                 scale_h0: float = 1e-3, half_width: float | None = None,
                 radius_ratio: float = 1.0) -> None:
        if cover not in COVERS:
            raise InputError("cover", f"unknown lubrication cover {cover!r}; "
                                      f"choose one of {', '.join(COVERS)}")
        self.cover = cover
        self.options = options or LubricationOptions()
        self.extent = extent
        # the grid is graded for the narrowest nip it is meant for (``half_width``, else
        # that of rigid rolls at scale_h0); 0.03 unless that nip is very narrow
        if half_width is None and scale_h0 != 0.0:
            half_width = math.sqrt(2.0 * abs(scale_h0))
        self.grading = self.options.grading_for(extent, half_width, radius_ratio)
        self.scale_h0, self.half_width, self.radius_ratio = scale_h0, half_width, radius_ratio
        x = graded_nodes(extent, self.options.n_cells, self.grading)
        self.x = x
        n = x.size - 1
        self.n = n
        self.dx = np.diff(x)
        # Gauss points (cell, point)
        self.xg = x[:-1, None] + self.dx[:, None] * _GAUSS_XI[None, :]
        # fixed row scaling: h_s^2 / (12 dx), h_s a positive reference gap per cell
        xc = 0.5 * (x[:-1] + x[1:])
        floor = 1e-6 if half_width is None else min(1e-6, half_width**2)
        hs = max(abs(2.0 * scale_h0), floor) + xc**2
        self.hs2 = hs**2
        self.nz = n + 1 if cover == "sls" else 0
        check_outlet(self.options.outlet, cover)
        #: the submerged unknowns [p_1 .. p_{N-1}, q, z]; the film-split outlet appends x_m
        self.base_size = (n - 1) + 1 + self.nz
        self.size = self.base_size + (self.options.outlet == "film-split")
        # p_full = P y (end pressures are zero)
        self.P = sp.csr_matrix((np.ones(n - 1), (np.arange(1, n), np.arange(n - 1))),
                               shape=(n + 1, self.base_size))
        self.Z = sp.csr_matrix((np.ones(self.nz), (np.arange(self.nz), n + np.arange(self.nz))),
                               shape=(self.nz, self.base_size))
        # D: p_{i+1} - p_i, scaled by h_s^2/(12 dx)
        rows = np.repeat(np.arange(n), 2)
        cols = np.stack([np.arange(n), np.arange(1, n + 1)], axis=1).ravel()
        s = self.hs2 / (12.0 * self.dx)
        self.Dd = sp.csr_matrix((np.stack([-s, s], axis=1).ravel(), (rows, cols)),
                                shape=(n, n + 1))
        # second-difference operator (zero rows at the ends)
        hm, hp = self.dx[:-1], self.dx[1:]
        i = np.arange(1, n)
        self._cache: dict[tuple[float, ...], tuple[Any, ...]] = {}
        self._layer: Any = None
        if cover == "layer":
            from ._layer import LayerFlux

            self._layer = LayerFlux(n, self.dx, self.hs2, _GAUSS_XI, _GAUSS_W, self.Dd)
            if self.options.memory == "periodic" and not self.options.circumference > 2 * extent:
                raise InputError("circumference", f"the ring ({self.options.circumference:g} R) "
                                                  f"must be longer than the domain "
                                                  f"({2 * extent:g} R)")
        #: the readable reference paths instead of the fast ones (:func:`reference_paths`)
        self.reference = _REFERENCE
        #: linear solver of Newton and continuation: for the local covers their Jacobian
        #: as a band (:class:`rollnip.lubrication._banded.BandedSolver`), for the layer
        #: Krylov solves with the exact product
        #: (:class:`rollnip.lubrication._layer.LayerLinearSolver`); on the reference paths
        #: SuperLU, and the layer's dense LU
        self.linear_solver: Any = default_linear_solver
        if cover == "layer":
            from ._layer import LayerLinearSolver

            self.linear_solver = dense_linear_solver if self.reference else LayerLinearSolver()
        elif not self.reference and self.options.outlet == "submerged":
            from ._banded import BandedSolver

            self.linear_solver = BandedSolver(n, self.nz)
        self._gap_memo: tuple[tuple[float, float], tuple[np.ndarray, np.ndarray]] | None = None
        self._film_memo: tuple[Any, tuple[np.ndarray, np.ndarray, np.ndarray], Any] | None = None
        self._patterns: dict[tuple[float, ...], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.L2 = sp.csr_matrix(
            (np.concatenate([2 / (hm * (hm + hp)), -2 / (hm * hp), 2 / (hp * (hm + hp))]),
             (np.tile(i, 3), np.concatenate([i - 1, i, i + 1]))), shape=(n + 1, n + 1))
        #: the film-split outlet's rows (None: submerged)
        self.outlet = FilmSplitRows(self) if self.options.outlet == "film-split" else None

    @classmethod
    def for_nip(cls, params: NipParameters, cover: str,
                options: LubricationOptions | None = None) -> LubricationProblem:
        """The problem on the grid :func:`solve_lubrication` uses for this nip (graded for
        its half-width, :func:`nip_half_width`): build it so to resume a stored state."""
        return cls(cover, params.extent, options, scale_h0=params.h0,
                   half_width=nip_half_width(params, cover), radius_ratio=params.radius_ratio)

    # ----------------------------------------------------------------- cover
    def cover_operators(self, params: NipParameters) -> tuple[Any, Any, Any, Any]:
        """Linear cover model: d = Dp p_full + Dz z, and Gz z + Gd d = 0 (``layer``: its
        :class:`rollnip.lubrication._layer.LayerOperators` first, then None)."""
        if self.cover == "layer":
            return (self.layer_operators(params), None, None, None)
        return self._cached(params)[:4]

    def layer_material(self, params: NipParameters) -> Any:
        """The layer cover's linearised Christensen solid (``options.modes`` if given,
        else one mode from ratio and De)."""
        from ._layer import LayerMaterial

        m = self.options.modes
        if m is not None:
            return LayerMaterial.from_series(m.beta0, m.betas, m.times)
        return LayerMaterial.single(params.ratio, params.de)

    def layer_operators(self, params: NipParameters) -> Any:
        """The layer cover's dense operators for these groups (cached per groups)."""
        from ._layer import layer_operators

        key = (params.es, params.ratio, params.de, params.thickness)
        hit = self._cache.get(key)
        if hit is None:
            if len(self._cache) > 16:
                self._cache.clear()
            o = self.options
            hit = (layer_operators(self.x, params.es, params.thickness,
                                   self.layer_material(params), o.memory, o.circumference,
                                   o.shear_traction, o.surface_stretch,
                                   o.geometry == "ring"),)
            self._cache[key] = hit
        return hit[0]

    def _gaps(self, params: NipParameters) -> tuple[np.ndarray, np.ndarray]:
        """The undeformed gap at the nodes and at the Gauss points (the last one asked
        for is kept: read-only arrays)."""
        key = (params.h0, params.radius_ratio)
        if self._gap_memo is None or self._gap_memo[0] != key:
            shape = self.options.gap_shape
            gaps = (rigid_gap(self.x, params.h0, params.radius_ratio, shape),
                    rigid_gap(self.xg, params.h0, params.radius_ratio, shape))
            for g in gaps:
                g.setflags(write=False)
            self._gap_memo = (key, gaps)
        return self._gap_memo[1]

    def _cached(self, params: NipParameters) -> tuple[Any, ...]:
        """The cover operators and the constant parts of the Jacobian, per cover groups."""
        key = (params.es, params.ratio, params.de, params.thickness)
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        if len(self._cache) > 64:
            self._cache.clear()
        n = self.n
        if self.cover == "rigid":
            dp = sp.csr_matrix((n + 1, n + 1))
        elif self.cover in ("spring", "sls"):
            dp = params.es * sp.identity(n + 1, format="csr")
        else:  # thin-layer
            dp = (-(params.thickness**3) * params.es / 3.0) * self.L2
        if self.cover != "sls":
            dz: Any = sp.csr_matrix((n + 1, 0))
            gz: Any = sp.csr_matrix((0, 0))
            gd: Any = sp.csr_matrix((0, n + 1))
        else:
            dz = params.ratio * sp.identity(n + 1, format="csr")
            r = self.dx / params.de
            a = np.exp(-r)
            w = np.where(r > 1e-8, -np.expm1(-r) / np.maximum(r, 1e-300), 1.0 - 0.5 * r)
            i = np.arange(n)
            gz = sp.csr_matrix((np.concatenate([np.ones(n + 1), -a]),
                                (np.concatenate([np.arange(n + 1), i + 1]),
                                 np.concatenate([np.arange(n + 1), i]))), shape=(n + 1, n + 1))
            gd = sp.csr_matrix((np.concatenate([-(w - a), -(1.0 - w)]),
                                (np.concatenate([i + 1, i + 1]), np.concatenate([i, i + 1]))),
                               shape=(n + 1, n + 1))
        dd_dy = sp.csr_matrix(dp @ self.P + (dz @ self.Z if self.nz else 0))
        left, right = dd_dy[:-1].tocoo(), dd_dy[1:].tocoo()
        const = (self.Dd @ self.P).tocoo()
        bottom = sp.csr_matrix(gz @ self.Z + gd @ dd_dy).tocoo() if self.nz else None
        hit = (dp, dz, gz, gd, dd_dy, left, right, const, bottom)
        self._cache[key] = hit
        return hit

    # ------------------------------------------------------------- unknowns
    def split(self, y: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
        n = self.n
        p = np.zeros(n + 1)
        p[1:n] = y[: n - 1]
        return p, float(y[n - 1]), y[n:self.base_size]

    def deflection_operator(self, params: NipParameters) -> Any:
        """d(deflection at the nodes)/d(submerged unknowns), (N + 1, base_size), sparse
        (a local cover's: d is linear in p and z)."""
        return self._cached(params)[4]

    def deflection(self, y: np.ndarray, params: NipParameters,
                   ops: tuple[Any, Any, Any, Any] | None = None) -> np.ndarray:
        """d = Dp p + Dz z at the nodes (rigid: 0; spring, sls: Es p + ratio z from the
        groups)."""
        if self.cover == "rigid":
            return np.zeros(self.n + 1)
        dp, dz, _, _ = ops or self.cover_operators(params)
        if self._layer is not None:
            return np.asarray(self._layer.deflection(y, self._gaps(params)[0], dp,
                                                     params.speed_ratio))
        p, _, z = self.split(y)
        if self.cover == "spring":  # Dp = Es I (and Dz = ratio I for sls)
            return params.es * p
        if self.cover == "sls":
            return params.es * p + params.ratio * z
        return np.asarray(dp @ p + (dz @ z if self.nz else 0.0))

    def film(self, y: np.ndarray, params: NipParameters,
             ops: tuple[Any, Any, Any, Any] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Film thickness at the nodes and at the Gauss points (cell, point)."""
        _, h_nodes, h_gauss = self._deflected_film(y, params, ops)
        return h_nodes, h_gauss

    def _deflected_film(self, y: np.ndarray, params: NipParameters,
                        ops: tuple[Any, Any, Any, Any] | None = None
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(deflection, film at the nodes, film at the Gauss points), kept for the last
        state asked (Newton asks for the admissibility, the residual and the Jacobian at
        the same point)."""
        ops = ops or self.cover_operators(params)
        key = (y.tobytes(), params, id(ops[0]))
        if self._film_memo is not None and self._film_memo[0] == key:
            return self._film_memo[1]
        d = self.deflection(y, params, ops)
        g_nodes, g_gauss = self._gaps(params)
        dg = d[:-1, None] * (1.0 - _GAUSS_XI) + d[1:, None] * _GAUSS_XI
        out = (d, g_nodes + d, g_gauss + dg)
        self._film_memo = (key, out, ops)  # (holding ops: its id is not reused while kept)
        return out

    def admissible(self, params: NipParameters) -> Any:
        ops = self.cover_operators(params)
        if self._layer is not None:
            layer, gaps = self._layer, self._gaps(params)
            return lambda y: layer.admissible(y, *gaps, ops[0], params.speed_ratio)

        def ok(y: np.ndarray) -> bool:
            if self.outlet is not None and not self.outlet.admissible(y):
                return False
            h_nodes, h_gauss = self.film(y, params, ops)
            return bool(np.all(h_nodes > 0.0) and np.all(h_gauss > 0.0))

        return ok

    # ------------------------------------------------------------ equations
    def residual(self, y: np.ndarray, params: NipParameters) -> np.ndarray:
        if self._layer is not None:
            return self._layer.residual(y, *self._gaps(params), self.layer_operators(params),
                                        params.speed_ratio)
        ops = self.cover_operators(params)
        p, q, z = self.split(y)
        d, _, hg = self._deflected_film(y, params, ops)
        u = 0.5 * (1.0 + params.speed_ratio)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / hg
            integral = (self.hs2[:, None] * _GAUSS_W * (u * inv**2 - q * inv**3)).sum(axis=1)
        flux = np.asarray(self.Dd @ p - integral)
        rest = np.asarray(ops[2] @ z + ops[3] @ d) if self.nz else np.zeros(0)
        if self.outlet is not None:
            return self.outlet.residual(flux, rest, y, params)
        return flux if not self.nz else np.concatenate([flux, rest])

    def _film_sensitivities(self, y: np.ndarray, params: NipParameters,
                            ops: tuple[Any, ...]) -> tuple[np.ndarray, np.ndarray]:
        """d(flux rows)/dq, and d(flux rows)/d(film) at the Gauss points (cell, point)."""
        _, q, _ = self.split(y)
        _, hg = self.film(y, params, ops)
        u = 0.5 * (1.0 + params.speed_ratio)
        inv = 1.0 / hg
        dfdh = self.hs2[:, None] * _GAUSS_W * (2.0 * u * inv**3 - 3.0 * q * inv**4)
        dq = (self.hs2[:, None] * _GAUSS_W * inv**3).sum(axis=1)
        return dq, dfdh

    def jacobian(self, y: np.ndarray, params: NipParameters) -> Any:
        """The exact Jacobian: sparse (CSC), dense for the ``layer`` cover."""
        if self._layer is not None:
            return self._layer.jacobian(y, *self._gaps(params), self.layer_operators(params),
                                        params.speed_ratio)
        cached = self._cached(params)
        dq, dfdh = self._film_sensitivities(y, params, cached[:4])
        wl = (dfdh * (1.0 - _GAUSS_XI)).sum(axis=1)
        wr = (dfdh * _GAUSS_XI).sum(axis=1)
        shape = (self.base_size, self.base_size)
        if self.outlet is not None:
            return self.outlet.jacobian(
                sp.csc_matrix(self._jacobian_triplets(cached, dq, wl, wr), shape=shape),
                y, params)
        if self.reference:
            return sp.csc_matrix(self._jacobian_triplets(cached, dq, wl, wr), shape=shape)
        # fast path: the same triplets summed into the CSC structure found once
        data, *_ = self._jacobian_triplets(cached, dq, wl, wr, values_only=True)
        inverse, indices, indptr = self._jacobian_pattern(params, cached)
        return sp.csc_matrix((np.bincount(inverse, weights=data, minlength=indices.size),
                              indices, indptr), shape=shape)

    def _jacobian_triplets(self, cached: tuple[Any, ...], dq: np.ndarray, wl: np.ndarray,
                           wr: np.ndarray, values_only: bool = False
                           ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray] | None]:
        """(values, (rows, columns)) of the Jacobian of a local cover: the constant pressure
        differences, the film's dependence on the deflection at the two ends of each cell
        (the cover operators' rows scaled by wl and wr), the q column and the cover's own
        rows (duplicates are summed)."""
        *_, left, right, const, bottom = cached
        n = self.n
        data = [const.data, wl[left.row] * left.data, wr[right.row] * right.data, dq]
        if bottom is not None:
            data.append(bottom.data)
        if values_only:
            return np.concatenate(data), None
        rows = [const.row, left.row, right.row, np.arange(n)]
        cols = [const.col, left.col, right.col, np.full(n, n - 1)]
        if bottom is not None:
            rows.append(n + bottom.row)
            cols.append(bottom.col)
        return np.concatenate(data), (np.concatenate(rows), np.concatenate(cols))

    def _jacobian_pattern(self, params: NipParameters, cached: tuple[Any, ...]
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The CSC structure of the local cover's Jacobian (indices, indptr) and, for each
        triplet of :meth:`_jacobian_triplets`, its entry in it (built once per groups)."""
        key = (params.es, params.ratio, params.de, params.thickness)
        hit = self._patterns.get(key)
        if hit is None:
            if len(self._patterns) > 64:
                self._patterns.clear()
            n = self.n
            _, where = self._jacobian_triplets(cached, np.zeros(n), np.zeros(n), np.zeros(n))
            assert where is not None
            rows, cols = where
            size = self.base_size
            entries, inverse = np.unique(cols.astype(np.int64) * size + rows,
                                         return_inverse=True)
            indices = (entries % size).astype(np.int32)
            indptr = np.searchsorted(entries // size, np.arange(size + 1)).astype(np.int32)
            hit = self._patterns[key] = (inverse.ravel(), indices, indptr)
        return hit

    def newton_jacobian(self, y: np.ndarray, params: NipParameters) -> Any:
        """The Jacobian as Newton and the continuation take it with
        :attr:`linear_solver`: the ``layer`` cover's as an operator
        (:class:`rollnip.lubrication._layer.LayerJacobian`: exact products, the dense
        matrix only where asked for), else :meth:`jacobian`."""
        if self._layer is not None and not self.reference:
            return self._layer.jacobian_operator(y, *self._gaps(params),
                                                 self.layer_operators(params),
                                                 params.speed_ratio)
        return self.jacobian(y, params)

    def d_residual_d_h0(self, y: np.ndarray, params: NipParameters) -> np.ndarray:
        if self._layer is not None:
            return self._layer.d_residual_d_h0(y, *self._gaps(params),
                                               self.layer_operators(params), params.speed_ratio)
        ops = self.cover_operators(params)
        _, dfdh = self._film_sensitivities(y, params, ops)
        col = 2.0 * dfdh.sum(axis=1)  # dh/dH0 = 2 at every point
        if self.outlet is not None:
            col_m = self.outlet.d_residual_d_h0(col, y, params)
            return np.concatenate([col_m[:self.n], np.zeros(self.nz), col_m[-1:]])
        return np.concatenate([col, np.zeros(self.nz)])

    def d_residual_d(self, name: str, y: np.ndarray, params: NipParameters) -> np.ndarray:
        """Derivative of the residual with respect to one group (exact for h0, else
        central differences on the cheap residual)."""
        if name == "h0":
            return self.d_residual_d_h0(y, params)
        v = getattr(params, name)
        eps = 1e-6 * max(abs(v), 1e-12) if name != "speed_ratio" else 1e-6
        rp = self.residual(y, params.replace(**{name: v + eps}))
        rm = self.residual(y, params.replace(**{name: max(v - eps, 0.0)}))
        return (rp - rm) / (v + eps - max(v - eps, 0.0))

    # -------------------------------------------------------------- guesses
    def rigid_state(self, params: NipParameters) -> np.ndarray:
        """Exact discrete rigid-roll solution at a positive gap (the equations are linear),
        with the cover's internal variables completed from it."""
        if params.h0 <= 0.0:
            raise InputError("h0", "rigid rolls need a positive gap (H0/R > 0)")
        rigid = LubricationProblem("rigid", self.extent,
                                   replace(self.options, grading=self.grading,
                                           outlet="submerged"),
                                   scale_h0=self.scale_h0, half_width=self.half_width,
                                   radius_ratio=self.radius_ratio)
        zero = np.zeros(rigid.size)
        rigid_params = params.replace(es=0.0)
        y_rigid = -default_linear_solver(rigid.jacobian(zero, rigid_params),
                                         rigid.residual(zero, rigid_params))
        y = np.zeros(self.size)
        y[: rigid.size] = y_rigid
        if self._layer is not None:
            return self._plain_layer_state(y, params)
        return self._with_meniscus(self._complete_internal(y, params), params)

    def _with_meniscus(self, y: np.ndarray, params: NipParameters) -> np.ndarray:
        """A submerged-like state with the film-split meniscus guessed where its film
        separates (:meth:`FilmSplitRows.meniscus_guess`); ``y`` itself if submerged."""
        if self.outlet is None:
            return y
        out = y.copy()
        out[-1] = self.outlet.meniscus_guess(y[: self.base_size], params)
        return out

    def _plain_layer_state(self, y: np.ndarray, params: NipParameters) -> np.ndarray:
        """Layer cover with its first-order corrections: the plain pressure-loaded layer's
        solution from ``y`` (same unknowns), where the corrections are evaluated on a
        film they were derived for (at the rigid pressure the shear traction,
        ~6 (q - U h)/h^2, is far from small); ``y`` if that does not converge."""
        o = self.options
        if not (o.shear_traction or o.surface_stretch) or params.es == 0.0:
            return y
        plain = LubricationProblem("layer", self.extent,
                                   replace(o, grading=self.grading, shear_traction=False,
                                           surface_stretch=False),
                                   scale_h0=self.scale_h0, half_width=self.half_width,
                                   radius_ratio=self.radius_ratio)
        res = solve_state(plain, params, y)
        return res.x if res.converged and self.admissible(params)(res.x) else y

    def _complete_internal(self, y: np.ndarray, params: NipParameters) -> np.ndarray:
        """Given p and q, solve the cover's own linear equations for z."""
        if not self.nz:
            return y
        dp, dz, gz, gd = self.cover_operators(params)
        p, _, _ = self.split(y)
        # (Gz + Gd Dz) z = -Gd Dp p
        z = sp.linalg.spsolve(sp.csc_matrix(gz + gd @ dz), -(gd @ (dp @ p)))
        out = y.copy()
        out[self.n:self.base_size] = z
        return out

    def indentation_state(self, params: NipParameters, film_factor: float = 1.0) -> np.ndarray:
        """Starting state for a stiff Winkler cover (``spring``, ``sls``) pressed onto the
        other roll: the film is nearly uniform, h_c, wherever the undeformed gap is below
        it and the undeformed gap elsewhere (h = h_c (1 + log(1 + exp(g/h_c - 1))), g the
        undeformed gap), the deflection d = h - g, and the pressure the one that gives d
        (spring: d / Es; sls: (d - ratio dh) / Es with dh from the dashpot), q = U h_c.

        h_c = film_factor times :func:`contact_film` (the measured film to 1-20% for
        Es = 1e-9 .. 1e-4 at H0/R = -2e-3). Newton from here converges in 7-11 iterations
        where the continuation from a nearly rigid cover took thousands of steps (a stiff
        cover's pressures are ~ -H0/Es).
        """
        if self.cover not in ("spring", "sls") or not params.es > 0.0:
            raise InputError("cover", "the indentation start is for spring and sls covers "
                                      "with Es > 0")
        u = 0.5 * (1.0 + params.speed_ratio)
        h0 = params.h0
        hc = film_factor * contact_film(params)[0]
        g = rigid_gap(self.x, h0, params.radius_ratio, self.options.gap_shape)
        h = hc * (1.0 + np.logaddexp(0.0, g / hc - 1.0))
        d = h - g
        n = self.n
        y = np.zeros(self.size)
        if self.cover == "sls":
            _, _, gz, gd = self.cover_operators(params)
            z = np.asarray(sp.linalg.spsolve(sp.csc_matrix(gz), -(gd @ d)))
            p = (d - params.ratio * z) / params.es
            y[n:self.base_size] = z
        else:
            p = d / params.es
        y[: n - 1] = p[1:n]
        y[n - 1] = u * hc
        return self._with_meniscus(y, params)

    # -------------------------------------------------------------- results
    def _ambient_beyond_meniscus(self, y: np.ndarray, p: np.ndarray,
                                 ops: tuple[Any, Any, Any, Any]) -> np.ndarray:
        """The state with the pressures ``p`` (ambient beyond the meniscus) and, for sls,
        the dashpot's state under that load (``Gz z + Gd (Dp p + Dz z) = 0``): the cover's
        deflection to report (upstream of the meniscus it is the solved one: the covers'
        equations march downstream)."""
        n = self.n
        out = np.array(y, dtype=float)
        out[: n - 1] = p[1:n]
        if self.cover == "sls":
            dp, dz, gz, gd = ops
            out[n:self.base_size] = np.asarray(sp.linalg.spsolve(
                sp.csc_matrix(gz + gd @ dz), -(gd @ (dp @ p))))
        return out

    def result(self, y: np.ndarray, params: NipParameters, newton_result: NewtonResult
               ) -> LubricationResult:
        ops = self.cover_operators(params)
        p, q, _ = self.split(y)
        p_meniscus = 0.0
        shown = y
        if self.outlet is not None and math.isfinite(params.ca):
            # the nodes beyond the meniscus hold its pressure p_m (:mod:`._outlet`); the
            # liquid there is the films at ambient pressure, which the cover then carries
            p_meniscus = float(p[-2]) if p.size > 2 else 0.0
            p = np.where(self.x > y[-1], 0.0, p)
            shown = self._ambient_beyond_meniscus(y, p, ops)
        d = self.deflection(shown, params, ops)
        h_nodes, h_gauss = self.film(shown, params, ops)
        k = int(np.argmax(p))
        x_pk, p_pk = parabolic_peak(self.x, p, k)
        kg = np.unravel_index(int(np.argmin(h_gauss)), h_gauss.shape)
        if h_nodes.min() <= h_gauss[kg]:
            kn = int(np.argmin(h_nodes))
            h_min, x_h_min = float(h_nodes[kn]), float(self.x[kn])
        else:
            h_min, x_h_min = float(h_gauss[kg]), float(self.xg[kg])
        load = float(np.sum(0.5 * (p[1:] + p[:-1]) * self.dx))
        x_pm, p_pm = parabolic_peak(self.x, -p, int(np.argmin(p)))
        outlet: dict[str, float | None] = {"film_a": None, "film_b": None, "x_meniscus": None}
        if self.outlet is not None:
            film_a, film_b = films(q, params.speed_ratio, params.ca)
            outlet = {"film_a": film_a, "film_b": film_b, "x_meniscus": float(y[-1])}
            # Reynolds' condition has no sub-ambient loop: p >= 0 up to the meniscus (the
            # parabola through the nodes around it dips below; round-off at 1e-12 p_max)
            if float(p.min()) >= -1e-12 * float(np.abs(p).max()):
                x_pm, p_pm = float(y[-1]), 0.0
            if -p_meniscus > p_pm:  # a finite Ca: the smallest pressure at the meniscus
                x_pm, p_pm = float(y[-1]), -p_meniscus
        return LubricationResult(params=params, cover=self.cover, x=self.x.copy(), p=p, h=h_nodes,
                                 d=d, q_star=0.5 * q, load=load, p_max=p_pk, x_p_max=x_pk,
                                 h_min=h_min, x_h_min=x_h_min, newton=newton_result,
                                 state=y.copy(), p_min=-p_pm if p_pm else 0.0, x_p_min=x_pm,
                                 **outlet)


def check_cover_can_absorb(params: NipParameters, cover: str) -> None:
    """An interference the cover cannot take: its surface would reach the core."""
    if cover == "rigid":
        if params.h0 <= 0.0:
            raise InputError("h0", f"rigid rolls cannot interfere: H0/R = {params.h0:g} "
                                   "must be > 0 (choose a deformable cover)")
        return
    if params.es == 0.0 and params.h0 <= 0.0:
        raise InputError("es", "a cover with Es = 0 is rigid and cannot take an interference "
                               f"(H0/R = {params.h0:g})")
    if -2.0 * params.h0 >= params.thickness:
        raise InputError("h0", f"the interference 2 H0/R = {-2 * params.h0:g} is not less than "
                               f"the cover thickness L/R = {params.thickness:g}: the cover would "
                               "pass through the core")


def check_result_is_physical(res: LubricationResult) -> None:
    """Refuse a solution the model cannot stand behind (raises, naming the cause)."""
    if not res.resolved:
        alternation, size = res.deflection_oscillation
        raise ConvergenceError(
            f"{res.cover} cover at H0/R = {res.params.h0:g}, Es = {res.params.es:g}: the cover "
            f"deflection oscillates from node to node (sign of d'' alternates at "
            f"{alternation:.0%} of the loaded nodes, size {size:.2g} of max |d|), so q* is not "
            f"trustworthy; the thin-layer softness is {thin_layer_softness(res.params):.2g} "
            f"here and the model has smooth solutions below ~{THIN_LAYER_SOFTNESS_ONSET:g} "
            "(see rollnip.thin_layer_softness; docs/architecture.md, 'thin-layer folds'); "
            "use the 2D model (--model fem) or the spring/sls covers", res.params.h0)
    if res.cover != "rigid" and float(np.max(res.d)) >= res.params.thickness:
        raise InputError("es", f"the cover deflection {float(np.max(res.d)):.3g} R reaches the "
                               f"cover thickness L/R = {res.params.thickness:g}: under this "
                               f"nip's pressure a cover this soft (Es = {res.params.es:g}) would "
                               "pass through its core; give a smaller es or a larger thickness")
    x_m = res.x_meniscus
    if x_m is not None and x_m > res.x[-1 - MENISCUS_END_CELLS]:
        raise InputError(
            "extent", f"the film-split meniscus of the {res.cover} cover at H0/R = "
                      f"{res.params.h0:g} lies at x = {x_m:.3g} R, in the last "
                      f"{MENISCUS_END_CELLS} cells before X = {res.params.extent:g}: give a "
                      f"larger extent")
    if x_m is not None and x_m <= res.x_h_min:
        raise ConvergenceError(
            f"{res.cover} cover at H0/R = {res.params.h0:g}: the film-split meniscus at x = "
            f"{x_m:.3g} R lies upstream of the thinnest film ({res.x_h_min:.3g} R): no "
            "separating flow", res.params.h0)


#: a film-split meniscus this many cells from the domain's end is refused
MENISCUS_END_CELLS = 4


def solve_state(problem: LubricationProblem, params: NipParameters, y0: np.ndarray
                ) -> NewtonResult:
    """Newton on the problem at fixed groups from ``y0``."""
    return newton(lambda y: problem.residual(y, params),
                  lambda y: problem.newton_jacobian(y, params), y0, problem.options.newton,
                  admissible=problem.admissible(params), linear_solver=problem.linear_solver)


def dense_linear_solver(jac: Any, rhs: np.ndarray) -> np.ndarray:
    """LAPACK LU for a dense (or densely filled sparse) matrix: the layer cover's
    Jacobian on the reference path, and the bordered systems continuation builds from
    it."""
    from ._layer import dense_lu_solve

    return dense_lu_solve(jac, rhs)


def solve_direct(params: NipParameters, cover: str, options: LubricationOptions | None = None,
                 guess: LubricationResult | None = None) -> LubricationResult | None:
    """Newton from ``guess`` (if it fits), else from the rigid solution at a positive gap,
    else (spring, sls) from the indentation state of a stiff cover
    (:meth:`LubricationProblem.indentation_state`, film factors 1 and 2); None where
    Newton converges from none of them (:func:`rollnip.lubrication.solve_lubrication`
    then continues from a nearly rigid cover). Refuses what the model cannot represent
    first (:func:`check_cover_can_absorb`, :func:`check_model_range`)."""
    check_cover_can_absorb(params, cover)
    check_model_range(params, cover, options)
    problem = LubricationProblem.for_nip(params, cover, options)
    starts = []
    if guess is not None and guess.state.size == problem.size:
        starts.append(lambda: guess.state)
    if problem.outlet is not None:  # from the submerged nip, the meniscus at its p_min
        submerged = solve_direct(params, cover, replace(problem.options, outlet="submerged"))
        if submerged is not None and np.array_equal(submerged.x, problem.x):
            sub = submerged
            starts.append(lambda: np.append(sub.state, sub.x_p_min))
    if params.h0 > 0.0:
        starts.append(lambda: problem.rigid_state(params))
    if cover in ("spring", "sls") and params.es > 0.0:
        starts += [lambda: problem.indentation_state(params, 1.0),
                   lambda: problem.indentation_state(params, 2.0)]
    for start in starts:
        res = solve_state(problem, params, start())
        if res.converged:
            out = problem.result(res.x, params, res)
            check_result_is_physical(out)
            return out
    return None
