"""The exact bonded layer: the 2D model's cover, linearised, as a lubrication cover.

The cover is a plane-strain, incompressible layer of thickness L bonded to a rigid core
(u = 0 at its base), loaded on its surface by the liquid: a normal pressure p and (first
order correction) a shear traction tau. Its material is the 2D model's, Christensen's law
linearised: a linear viscoelastic solid with

    G(t)     = beta0 + sum_k (beta_k / 2) exp(-t / De_k)
    G*(w)    = beta0 + sum_k (beta_k / 2) i w De_k / (1 + i w De_k)

in units of beta0 + sum beta_k, so Es = mu V / ((beta0 + sum beta_k) R) is the 2D
model's elasticity number. Derivation, checks and the comparison with the 2D model:
docs/physics.md, section 2.3.1.

Flat elastic layer, unit shear modulus, loads ``e^{ikx}``, t = kL (:func:`layer_symbols`):

    inward normal displacement per pressure   Cn(k) = (sinh 2t - 2t) / (2 |k| D),
    tangential displacement per pressure      Cx(k) = -i k L^2 / D,
    inward normal displacement per shear      Ct(k) = +i k L^2 / D  (= -Cx, reciprocity),
    tangential displacement per shear         Cs(k) = (sinh 2t + 2t) / (2 |k| D),
    D = cosh 2t + 2 t^2 + 1.

The default geometry is the 2D model's annulus 1 - L <= r <= 1 (:func:`ring_symbols`,
:func:`ring_kernels`: 5.6% more compliant than the flat layer at the nip's wavenumber for
L/R = 0.05); ``geometry = "flat"`` is the flat layer. In real space the normal kernel is
-(1/2 pi) log|r| plus a continuous part, and the kernels decay like exp(-0.739 |r| / L).
The operators on the lubrication grid integrate the kernels exactly against
piecewise-linear loads (:func:`elastic_operators`).

For an incompressible solid the whole displacement field scales as 1/G, so the
viscoelastic layer in steady rolling (the rubber streams at V = 1 through a deflection
pattern fixed in space; a mode e^{ikx} is seen at the frequency k V) is the unit-modulus
elastic field ``e`` followed along the material lines by the creep response
(:func:`creep_operator`): internal variables h_k with

    G_inst d = e + sum_k (beta_k/2) h_k,   De_k dh_k/dx + h_k = d,   G_inst = beta0 + sum beta_k/2,

marched cell by cell with the exact update for d linear over a cell (as the sls dashpot),
the rubber entering relaxed (``memory = "relaxed"``) or with the memory of its last pass
round the ring (``"periodic"``). :class:`LayerFlux` holds the Reynolds equation's rows with
this cover, the shear traction and the surface stretch (first-order corrections).

Newton's linear solves (:class:`LayerLinearSolver`): FGMRES with the exact product of the
Jacobian (:class:`LayerJacobian`, O(n^2)), preconditioned by a single-precision LU of a
Jacobian met earlier and refreshed when the solves slow down, so the O(n^3) work (the shear
traction's product and the LU) is done about once per point of a branch instead of every
iteration; Newton's iterates are those of the dense LU to 1e-10 (the reference path, kept:
:func:`rollnip.lubrication._reynolds.reference_paths`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

#: the pole of 1/D nearest the real axis: t = 0.739085 i (every layer kernel decays like
#: exp(-0.739 |x| / L))
KERNEL_DECAY = 0.7390851332151607

#: memories of the viscoelastic layer
MEMORIES = ("relaxed", "periodic")

# universal kernel tables: functions of rho = r / L on [0, _RHO_MAX]
_PERIOD = 100.0      # the trapezoid rule in k has step 2 pi / _PERIOD (error ~ exp(-0.739 P))
_N_FFT = 20000       # table step _PERIOD / _N_FFT = 0.005 L
_RHO_MAX = 50.0      # beyond, every kernel is below exp(-0.739 * 50) = 9e-17 of its size
_GAUSS_N = 8


# ---------------------------------------------------------------------------- symbols
def _scaled_parts(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """For a = |t|: (sinh 2a - 2a), (sinh 2a + 2a), 1 and D = cosh 2a + 2a^2 + 1, all
    times exp(-2a) (no overflow for any t, no cancellation at small t)."""
    a = np.abs(np.atleast_1d(np.asarray(t, dtype=float)))
    u = np.exp(-2.0 * a)
    minus = 0.5 * (1.0 - u * u) - 2.0 * a * u
    small = a < 0.5
    if np.any(small):  # sinh z - z = sum_{n >= 1} z^(2n+1) / (2n+1)!, z = 2a <= 1
        z = 2.0 * a[small]
        term = z**3 / 6.0
        acc = term.copy()
        for n in range(2, 12):
            term = term * z * z / ((2 * n) * (2 * n + 1))
            acc = acc + term
        minus[small] = acc * u[small]
    plus = 0.5 * (1.0 - u * u) + 2.0 * a * u
    den = 0.5 * (1.0 + u * u) + (2.0 * a * a + 1.0) * u
    return minus, plus, u, den


def layer_compliance(k: Any, thickness: float, modulus: float = 1.0) -> np.ndarray:
    """Inward normal surface displacement per unit normal surface pressure ``p e^{ikx}`` of
    a bonded incompressible plane-strain layer (no surface shear):
    ``(sinh 2t - 2t) / (2 G |k| (cosh 2t + 2t^2 + 1))``, t = |k| L; 0 at k = 0."""
    k = np.asarray(k, dtype=float)
    ka = np.abs(k).reshape(-1)
    minus, _, _, den = _scaled_parts(ka * thickness)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(ka > 0.0, minus / den / (2.0 * modulus * ka), 0.0)
    return out.reshape(k.shape)


def layer_symbols(k: Any, thickness: float) -> dict[str, np.ndarray]:
    """All four surface responses of the unit-modulus layer to ``e^{ikx}`` loads:
    ``pn`` inward normal per pressure, ``px`` tangential (along +x) per pressure, ``tn``
    inward normal per shear traction (along +x), ``tx`` tangential per shear."""
    k = np.atleast_1d(np.asarray(k, dtype=float))
    ka = np.abs(k)
    L = float(thickness)
    minus, plus, u, den = _scaled_parts(ka * L)
    with np.errstate(divide="ignore", invalid="ignore"):
        pn = np.where(ka > 0, minus / den / (2.0 * ka), 0.0)
        tx = np.where(ka > 0, plus / den / (2.0 * ka), L)  # k = 0: simple shear L/G
    m = L * L * u / den  # L^2 / D
    px = -1j * k * m
    return {"pn": pn, "px": px, "tn": -px, "tx": tx}


# ---------------------------------------------------------------------------- material
@dataclass(frozen=True)
class LayerMaterial:
    """The linearised Christensen solid in units of beta0 + sum beta_k: relaxed modulus
    ``beta0`` and the relaxing modes ``(beta_k, De_k)`` with 0 < De_k < inf (a mode with
    De_k = inf never relaxes: it stays in the instantaneous modulus; one with De_k = 0 is
    always relaxed: it is left out of it)."""

    beta0: float
    betas: tuple[float, ...]
    times: tuple[float, ...]
    #: beta0 + sum beta_k/2 over the modes that have not relaxed instantly
    instantaneous: float

    @classmethod
    def from_series(cls, beta0: float, betas: Sequence[float], times: Sequence[float]
                    ) -> LayerMaterial:
        total = beta0 + sum(betas)
        inst = beta0 / total
        keep_b: list[float] = []
        keep_t: list[float] = []
        for b, t in zip(betas, times, strict=True):
            b = b / total
            if t == 0.0 or b == 0.0:
                continue
            inst += 0.5 * b
            if math.isfinite(t):
                keep_b.append(b)
                keep_t.append(float(t))
        return cls(beta0 / total, tuple(keep_b), tuple(keep_t), inst)

    @classmethod
    def single(cls, ratio: float, de: float) -> LayerMaterial:
        """The one-mode cover of the 2D model: beta0 = 1 - ratio, beta1 = ratio, De."""
        return cls.from_series(1.0 - ratio, (ratio,), (de,))

    @property
    def elastic(self) -> bool:
        return not self.betas

    def complex_modulus(self, omega: Any) -> np.ndarray:
        """G*(omega) = beta0 + sum (beta_k/2) i omega De_k / (1 + i omega De_k) (modes that
        relaxed instantly left out, infinite ones counted at full strength)."""
        w = np.asarray(omega, dtype=float)
        g = np.full(w.shape, self.instantaneous, dtype=complex)
        for b, t in zip(self.betas, self.times, strict=True):
            g -= 0.5 * b / (1.0 + 1j * w * t)  # (b/2) iwt/(1+iwt) = b/2 - (b/2)/(1+iwt)
        return g


def complex_modulus(omega: Any, beta0: float, betas: Sequence[float],
                    times: Sequence[float]) -> np.ndarray:
    """G*(omega) = beta0 + sum_k (beta_k/2) i omega lambda_k / (1 + i omega lambda_k), in
    units of beta0 + sum beta_k (Christensen's constants, linearised; any sign of omega:
    G*(-omega) = conj(G*(omega)))."""
    return LayerMaterial.from_series(beta0, betas, times).complex_modulus(omega)


# ---------------------------------------------------------------------------- ring
def ring_symbols(n: Any, thickness: float) -> dict[str, np.ndarray]:
    """The surface responses of the unit-modulus bonded annulus 1 - L <= r <= 1 (the 2D
    model's cover, lengths in R) to loads ``e^{i n phi}`` on its outer surface, phi the
    arc coordinate along +x at the nip, n >= 0 (not necessarily an integer; n = 1 is
    taken as the mean of n = 1 -/+ 1e-5, where the power basis degenerates): ``pn``,
    ``px``, ``tn``, ``tx`` as in :func:`layer_symbols` (radial for normal).

    Stream function psi = f(r) e^{i n phi} with f in {r^n, r^-n, r^(n+2), r^(2-n)}
    (biharmonic), u_r = (i n / r) f, u_phi = -f', pi from the phi momentum balance;
    u = 0 at r = 1 - L, sigma_r_phi = tau and sigma_rr = -p at r = 1: a 4x4 system per n.
    As L -> 0 at fixed n L it tends to the flat layer (error ~1.1 L/R at n L = 0.65); as
    n -> inf to the solid cylinder, n/(2 (n^2 - 1)) and -i/(2 (n^2 - 1)).
    """
    n = np.atleast_1d(np.asarray(n, dtype=float)).copy()
    one = np.abs(n - 1.0) < 1e-9
    if np.any(one):
        lo, hi = ring_symbols(np.where(one, 1.0 - 1e-5, n), thickness), \
            ring_symbols(np.where(one, 1.0 + 1e-5, n), thickness)
        return {k: np.where(one, 0.5 * (lo[k] + hi[k]), lo[k]) for k in lo}
    a = 1.0 - thickness
    zero = n == 0.0
    n = np.where(zero, 0.5, n)  # (n = 0: no response to a uniform pressure; set below)
    nn = n[:, None]
    ms = np.stack([n, -n, n + 2.0, 2.0 - n], axis=-1)
    scale = np.where(ms < 0, a ** (-ms), 1.0)  # negative powers normalised at the core

    def rows(r: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        f = scale * r**ms
        c = f / r**2
        ur = 1j * nn * f / r
        ut = -ms * f / r
        pi = c * (-ms * ((ms - 1.0) ** 2 - nn**2) + ms - 2.0 * nn**2) / (1j * nn)
        return ur, ut, -pi + 2j * nn * (ms - 1.0) * c, c * (-ms * (ms - 2.0) - nn**2)

    ura, uta, _, _ = rows(a)
    ur1, ut1, srr1, srt1 = rows(1.0)
    mat = np.stack([ura, uta, srt1, srr1], axis=1)
    rhs = np.zeros((n.size, 4, 2), dtype=complex)
    rhs[:, 3, 0] = -1.0
    rhs[:, 2, 1] = 1.0
    coef = np.linalg.solve(mat, rhs)
    ur = np.einsum("nj,njk->nk", ur1, coef)
    ut = np.einsum("nj,njk->nk", ut1, coef)
    out = {"pn": -ur[:, 0].real, "px": 1j * ut[:, 0].imag, "tn": 1j * (-ur[:, 1]).imag,
           "tx": ut[:, 1].real}
    out["pn"][zero] = 0.0
    out["px"][zero] = 0.0
    out["tn"][zero] = 0.0
    out["tx"][zero] = 0.5 * (1.0 / a**2 - 1.0)  # uniform shear: torsion of the annulus
    return out


# ---------------------------------------------------------------------------- kernels
@dataclass(frozen=True)
class LayerKernels:
    """The unit-modulus layer's surface responses to unit line loads at separation r
    (along the surface, downstream positive): inward normal displacement per line
    pressure ``-(1/2 pi) log|r| + normal_rest(r)`` and tangential displacement per line
    pressure ``tangential(r)`` (the inward normal displacement per line shear is
    ``-tangential``). ``normal_rest`` is continuous, ``tangential`` continuous (flat:
    both smooth; ring: r^2 log|r| and r log|r| at r = 0)."""

    normal_rest: Any
    tangential: Any

    def normal(self, r: Any) -> np.ndarray:
        r = np.asarray(r, dtype=float)
        with np.errstate(divide="ignore"):
            return np.asarray(-np.log(np.abs(r)) / (2.0 * math.pi) + self.normal_rest(r))


@functools.cache
def _flat_tables() -> dict[str, Any]:
    """Universal kernels of the flat L = 1 layer on rho in [0, 50] (step 0.005) as cubic
    splines: ``smooth`` = K1(rho) + log(rho)/(2 pi), K1 the inward normal displacement
    per unit line pressure; ``dm`` = M1', M1 the inverse transform of 1/D (the tangential
    displacement per unit line pressure is -M1'(r/L))."""
    from scipy.interpolate import CubicSpline

    dk = 2.0 * math.pi / _PERIOD
    kk = np.arange(int(40.0 / dk) + 1) * dk
    minus, _, u, den = _scaled_parts(kk)
    # R1^ = Cn - tanh(k)/(2k): analytic, decays like exp(-2k); its value at k = 0 is -1/2
    with np.errstate(divide="ignore", invalid="ignore"):
        r_hat = np.where(kk > 0, (minus / den - np.tanh(kk)) / (2.0 * kk), -0.5)
    scale = dk * _N_FFT / (2.0 * math.pi)

    def transform(fhat: np.ndarray) -> np.ndarray:
        return scale * np.fft.irfft(fhat, n=_N_FFT)[: _N_FFT // 2 + 1]

    rho = np.arange(_N_FFT // 2 + 1) * (_PERIOD / _N_FFT)
    z = 0.25 * math.pi * rho
    with np.errstate(divide="ignore", invalid="ignore"):
        log_tanh_ratio = np.where(z > 1e-4, np.log(np.tanh(z) / np.where(z > 0, z, 1.0)),
                                  -z * z / 3.0)
    # K1 = (1/2 pi) log coth(pi rho/4) + R1;  log coth z = -log z - log(tanh z / z)
    smooth = (-math.log(0.25 * math.pi) - log_tanh_ratio) / (2.0 * math.pi) \
        + transform(r_hat.astype(complex))
    return {"smooth": CubicSpline(rho, smooth, bc_type=((1, 0.0), "not-a-knot")),
            "dm": CubicSpline(rho, transform(1j * kk * u / den), bc_type=((2, 0.0), "not-a-knot"))}


@functools.lru_cache(maxsize=8)
def flat_kernels(thickness: float) -> LayerKernels:
    """:class:`LayerKernels` of the flat layer (every kernel 0 beyond 50 L, where it is
    below 1e-16 of its size)."""
    L = float(thickness)
    tables = _flat_tables()

    def normal_rest(r: Any) -> np.ndarray:
        rho = np.abs(np.asarray(r, dtype=float)) / L
        near = rho < _RHO_MAX
        out = np.empty(rho.shape)
        out[near] = math.log(L) / (2.0 * math.pi) + tables["smooth"](rho[near])
        out[~near] = np.log(L * rho[~near]) / (2.0 * math.pi)  # the normal kernel is 0 there
        return out

    def tangential(r: Any) -> np.ndarray:
        r = np.asarray(r, dtype=float)
        rho = np.abs(r) / L
        near = rho < _RHO_MAX
        out = np.zeros(rho.shape)
        out[near] = -np.sign(r[near]) * tables["dm"](rho[near])
        return out

    return LayerKernels(normal_rest, tangential)


@functools.lru_cache(maxsize=8)
def ring_kernels(thickness: float) -> LayerKernels:
    """:class:`LayerKernels` of the bonded annulus (:func:`ring_symbols`) on the unit circle,
    r the arc length: the solid cylinder's kernels in closed form,

        normal:      -(cos r / 2 pi) log(2 |sin(r/2)|) - (1 + cos(r)/2) / (4 pi)
        tangential:  (-2 sin r log(2 |sin(r/2)|) + sin(r)/2) / (4 pi)

    (the Fourier series of n/(2 (n^2 - 1)) and -i/(2 (n^2 - 1)), n >= 2), plus the
    series of the difference, which falls like (1 - L)^(2n) (summed by FFT, splined)."""
    from scipy.interpolate import CubicSpline

    L = float(thickness)
    n_max = int(math.ceil(30.0 / L))
    m = 1 << int(math.ceil(math.log2(max(4 * n_max, 2.0 * math.pi * 400.0 / L))))
    n = np.arange(n_max + 1, dtype=float)
    sym = ring_symbols(n, L)
    with np.errstate(divide="ignore", invalid="ignore"):
        disk_n = np.where(n >= 2, n / (2.0 * (n * n - 1.0)), 0.0)
        disk_x = np.where(n >= 2, -1j / (2.0 * (n * n - 1.0)), 0.0)
    theta = np.arange(m // 2 + 1) * (2.0 * math.pi / m)

    def series(fhat: np.ndarray) -> np.ndarray:
        c = np.zeros(m // 2 + 1, dtype=complex)
        c[: n_max + 1] = fhat
        return (m / (2.0 * math.pi)) * np.fft.irfft(c, n=m)[: m // 2 + 1]

    rest_n = CubicSpline(theta, series(sym["pn"] - disk_n), bc_type=((1, 0.0), "not-a-knot"))
    rest_x = CubicSpline(theta, series(sym["px"] - disk_x), bc_type=((2, 0.0), "not-a-knot"))

    def normal_rest(r: Any) -> np.ndarray:
        r = np.abs(np.asarray(r, dtype=float))
        c = np.cos(r)
        with np.errstate(divide="ignore", invalid="ignore"):
            cl = np.where(r > 0, (c - 1.0) * np.log(np.where(r > 0, r, 1.0)), 0.0)
        sinc = np.sinc(r / (2.0 * math.pi))  # 2 sin(r/2) / r
        return (-(c * np.log(sinc) + cl) / (2.0 * math.pi) - (1.0 + 0.5 * c) / (4.0 * math.pi)
                + rest_n(r))

    def tangential(r: Any) -> np.ndarray:
        r = np.asarray(r, dtype=float)
        a = np.abs(r)
        s = np.sin(r)
        with np.errstate(divide="ignore", invalid="ignore"):
            lg = np.where(a > 0, np.log(np.where(a > 0, 2.0 * np.abs(np.sin(0.5 * r)), 1.0)),
                          0.0)
        return (-2.0 * s * lg + 0.5 * s) / (4.0 * math.pi) + np.sign(r) * rest_x(a)

    return LayerKernels(normal_rest, tangential)


# ---------------------------------------------------------------------------- operators
def _gauss01(n: int) -> tuple[np.ndarray, np.ndarray]:
    xi, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (xi + 1.0), 0.5 * w


def _log_moments(u1: np.ndarray, u2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """int_{u1}^{u2} log|u| (1 - xi) du and int log|u| xi du, xi = (u - u1)/(u2 - u1)
    (exact; used only where |u| is at most a few cell widths)."""
    def ulog(u: np.ndarray, k: int) -> np.ndarray:
        a = np.abs(u)
        return np.where(a > 0, u**k * np.log(np.where(a > 0, a, 1.0)), 0.0)

    h = u2 - u1
    i0 = (ulog(u2, 1) - u2) - (ulog(u1, 1) - u1)
    first = (0.5 * ulog(u2, 2) - 0.25 * u2 * u2) - (0.5 * ulog(u1, 2) - 0.25 * u1 * u1)
    i1 = (first - u1 * i0) / h
    return i0 - i1, i1


def _assemble(s: np.ndarray, kernel: Any, log_part: bool) -> np.ndarray:
    """Op[e, j] = int K(s_e - s') phi_j(s') ds', phi_j the hat functions on the nodes s
    (half hats at the ends), K = kernel (+ -(1/2 pi) log|r| if ``log_part``): 8-point
    Gauss on every cell, and on the cells within two widths of a node the logarithm
    exactly and the rest on 14 cells graded geometrically towards the node."""
    xi, w = _gauss01(_GAUSS_N)
    h = np.diff(s)
    pts = s[:-1, None] + h[:, None] * xi[None, :]                       # (cells, g)

    def full(r: np.ndarray) -> np.ndarray:
        out = kernel(r)
        if log_part:
            with np.errstate(divide="ignore"):
                out = out - np.log(np.abs(r)) / (2.0 * math.pi)
        return np.asarray(out)

    wl = h[:, None] * w[None, :] * (1.0 - xi)[None, :]
    wr = h[:, None] * w[None, :] * xi[None, :]
    op = np.zeros((s.size, s.size))
    block = max(1, 2**21 // pts.size)  # rows per block (~16 MB of kernel values)
    for b0 in range(0, s.size, block):
        with np.errstate(divide="ignore"):
            k = full(s[b0:b0 + block, None, None] - pts[None, :, :])  # (e, cells, g)
        op[b0:b0 + block, :-1] += np.einsum("ecg,cg->ec", k, wl)
        op[b0:b0 + block, 1:] += np.einsum("ecg,cg->ec", k, wr)
    # near cells: take out what Gauss gave and put in the accurate value
    e_idx, c_idx = np.nonzero((s[:, None] >= (s[:-1] - 2.0 * h)[None, :])
                              & (s[:, None] <= (s[1:] + 2.0 * h)[None, :]))
    kn = full(s[e_idx, None] - pts[c_idx])
    np.add.at(op, (e_idx, c_idx), -(kn * wl[c_idx]).sum(axis=1))
    np.add.at(op, (e_idx, c_idx + 1), -(kn * wr[c_idx]).sum(axis=1))
    # graded sub-cells: in xi from the end nearer the node (a node inside is an end)
    levels = 14
    edges = np.concatenate([[0.0], 2.0 ** -np.arange(levels - 1, -1, -1.0)])
    sub_xi = (edges[:-1, None] + np.diff(edges)[:, None] * xi[None, :]).ravel()
    sub_w = (np.diff(edges)[:, None] * w[None, :]).ravel()
    left = np.abs(s[e_idx] - s[c_idx]) <= np.abs(s[e_idx] - s[c_idx + 1])
    xi_near = np.where(left[:, None], sub_xi[None, :], 1.0 - sub_xi[None, :])
    r = s[e_idx, None] - (s[c_idx, None] + h[c_idx, None] * xi_near)
    kr = np.asarray(kernel(r))
    hw = h[c_idx, None] * sub_w[None, :]
    vl = (hw * (1.0 - xi_near) * kr).sum(axis=1)
    vr = (hw * xi_near * kr).sum(axis=1)
    if log_part:
        ml, mr = _log_moments(s[c_idx] - s[e_idx], s[c_idx + 1] - s[e_idx])
        vl = vl - ml / (2.0 * math.pi)
        vr = vr - mr / (2.0 * math.pi)
    np.add.at(op, (e_idx, c_idx), vl)
    np.add.at(op, (e_idx, c_idx + 1), vr)
    return op


@functools.lru_cache(maxsize=16)
def _elastic_operators_cached(sb: bytes, thickness: float, curvature: bool
                              ) -> tuple[np.ndarray, np.ndarray]:
    s = np.frombuffer(sb, dtype=float)
    kernels = ring_kernels(thickness) if curvature else flat_kernels(thickness)
    normal = _assemble(s, kernels.normal_rest, True)
    tangential = _assemble(s, kernels.tangential, False)
    normal.setflags(write=False)
    tangential.setflags(write=False)
    return normal, tangential


def elastic_operators(s: np.ndarray, thickness: float, curvature: bool = False
                      ) -> tuple[np.ndarray, np.ndarray]:
    """(normal, tangential): the unit-modulus layer's inward normal and tangential surface
    displacements at the nodes ``s`` (arc positions along the surface) per nodal value of
    a piecewise-linear surface pressure (zero outside [s_0, s_N]); the flat layer, or with
    ``curvature`` the annulus on the unit circle (the 2D cover). Exact up to the kernel
    tables (~1e-12). The inward normal displacement per nodal shear traction is
    ``-tangential`` (reciprocity). Built once per (nodes, thickness, geometry) and cached
    (read-only arrays)."""
    s = np.ascontiguousarray(s, dtype=float)
    return _elastic_operators_cached(s.tobytes(), float(thickness), bool(curvature))


# ---------------------------------------------------------------------------- creep
def _update_coefficients(dx: np.ndarray, times: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """a = exp(-dx/De), w = (De/dx)(1 - a) per mode and cell (K, N)."""
    t = np.asarray(times, dtype=float)[:, None]
    r = dx[None, :] / t
    a = np.exp(-r)
    w = np.where(r > 1e-8, -np.expm1(-r) / np.maximum(r, 1e-300), 1.0 - 0.5 * r)
    return a, w


def creep_operator(x: np.ndarray, material: LayerMaterial, memory: str = "relaxed",
                   circumference: float = 2.0 * math.pi, tail: float = 0.05 / KERNEL_DECAY
                   ) -> np.ndarray:
    """C with d = C e at the nodes: the creep response along the material lines (the rubber
    moves in +x at V = 1) to the unit-modulus elastic field e, for e and d linear over
    every cell (the exact exponential update per cell, as the sls dashpot):

        G_inst d = e + sum_k (beta_k/2) h_k,    De_k dh_k/dx + h_k = d.

    Outside [x_0, x_N] the field is taken as the exponential tails of the layer's kernel,
    e_0 exp((x - x_0)/tail) upstream and e_N exp(-(x - x_N)/tail) downstream (``tail`` =
    L / 0.739). ``relaxed``: the rubber is undeformed far upstream and enters at x_0 with
    the histories of that approach, h_k = e_0 (I/tail - A)^-1 c (A, c of the ODE
    h' = A h + c e), so the limits De -> 0 (modulus beta0) and De -> inf (modulus
    G_inst) hold on every grid; ``periodic``: a ring of ``circumference``, the histories
    carried round the unloaded rest of the ring (its exact exponential) back to x_0 (the
    ring's steady state; -> relaxed as the ring grows). On the free arc the field is the
    two tails, the exit tail's amplitude shifted so that the field integrates to zero round
    the whole ring, as the incompressible ring's does (without it the integral came back
    as a history as De -> inf: 1.7e-3 in q* at L/R = 0.3 on the default domain); so
    De -> inf gives periodic = relaxed = the elastic limit on every domain."""
    n = x.size
    g = material.instantaneous
    if material.elastic:
        return np.identity(n) / g
    if memory not in MEMORIES:
        raise ValueError(f"memory must be one of {MEMORIES}, got {memory!r}")
    from scipy.linalg import expm

    b = 0.5 * np.asarray(material.betas)
    times = np.asarray(material.times)
    K = b.size
    a, w = _update_coefficients(np.diff(x), material.times)
    denom = g - (b[:, None] * (1.0 - w)).sum(axis=0)                # (N,)
    A = (b[None, :] / g - np.identity(K)) / times[:, None]          # h' = A h + c e
    c = 1.0 / (g * times)
    entry = np.linalg.solve(np.identity(K) / tail - A, c)           # h(x_0) per e_0

    def march(e: np.ndarray, h0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """d at every node (n, m) and h at the last (K, m), for fields e (n, m) and the
        histories h0 (K, m) at x_0."""
        d = np.empty_like(e)
        h = h0.copy()
        d[0] = (e[0] + b @ h) / g
        for i in range(n - 1):
            ai, wi = a[:, i:i + 1], w[:, i:i + 1]
            d[i + 1] = (e[i + 1] + b @ (ai * h + (wi - ai) * d[i])) / denom[i]
            h = ai * h + (wi - ai) * d[i] + (1.0 - wi) * d[i + 1]
        return d, h

    eye = np.identity(n)
    if memory == "relaxed":
        return march(eye, entry[:, None] * eye[0][None, :])[0]
    free = circumference - (x[-1] - x[0])
    if not free > 0.0:
        raise ValueError("the ring's circumference must exceed the domain")
    # round the ring: h(x_0) = Phi h(x_N) + w_exit e_N + w_entry e_0 (Van Loan's block
    # exponentials of the ODE with the two exponential tails as its forcing)
    block = np.zeros((K + 1, K + 1))
    block[:K, :K], block[:K, K], block[K, K] = A, c, -1.0 / tail
    exit_map = expm(free * block)
    phi, w_exit = exit_map[:K, :K], exit_map[:K, K]
    block[:K, :K], block[K, K] = A - np.identity(K) / tail, 0.0
    w_entry = expm(free * block)[:K, K]
    # the integral of the field in the domain (e linear per cell) and of the two tails;
    # minus it, added to the exit tail (the rubber leaving the nip carries it round the
    # ring; at short memory it is gone before x_0, so De -> 0 stays relaxed), makes the
    # field integrate to zero round the ring
    dx = np.diff(x)
    total = np.zeros(n)
    total[:-1] += 0.5 * dx
    total[1:] += 0.5 * dx
    tail_integral = tail * (1.0 - math.exp(-free / tail))
    total[0] += tail_integral
    total[-1] += tail_integral
    w_balance = w_exit / tail_integral
    creep, h_end = march(eye, np.zeros((K, n)))
    S, T = march(np.zeros((n, K)), np.identity(K))   # the march is affine in h(x_0)
    rhs = (phi @ h_end + w_exit[:, None] * eye[-1][None, :] + w_entry[:, None] * eye[0][None, :]
           - w_balance[:, None] * total[None, :])
    h0 = np.linalg.solve(np.identity(K) - phi @ T, rhs)
    return creep + S @ h0


# ---------------------------------------------------------------------------- the cover
@dataclass(frozen=True)
class LayerOperators:
    """The layer cover on one grid for one set of groups (Es, material, thickness):

    * ``dp`` (n+1, n+1): inward deflection at the nodes per nodal pressure,
    * ``dt`` (n+1, n+1) or None: inward deflection per nodal shear traction of the liquid,
    * ``ds`` (n, n+1) or None: surface stretch - 1 per cell per nodal pressure.

    Es and the creep response are included. Read-only arrays.
    """

    dp: np.ndarray
    dt: np.ndarray | None
    ds: np.ndarray | None
    #: single-precision copies of dp and ds (their interior-pressure columns) and of dt:
    #: the shear traction's part of the dense Jacobian, and Newton's preconditioner
    dp32: np.ndarray | None = None
    dt32: np.ndarray | None = None
    ds32: np.ndarray | None = None
    #: with dt and ds both on, ds p is taken from the products with dt and dp (one dense
    #: matrix fewer to read): 1 / (arc length of each cell), and sqrt(1 - x^2) at the
    #: nodes on the ring (None on the flat layer) (:meth:`stretch_from`)
    inv_arc: np.ndarray | None = None
    hoop: np.ndarray | None = None

    def stretch_from(self, dt_p: np.ndarray, dp_p: np.ndarray) -> np.ndarray:
        """``ds @ p`` from ``dt @ p`` and ``dp @ p`` (needs ``inv_arc``): the surface
        stretch - 1 is the tangential displacement's gradient, -diff(dt p) / (arc length),
        minus on the ring the hoop strain, the cell mean of the radial inward displacement
        sqrt(1 - x^2) dp p (as :func:`_unit_operators` builds ds)."""
        out = -np.diff(dt_p) * self.inv_arc
        if self.hoop is not None:
            radial = self.hoop * dp_p
            out -= 0.5 * (radial[:-1] + radial[1:])
        return out


@functools.lru_cache(maxsize=8)
def _unit_operators(xb: bytes, thickness: float, material: LayerMaterial, memory: str,
                    circumference: float, curvature: bool
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For Es = 1 on the lubrication nodes x: (normal, tangential, stretch) with the creep
    response; normal is the opening of the vertical gap, stretch the surface stretch - 1
    per cell (tangential gradient, minus the radial inward displacement on the ring)."""
    x = np.frombuffer(xb, dtype=float)
    s = np.arcsin(x) if curvature else x  # arc positions of the cover's surface points
    normal, tangential = elastic_operators(s, thickness, curvature)
    if material.elastic:
        creep = None
        normal, tangential = normal / material.instantaneous, tangential / material.instantaneous
    else:
        creep = creep_operator(s, material, memory, circumference, thickness / KERNEL_DECAY)
        normal, tangential = creep @ normal, creep @ tangential
    stretch = np.diff(tangential, axis=0) / np.diff(s)[:, None]
    if curvature:
        stretch -= 0.5 * (normal[:-1] + normal[1:])          # hoop strain u_r / R
        normal = normal / np.sqrt(1.0 - x * x)[:, None]       # radial -> vertical gap
    for a in (normal, tangential, stretch):
        a.setflags(write=False)
    return normal, tangential, stretch


def layer_operators(x: np.ndarray, es: float, thickness: float, material: LayerMaterial,
                    memory: str = "relaxed", circumference: float = 2.0 * math.pi,
                    shear_traction: bool = True, surface_stretch: bool = True,
                    curvature: bool = True) -> LayerOperators:
    """:class:`LayerOperators` of the layer cover on the lubrication nodes ``x`` (cached
    per grid, thickness, material, memory and geometry; Es only scales them).
    ``curvature``: the cover is the 2D model's annulus, its surface points at arc
    positions arcsin(x); otherwise the flat layer with its surface points at x."""
    x = np.ascontiguousarray(x, dtype=float)
    normal, tangential, stretch = _unit_operators(x.tobytes(), float(thickness), material,
                                                  memory, float(circumference),
                                                  bool(curvature))
    dp = es * normal
    dt = -es * tangential if shear_traction else None
    ds = es * stretch if surface_stretch else None
    inv_arc = hoop = None
    if dt is not None and ds is not None:
        inv_arc = 1.0 / np.diff(np.arcsin(x) if curvature else x)
        hoop = np.sqrt(1.0 - x * x) if curvature else None
    return LayerOperators(dp, dt, ds, np.ascontiguousarray(dp[:, 1:-1], np.float32),
                          None if dt is None else dt.astype(np.float32),
                          None if ds is None else np.ascontiguousarray(ds[:, 1:-1], np.float32),
                          inv_arc, hoop)


class LayerFlux:
    """The flux rows of the Reynolds equation with the layer cover (docs/physics.md,
    section 2.3.1), on the grid of a :class:`rollnip.lubrication.LubricationProblem`:

        p_{i+1} - p_i = int_cell 12 (U h^-2 - q h^-3) dx,   U = (1 + S + s_i)/2,
        h = g + d,   d = Dp p + Dt tau,   tau = (S - 1 - 6 U0)/h_p + 6 q / h_p^2,
        h_p = g + Dp p,   s = Ds p,   U0 = (1 + S)/2

    (rows scaled by the problem's h_s^2 / (12 dx)). tau is the liquid's shear traction on
    the cover, (S - 1)/h - (h/2) dp/dx with dp/dx from the flux, evaluated on the film of
    the pressure deflection (its own deflection changes it at second order). The unknowns
    are the problem's: interior pressures and q; the Jacobian is exact and dense
    (:meth:`jacobian`), or the same Jacobian as an operator (:meth:`jacobian_operator`,
    :class:`LayerJacobian`) for the Krylov solves of :class:`LayerLinearSolver`.
    """

    def __init__(self, n: int, dx: np.ndarray, hs2: np.ndarray, gauss_xi: np.ndarray,
                 gauss_w: np.ndarray, dd: Any) -> None:
        self.n = n
        self.dx = dx
        self.hs2 = hs2
        self.xi = gauss_xi
        self.w = gauss_w
        self.dd = dd.toarray() if hasattr(dd, "toarray") else np.asarray(dd)
        #: the row scaling h_s^2/(12 dx): row i of dd is (p_{i+1} - p_i) times it
        self.dd_scale = self.dd[np.arange(n), np.arange(1, n + 1)].copy()
        # its nonzeros in the interior-pressure columns (p_{i+1} - p_i, scaled)
        rows, cols = np.nonzero(self.dd[:, 1:n])
        self._dd_rows, self._dd_cols = rows, cols
        self._dd_vals = self.dd[:, 1:n][rows, cols]
        self._last: tuple[Any, dict[str, Any], LayerOperators] | None = None

    def full_pressure(self, y: np.ndarray) -> np.ndarray:
        p = np.zeros(self.n + 1)
        p[1:self.n] = y[: self.n - 1]
        return p

    def shear(self, h: np.ndarray, q: float, speed_ratio: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """tau and its derivatives with respect to h and q at the nodes."""
        u0 = 0.5 * (1.0 + speed_ratio)
        c = speed_ratio - 1.0 - 6.0 * u0
        inv = 1.0 / h
        tau = c * inv + 6.0 * q * inv * inv
        return tau, -c * inv * inv - 12.0 * q * inv**3, 6.0 * inv * inv

    def deflection(self, y: np.ndarray, g_nodes: np.ndarray, ops: LayerOperators,
                   speed_ratio: float) -> np.ndarray:
        p = self.full_pressure(y)
        d = ops.dp @ p
        if ops.dt is not None:
            tau, _, _ = self.shear(g_nodes + d, float(y[self.n - 1]), speed_ratio)
            d = d + ops.dt @ tau
        return d

    def pressure_film_positive(self, y: np.ndarray, g_nodes: np.ndarray,
                               ops: LayerOperators) -> bool:
        """The film of the pressure deflection (on which tau is evaluated) is positive."""
        if ops.dt is None:
            return True
        return bool(np.all(g_nodes + ops.dp @ self.full_pressure(y) > 0.0))

    def admissible(self, y: np.ndarray, g_nodes: np.ndarray, g_gauss: np.ndarray,
                   ops: LayerOperators, speed_ratio: float) -> bool:
        """The film of the pressure deflection (with the shear traction), and the film at
        every node and Gauss point, are positive (:meth:`pressure_film_positive` and the
        film of :meth:`deflection`, from the film the residual then reuses)."""
        f = self._film(y, g_nodes, g_gauss, ops, speed_ratio)
        if ops.dt is not None and not np.all(g_nodes + f["dpp"] > 0.0):
            return False
        return bool(np.all(g_nodes + f["d"] > 0.0) and np.all(f["hg"] > 0.0))

    def _film(self, y: np.ndarray, g_nodes: np.ndarray, g_gauss: np.ndarray,
              ops: LayerOperators, speed_ratio: float) -> dict[str, Any]:
        """The film and what the rows need, for the last state asked (Newton asks for
        the admissibility, the residual and the Jacobian at the same point)."""
        key = (y.tobytes(), id(ops), g_nodes.tobytes(), speed_ratio)
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        out = self._film_of(y, g_nodes, g_gauss, ops, speed_ratio)
        self._last = (key, out, ops)  # (holding ops: its id is not reused while kept)
        return out

    def _film_of(self, y: np.ndarray, g_nodes: np.ndarray, g_gauss: np.ndarray,
                 ops: LayerOperators, speed_ratio: float) -> dict[str, Any]:
        n = self.n
        p = self.full_pressure(y)
        q = float(y[n - 1])
        dpp = ops.dp @ p
        out: dict[str, Any] = {"p": p, "q": q, "dpp": dpp}
        d = dpp
        stretch = None
        if ops.dt is not None:
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                tau, tau_h, tau_q = self.shear(g_nodes + dpp, q, speed_ratio)
            # dt tau, dt dtau/dq (the Jacobian's q column) and, for the stretch, dt p: one
            # pass over dt
            with_p = ops.inv_arc is not None
            products = (ops.dt @ np.column_stack([tau, tau_q, p] if with_p else [tau, tau_q])).T
            if with_p:
                stretch = ops.stretch_from(products[2], dpp)
            d = dpp + products[0]
            out.update(tau_h=tau_h, tau_q=tau_q, dt_tau_q=products[1])
        hg = g_gauss + d[:-1, None] * (1.0 - self.xi) + d[1:, None] * self.xi
        u = np.full(n, 0.5 * (1.0 + speed_ratio))
        if ops.ds is not None:
            u = u + 0.5 * (ops.ds @ p if stretch is None else stretch)
        out.update(d=d, hg=hg, u=u)
        return out

    def residual(self, y: np.ndarray, g_nodes: np.ndarray, g_gauss: np.ndarray,
                 ops: LayerOperators, speed_ratio: float) -> np.ndarray:
        f = self._film(y, g_nodes, g_gauss, ops, speed_ratio)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / f["hg"]
            integral = (self.hs2[:, None] * self.w
                        * (f["u"][:, None] * inv**2 - f["q"] * inv**3)).sum(axis=1)
        return np.asarray(self.dd_scale * np.diff(f["p"]) - integral)

    def _sensitivities(self, f: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                         np.ndarray]:
        inv = 1.0 / f["hg"]
        base = self.hs2[:, None] * self.w
        dfdh = base * (2.0 * f["u"][:, None] * inv**3 - 3.0 * f["q"] * inv**4)
        wl = (dfdh * (1.0 - self.xi)).sum(axis=1)
        wr = (dfdh * self.xi).sum(axis=1)
        dq = (base * inv**3).sum(axis=1)
        du = -(base * inv**2).sum(axis=1)  # d(row)/dU per cell
        return wl, wr, dq, du

    def jacobian(self, y: np.ndarray, g_nodes: np.ndarray, g_gauss: np.ndarray,
                 ops: LayerOperators, speed_ratio: float) -> np.ndarray:
        """The exact Jacobian (dense, n x n: interior pressures, then q). The shear
        traction's part, d(rows)/d(tau) d(tau)/dh Dp, is the one O(n^3) product; it is
        formed in single precision (a first-order term, so 1e-7 of it: Newton stays
        quadratic to 1e-14, measured)."""
        return self._dense_jacobian(self._film(y, g_nodes, g_gauss, ops, speed_ratio), ops)

    def _dense_jacobian(self, f: dict[str, Any], ops: LayerOperators) -> np.ndarray:
        n = self.n
        wl, wr, dq, du = self._sensitivities(f)
        col_q = dq
        dd = ops.dp[:, 1:n]  # d(deflection at the nodes)/d(interior pressures)
        if ops.dt is not None and ops.dp32 is not None and ops.dt32 is not None:
            # + Dt diag(dtau/dh) Dp: the shear traction follows the film of the pressure
            g32 = ops.dt32 * f["tau_h"].astype(np.float32)[None, :]
            dd = dd + g32 @ ops.dp32
            v = f["dt_tau_q"]  # = ops.dt @ f["tau_q"]
            col_q = col_q + wl * v[:-1] + wr * v[1:]
        jac = np.empty((n, n))
        jp = jac[:, : n - 1]
        np.multiply(dd[:-1], wl[:, None], out=jp)
        jp += dd[1:] * wr[:, None]
        if ops.ds is not None:
            jp += ops.ds[:, 1:n] * (0.5 * du)[:, None]
        jp[self._dd_rows, self._dd_cols] += self._dd_vals
        jac[:, n - 1] = col_q
        return jac

    def jacobian_operator(self, y: np.ndarray, g_nodes: np.ndarray, g_gauss: np.ndarray,
                          ops: LayerOperators, speed_ratio: float) -> LayerJacobian:
        """The exact Jacobian at ``y`` as an operator (:class:`LayerJacobian`): its product
        with a vector costs O(n^2), the dense matrix is formed only if asked for."""
        return LayerJacobian(self, self._film(y, g_nodes, g_gauss, ops, speed_ratio), ops)

    def d_residual_d_h0(self, y: np.ndarray, g_nodes: np.ndarray, g_gauss: np.ndarray,
                        ops: LayerOperators, speed_ratio: float) -> np.ndarray:
        f = self._film(y, g_nodes, g_gauss, ops, speed_ratio)
        wl, wr, _, _ = self._sensitivities(f)
        dd = np.zeros(self.n + 1)  # d(deflection)/dH0 at the nodes (dg/dH0 = 2)
        if ops.dt is not None:
            dd = ops.dt @ (2.0 * f["tau_h"])
        return 2.0 * (wl + wr) + wl * dd[:-1] + wr * dd[1:]


# ---------------------------------------------------------------------------- Newton's solves
class LayerJacobian:
    """The exact Jacobian of :class:`LayerFlux` at one state, as an operator.

    ``J v = Dd v + wl (Dv)_i + wr (Dv)_{i+1} + (dU/2) Ds v + col_q v_q`` with
    ``D v = Dp v + Dt (dtau/dh Dp v)`` (every term in double precision, O(n^2): one pass
    over Dp, one over Dt for two vectors, Ds v from them; :meth:`LayerOperators.stretch_from`);
    :meth:`dense` is the matrix of
    :meth:`LayerFlux.jacobian` (also what ``numpy.asarray`` gives, so the bordered
    systems of the continuation take it as a matrix); :meth:`preconditioner` an
    approximate solve with it (single precision LU).
    """

    def __init__(self, flux: LayerFlux, f: dict[str, Any], ops: LayerOperators) -> None:
        self.flux, self.f, self.ops = flux, f, ops
        n = flux.n
        self.shape = (n, n)
        wl, wr, dq, du = flux._sensitivities(f)
        self.wl, self.wr, self.half_du = wl, wr, 0.5 * du
        #: d(shear)/d(film) at the nodes (None without the shear traction)
        self.tau_h: np.ndarray | None = f.get("tau_h")
        self.col_q = dq
        if ops.dt is not None:
            v = f["dt_tau_q"]  # = ops.dt @ f["tau_q"]
            self.col_q = dq + wl * v[:-1] + wr * v[1:]
        self._dense: np.ndarray | None = None

    def dense(self) -> np.ndarray:
        """The dense Jacobian (:meth:`LayerFlux.jacobian`), formed once."""
        if self._dense is None:
            self._dense = self.flux._dense_jacobian(self.f, self.ops)
        return self._dense

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        a = self.dense()
        return a if dtype is None else a.astype(dtype)

    def matvec(self, v: np.ndarray) -> np.ndarray:
        """J v, exact in double precision."""
        flux, ops, n = self.flux, self.ops, self.flux.n
        full = np.zeros(n + 1)
        full[1:n] = v[: n - 1]
        dp_v = ops.dp @ full
        dv, ds_v = dp_v, None
        if ops.dt is not None:
            assert self.tau_h is not None  # the shear operator comes with its derivative
            if ops.inv_arc is not None:  # dt v and dt (dtau/dh dp v) in one pass over dt
                dt_v, dt_shear = (ops.dt @ np.column_stack([full, self.tau_h * dp_v])).T
                ds_v = ops.stretch_from(dt_v, dp_v)
            else:
                dt_shear = ops.dt @ (self.tau_h * dp_v)
            dv = dp_v + dt_shear
        out = flux.dd_scale * np.diff(full) + self.wl * dv[:-1] + self.wr * dv[1:] \
            + self.col_q * v[n - 1]
        if ops.ds is not None:
            out += self.half_du * (ops.ds @ full if ds_v is None else ds_v)
        return out

    def preconditioner(self) -> Any:
        """``b -> J^-1 b`` approximately: this Jacobian formed and LU-factorised in single
        precision (half the time of the double LU; the products of the Krylov solve are
        exact, so only its iteration count depends on the rounding). None if that LU is
        singular."""
        from scipy.linalg import lapack

        flux, ops, n = self.flux, self.ops, self.flux.n
        f32 = np.float32
        a = ops.dp32
        assert a is not None  # the single-precision copies are made with the operators
        if ops.dt32 is not None:
            assert self.tau_h is not None
            a = a + (ops.dt32 * self.tau_h.astype(f32)) @ ops.dp32
        m = np.empty((n, n), dtype=f32)
        mp = m[:, : n - 1]
        np.multiply(a[:-1], self.wl.astype(f32)[:, None], out=mp)
        mp += a[1:] * self.wr.astype(f32)[:, None]
        if ops.ds32 is not None:
            mp += ops.ds32 * self.half_du.astype(f32)[:, None]
        mp[flux._dd_rows, flux._dd_cols] += flux._dd_vals.astype(f32)
        m[:, n - 1] = self.col_q
        # LAPACK sees the C-ordered m as its transpose (no copy): factorise m^T, solve with
        # the transpose of its factors
        lu, piv, info = lapack.sgetrf(m.T, overwrite_a=True)
        if info != 0:
            return None

        def solve(b: np.ndarray) -> np.ndarray:
            return np.asarray(lapack.sgetrs(lu, piv, b.astype(f32), trans=1)[0], dtype=float)

        return solve


def fgmres(matvec: Any, precondition: Any, b: np.ndarray, rtol: float,
           max_iterations: int) -> tuple[np.ndarray | None, int]:
    """Flexible GMRES (Saad 1993) for ``A x = b`` from x = 0: right preconditioning with
    the preconditioned vectors kept, so the preconditioner need not be an exact linear
    map (a single-precision LU is not). Classical Gram-Schmidt, repeated where it
    cancelled (the new vector lost more than half its norm: "twice is enough"), Givens
    rotations. Returns (x, iterations) once the residual is at most ``rtol ||b||``, or
    (None, iterations) if it is not within ``max_iterations``."""
    beta = float(np.linalg.norm(b))
    if not math.isfinite(beta):
        return None, 0
    if beta == 0.0:
        return np.zeros_like(b), 0
    m = max_iterations
    V = np.empty((m + 1, b.size))
    Z = np.empty((m, b.size))
    R = np.zeros((m, m))          # the rotated Hessenberg matrix: upper triangular
    cs: list[float] = []
    sn: list[float] = []
    g = [beta]                    # the rotated right-hand side beta e_1
    V[0] = b / beta
    for j in range(m):
        Z[j] = precondition(V[j])
        w = matvec(Z[j])
        basis = V[: j + 1]
        before = float(np.linalg.norm(w))
        h = basis @ w
        w -= h @ basis
        hn = float(np.linalg.norm(w))
        if hn < 0.5 * before:     # cancellation: orthogonalise once more
            h2 = basis @ w
            w -= h2 @ basis
            h += h2
            hn = float(np.linalg.norm(w))
        col = h.tolist()
        for i in range(j):        # the rotations so far
            col[i], col[i + 1] = (cs[i] * col[i] + sn[i] * col[i + 1],
                                  cs[i] * col[i + 1] - sn[i] * col[i])
        r = math.hypot(col[j], hn)
        if not (math.isfinite(r) and r > 0.0):
            return None, j + 1
        cs.append(col[j] / r)
        sn.append(hn / r)
        col[j] = r
        R[: j + 1, j] = col
        g.append(-sn[j] * g[j])
        g[j] *= cs[j]
        if abs(g[j + 1]) <= rtol * beta or hn == 0.0:
            from scipy.linalg import solve_triangular

            y = solve_triangular(R[: j + 1, : j + 1], np.array(g[: j + 1]),
                                 check_finite=False)
            x = y @ Z[: j + 1]
            return (x, j + 1) if np.all(np.isfinite(x)) else (None, j + 1)
        V[j + 1] = w / hn
    return None, m


def dense_lu_solve(jac: Any, rhs: np.ndarray) -> np.ndarray:
    """LAPACK LU (double precision) for a dense or densely filled sparse matrix."""
    import scipy.linalg as sla
    import scipy.sparse as sp

    a = jac.toarray() if sp.issparse(jac) else np.asarray(jac)
    return np.asarray(sla.lu_solve(sla.lu_factor(a, check_finite=False), rhs,
                                   check_finite=False))


class LayerLinearSolver:
    """Newton's linear solves for the layer cover (one per problem: it keeps a
    preconditioner from one solve to the next).

    Given a :class:`LayerJacobian`, solves ``J x = b`` by :func:`fgmres` with the exact
    product ``J v`` to ``rtol`` (1e-10: every Newton step is the exact one to that, so
    Newton's iterates, its quadratic rate and its answer are those of the direct solve),
    preconditioned by the single-precision LU of a Jacobian met earlier (this Newton
    iteration's or an earlier one's, of this point or the one before on a branch). The
    LU is refreshed at the current Jacobian when the last solve needed more than
    ``refresh_after`` iterations, or when a solve does not converge within
    ``max_iterations`` (then retried once); if it still does not, the dense Jacobian and
    a double-precision LU (the reference path). Any other matrix (the bordered systems
    of pseudo-arclength steps, prescribed load) goes to the dense LU.

    ``stats`` counts the solves, the Krylov iterations, the preconditioners built and
    the dense solves.
    """

    rtol = 1e-10
    max_iterations = 30
    refresh_after = 6

    def __init__(self) -> None:
        self._precondition: Any = None
        self._stale = True
        self.stats = {"solves": 0, "krylov_iterations": 0, "preconditioners": 0, "dense": 0}

    def _refresh(self, jac: LayerJacobian) -> None:
        self._precondition = jac.preconditioner()
        self._stale = self._precondition is None
        self.stats["preconditioners"] += 1

    def _krylov(self, jac: LayerJacobian, rhs: np.ndarray) -> np.ndarray | None:
        if self._precondition is None:
            return None
        x, its = fgmres(jac.matvec, self._precondition, rhs, self.rtol, self.max_iterations)
        self.stats["krylov_iterations"] += its
        self._stale = x is None or its > self.refresh_after
        return x

    def __call__(self, jac: Any, rhs: np.ndarray) -> np.ndarray:
        self.stats["solves"] += 1
        if not isinstance(jac, LayerJacobian):
            self.stats["dense"] += 1
            return dense_lu_solve(jac, rhs)
        fresh = self._stale
        if fresh:
            self._refresh(jac)
        x = self._krylov(jac, rhs)
        if x is None and not fresh:  # an old preconditioner: once more with this Jacobian's
            self._refresh(jac)
            x = self._krylov(jac, rhs)
        if x is None:
            self._stale = True
            self.stats["dense"] += 1
            x = dense_lu_solve(jac.dense(), rhs)
        return x
