"""The film-splitting outlet of the lubrication models: Reynolds' separation condition.

Downstream of the nip of a forward roll coater the liquid leaves at a meniscus that
splits it into two films, one on each roll. At large capillary number Ca = mu V_B /
sigma the meniscus sits where the lubrication flow separates (Reynolds' condition, the
Swift-Stieber condition of journal bearings):

    p(x_m) = 0  and  dp/dx(x_m) = 0,   so   q = U h(x_m),   U = (1 + S)/2,

on the liquid side, with the meniscus position x_m an unknown; downstream of it the
rolls carry the films at ambient pressure (p = 0 on the cover). For rigid rolls with a
parabolic gap h = 2 H0 + x^2 far from the inlet this gives the classical q = 1.2257 (2
H0) U, x_m = 0.4751 sqrt(2 H0 R). The two films, far downstream, carry the flux at
their rolls' speeds, S film_a + film_b = q (lengths in R, speeds in V_B); their ratio is
the asymptotic result film_a / film_b = S^0.65 of Coyle, Macosko & Scriven (J. Fluid
Mech. 171, 1986; H0/R < 1e-3, Ca > 0.1), so S = 1 gives equal films.

At a finite capillary number the meniscus is Ruschak's (J. Fluid Mech. 119,
1982): a circle of radius r between the two films, each of the Landau-Levich thickness t
= 1.3375 Ca_roll^(2/3) r, the liquid there at -1/(Ca r) (:func:`meniscus_model`), so ``q
= K h(x_m)`` and ``p(x_m) = -P / h(x_m)``; every node beyond the meniscus holds that
pressure (the last cell's equation ends at p(+X) = p_m, docs/physics.md 2.7).

Discretisation, on the model's fixed grid: x_m lies in cell k, at the fraction
``sigma = (x_m - x_k)/dx_k``. Every cell keeps its equation ``p_{i+1} - p_i = int 12 (U
h^-2 - q h^-3) dx`` with the integral cut at x_m: whole before cell k, from x_k to x_m in
cell k (3-point Gauss on the cut part, the deflection linear over the whole cell), none
after it. So the pressure is constant from x_m on, equal to its value p = 0 at x = +X,
which is p(x_m) = 0; one more row is the separation condition ``q - U h(x_m) = 0``. The
unknown vector is the submerged one with x_m appended. The equations are continuous in
x_m (a cell's cut integral runs from nothing to the whole cell as x_m crosses it) and
their Jacobian is exact. The cover's own rows (sls) are unchanged: its dashpot runs on
under the films.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.sparse as sp

from .._errors import InputError

if TYPE_CHECKING:
    from .._params import NipParameters
    from ._reynolds import LubricationProblem

OUTLETS: tuple[str, ...] = ("submerged", "film-split")
#: the covers the film-split outlet takes (the thin layer's p'' and the exact layer's
#: non-local operators do not take the pressure's kink at the meniscus yet)
FILM_SPLIT_COVERS: tuple[str, ...] = ("rigid", "spring", "sls")
#: Coyle, Macosko & Scriven (1986): film_a / film_b = S^SPLIT_EXPONENT
SPLIT_EXPONENT = 0.65
#: Landau & Levich (1942), Bretherton (1961): the film a meniscus of radius r leaves on a
#: wall withdrawn at capillary number Ca is t = LANDAU_LEVICH Ca^(2/3) r (0.643 3^(2/3))
LANDAU_LEVICH = 1.3375
#: the covers the finite-Ca meniscus takes (the nodes beyond the meniscus hold its
#: pressure; the local covers' equations march downstream, so that load changes nothing
#: upstream, and the reported deflection is recomputed with the ambient pressure there)
FINITE_CA_COVERS: tuple[str, ...] = ("rigid", "spring", "sls")


def meniscus_model(ca: float, speed_ratio: float) -> tuple[float, float, float, float]:
    """The meniscus at capillary number ``ca`` = mu V_B / sigma, speed ratio S: ``(K, P,
    c_a, c_b)`` with ``q = K h_m`` (the flux through a meniscus across the gap h_m),
    ``p_m = -P / h_m`` its pressure, ``c`` the films' t / r on roll A and roll B.

    Ruschak's meniscus (1982) with the Landau-Levich film: a circular meniscus of radius r
    spans the gap between the two films, ``h_m = 2 r + t_a + t_b``, each film ``t =
    LANDAU_LEVICH Ca_roll^(2/3) r`` (``Ca_roll`` on that roll's speed), the liquid at
    ``-sigma / r``. Reynolds' separation (``Ca = inf``): ``K = (1 + S)/2``, ``P = 0``.

    >>> k, p, c_a, c_b = meniscus_model(0.1, 1.0)
    >>> round(k, 4), round(p, 2)  # q = 0.2237 h_m, p_m = -25.76 / h_m (mu V_B / R)
    (0.2237, 25.76)
    """
    if math.isinf(ca):
        return 0.5 * (1.0 + speed_ratio), 0.0, math.inf, math.inf
    c_a = LANDAU_LEVICH * (speed_ratio * ca) ** (2.0 / 3.0)
    c_b = LANDAU_LEVICH * ca ** (2.0 / 3.0)
    span = 2.0 + c_a + c_b  # h_m / r
    return (speed_ratio * c_a + c_b) / span, span / ca, c_a, c_b


def check_outlet(outlet: str, cover: str) -> None:
    if outlet not in OUTLETS:
        raise InputError("outlet", f"one of {', '.join(OUTLETS)}, got {outlet!r}")
    if outlet == "film-split" and cover not in FILM_SPLIT_COVERS:
        raise InputError("outlet", f"the lubrication film-split outlet takes the "
                                   f"{', '.join(FILM_SPLIT_COVERS)} covers, not {cover!r}")


def films(q: float, speed_ratio: float, ca: float = math.inf) -> tuple[float, float]:
    """(film_a, film_b) far downstream, S film_a + film_b = q: split S^0.65 at Ca = inf,
    else as the meniscus model's Landau-Levich films (:func:`meniscus_model`)."""
    s = speed_ratio
    if math.isinf(ca):
        film_b = q / (1.0 + s ** (1.0 + SPLIT_EXPONENT))
        return s**SPLIT_EXPONENT * film_b, film_b
    _, _, c_a, c_b = meniscus_model(ca, s)
    r = q / (s * c_a + c_b)
    return c_a * r, c_b * r


class FilmSplitRows:
    """The film-split rows of one :class:`LubricationProblem` (its grid and cover)."""

    def __init__(self, problem: LubricationProblem) -> None:
        from ._reynolds import _GAUSS_W, _GAUSS_XI  # the cell equations' 3-point rule

        self.xi, self.w = _GAUSS_XI, _GAUSS_W
        self.problem = problem
        n = problem.n
        self.n = n
        self.base_size = problem.size - 1
        self.DdP = sp.csr_matrix(problem.Dd @ problem.P)
        #: the last cell's row scale (its p(+X) coefficient)
        self.last_scale = float(problem.hs2[n - 1] / (12.0 * problem.dx[n - 1]))
        # the separation row's fixed scale: the reference film of the grid's nip
        self.h_ref = float(np.sqrt(problem.hs2.min()))

    # ------------------------------------------------------------ geometry
    def cell(self, x_m: float) -> tuple[int, float]:
        """(k, sigma): the cell holding x_m and its fraction of it."""
        x = self.problem.x
        k = int(np.clip(np.searchsorted(x, x_m, side="right") - 1, 0, self.n - 1))
        return k, float((x_m - x[k]) / (x[k + 1] - x[k]))

    def gap(self, x: np.ndarray, params: NipParameters) -> tuple[np.ndarray, np.ndarray]:
        """The undeformed gap and its slope at x (complex step: exact to round-off)."""
        from ._reynolds import rigid_gap

        shape = self.problem.options.gap_shape
        step = 1e-30
        g = rigid_gap(np.asarray(x, dtype=complex) + 1j * step, params.h0,
                      params.radius_ratio, shape)
        return g.real, g.imag / step

    def _cut(self, y: np.ndarray, params: NipParameters) -> dict[str, Any]:
        """Everything the cut cell and the separation row need at state y."""
        prob = self.problem
        yb, x_m = y[:-1], float(y[-1])
        k, sigma = self.cell(x_m)
        dx = float(prob.dx[k])
        d = prob.deflection(yb, params)
        dk, dk1 = float(d[k]), float(d[k + 1])
        t = sigma * self.xi  # positions in the cell of the cut cell's Gauss points
        xg = prob.x[k] + dx * t
        g, dg = self.gap(np.concatenate([xg, [x_m]]), params)
        h = g + dk * (1.0 - np.concatenate([t, [sigma]])) + dk1 * np.concatenate([t, [sigma]])
        slope = dg + (dk1 - dk) / dx  # dh/dx at the points (d linear over the cell)
        kk, pp, _, _ = meniscus_model(params.ca, params.speed_ratio)
        return {"k": k, "sigma": sigma, "dx": dx, "t": t, "h": h[:3], "h_m": h[3],
                "slope": slope[:3], "slope_m": slope[3], "q": float(yb[self.n - 1]),
                "u": 0.5 * (1.0 + params.speed_ratio), "yb": yb, "K": kk, "P": pp}

    # ------------------------------------------------------------ equations
    def residual(self, base_flux: np.ndarray, rest: np.ndarray, y: np.ndarray,
                 params: NipParameters) -> np.ndarray:
        """The film-split residual from the submerged one's flux rows and cover rows."""
        c = self._cut(y, params)
        k, q, u, h = c["k"], c["q"], c["u"], c["h"]
        prob = self.problem
        flux = base_flux.copy()
        p_diff = self.DdP @ c["yb"]
        flux[k + 1:] = p_diff[k + 1:]
        integral = prob.hs2[k] * c["sigma"] * float(np.sum(self.w * (u / h**2 - q / h**3)))
        flux[k] = p_diff[k] - integral
        # beyond the meniscus every node holds its pressure p_m (the ambient line of a
        # finite Ca, so the profile is continuous as x_m crosses a node): p(+X) = p_m
        flux[self.n - 1] += self.last_scale * (-c["P"] / c["h_m"])
        separation = (q - c["K"] * c["h_m"]) / self.h_ref
        return np.concatenate([flux, rest, [separation]])

    def jacobian(self, base: Any, y: np.ndarray, params: NipParameters) -> Any:
        """The exact film-split Jacobian from the submerged one (flux and cover rows)."""
        c = self._cut(y, params)
        prob = self.problem
        n, k, q, u, h, sigma, t = self.n, c["k"], c["q"], c["u"], c["h"], c["sigma"], c["t"]
        dd_dy = prob.deflection_operator(params)  # (n + 1, base_size)
        base = sp.csr_matrix(base)
        head = base[:k]
        tail = self.DdP[k + 1:]
        cover_rows = base[n:]
        # cut cell row k
        f = u / h**2 - q / h**3
        f_h = -2.0 * u / h**3 + 3.0 * q / h**4
        hs2 = prob.hs2[k]
        dI_dq = hs2 * sigma * float(np.sum(self.w * (-1.0 / h**3)))
        dI_ddk = hs2 * sigma * float(np.sum(self.w * f_h * (1.0 - t)))
        dI_ddk1 = hs2 * sigma * float(np.sum(self.w * f_h * t))
        dh_dxm = (c["slope"] * self.xi)  # d h(xi_g)/d x_m: the points move with x_m
        dI_dxm = hs2 * float(np.sum(self.w * (f / c["dx"] + sigma * f_h * dh_dxm)))
        row_k = sp.lil_matrix(self.DdP[k] - dI_ddk * dd_dy[k] - dI_ddk1 * dd_dy[k + 1])
        row_k[0, n - 1] += -dI_dq
        # separation row
        hr, kk = self.h_ref, c["K"]
        row_m = (-kk * (1.0 - sigma) / hr) * dd_dy[k] + (-kk * sigma / hr) * dd_dy[k + 1]
        row_m = sp.lil_matrix(row_m)
        row_m[0, n - 1] += 1.0 / hr
        body = sp.vstack([head, sp.csr_matrix(row_k), tail, cover_rows, sp.csr_matrix(row_m)])
        if c["P"] and self.problem.cover != "rigid":
            # p(+X) = p_m = -P/h_m, h_m through the deflection at the cut cell's nodes
            coef = self.last_scale * c["P"] / c["h_m"] ** 2
            last = sp.coo_matrix(coef * ((1.0 - sigma) * dd_dy[k] + sigma * dd_dy[k + 1]))
            body = sp.csr_matrix(body) + sp.csr_matrix(
                (last.data, (np.full(last.nnz, n - 1), last.col)), shape=body.shape)
        col = np.zeros(body.shape[0])
        col[k] = -dI_dxm
        col[n - 1] += self.last_scale * c["P"] / c["h_m"] ** 2 * c["slope_m"]  # p_m's
        col[-1] = -kk * c["slope_m"] / hr
        return sp.hstack([body, sp.csr_matrix(col[:, None])]).tocsc()

    def d_residual_d_h0(self, base_col: np.ndarray, y: np.ndarray,
                        params: NipParameters) -> np.ndarray:
        """dF/dH0 (the gap moves by 2 dH0 everywhere)."""
        c = self._cut(y, params)
        k, h, q, u = c["k"], c["h"], c["q"], c["u"]
        col = base_col.copy()
        col[k + 1:self.n] = 0.0
        f_h = -2.0 * u / h**3 + 3.0 * q / h**4
        col[k] = -self.problem.hs2[k] * c["sigma"] * float(np.sum(self.w * f_h)) * 2.0
        col[self.n - 1] += self.last_scale * c["P"] / c["h_m"] ** 2 * 2.0
        return np.concatenate([col, [-2.0 * c["K"] / self.h_ref]])

    def admissible(self, y: np.ndarray) -> bool:
        x = self.problem.x
        return bool(x[1] < y[-1] < x[-2])

    def meniscus_guess(self, yb: np.ndarray, params: NipParameters) -> float:
        """Where the film of state ``yb`` (without x_m) first equals q / K downstream of
        its thinnest point: the separation point of that film (for rigid rolls at a
        positive gap, 0.4751 sqrt(2 H0) there for the rigid solution's q)."""
        prob = self.problem
        h_nodes, _ = prob.film(yb, params)
        q = float(yb[self.n - 1])
        u = meniscus_model(params.ca, params.speed_ratio)[0]  # q = u h_m
        x = prob.x
        i0 = int(np.argmin(h_nodes))
        above = np.nonzero(h_nodes[i0:] >= q / u)[0]
        if above.size == 0:
            return float(0.5 * x[-2])
        i = i0 + int(above[0])
        if i == i0:
            return float(x[min(i0 + 1, x.size - 2)])
        # linear interpolation between the nodes around the crossing
        h1, h2 = h_nodes[i - 1], h_nodes[i]
        w = (q / u - h1) / (h2 - h1) if h2 != h1 else 0.5
        return float(np.clip(x[i - 1] + w * (x[i] - x[i - 1]), x[1] * 0.999 + x[2] * 0.001,
                             x[-2]))
