"""Exact linear-elastic solutions of a bonded incompressible layer (test helpers).

Layer ``0 <= y <= L`` bonded at ``y = 0`` (u = v = 0), loaded at ``y = L``
by a normal pressure p(x) (pushing in) and a shear traction tau(x) along x.
Linear incompressible elasticity with shear modulus G:
``G lap(u) = grad(pi)``, ``div u = 0``. Stream function
``psi = phi(y) e^{ikx}`` (u = psi_y, v = -psi_x), biharmonic:
``phi = (A + B y) cosh(ky) + (C + D y) sinh(ky)``. With
``pi = G (phi''' - k^2 phi') / (ik) e^{ikx}`` from x-momentum, the surface
conditions are::

    sigma_xy = G (phi'' + k^2 phi)              = tau^
    ik sigma_yy = -G (phi''' - 3 k^2 phi')      = -ik p^

and the outward displacement is ``w^ = v^(L) = -ik phi(L)``. The 4x4
system is solved per wavenumber (exact to round-off); the physical-space
response to a localized load is the inverse FFT on a long periodic box.
"""

from __future__ import annotations

import numpy as np


def _derivs(k: float, y: float) -> np.ndarray:
    """Rows phi, phi', phi'', phi''' at y for the basis (A, B, C, D)."""
    c, s = np.cosh(k * y), np.sinh(k * y)
    return np.array([
        [c, y * c, s, y * s],
        [k * s, c + k * y * s, k * c, s + k * y * c],
        [k * k * c, 2 * k * s + k * k * y * c, k * k * s, 2 * k * c + k * k * y * s],
        [k**3 * s, 3 * k * k * c + k**3 * y * s, k**3 * c, 3 * k * k * s + k**3 * y * c],
    ])


def layer_transfer(k: np.ndarray, L: float, G: float) -> dict[str, np.ndarray]:
    """Surface displacements per unit load at wavenumbers k (any sign).

    Keys ``wp, wt`` (outward displacement per unit pressure / shear) and
    ``up, ut`` (displacement along x per unit pressure / shear).
    """
    k = np.atleast_1d(np.asarray(k, dtype=float))
    out = {key: np.zeros(k.shape, dtype=complex) for key in ("wp", "wt", "up", "ut")}
    for n, kk in enumerate(k):
        if kk == 0.0:  # uniform load: simple shear tau L / G; a pressure does nothing
            out["ut"][n] = L / G
            continue
        d0, dL = _derivs(kk, 0.0), _derivs(kk, L)
        M = np.array([d0[0], d0[1], G * (dL[2] + kk * kk * dL[0]),
                      -G * (dL[3] - 3 * kk * kk * dL[1])], dtype=complex)
        for rhs, tag in (([0, 0, 0, -1j * kk], "p"), ([0, 0, 1, 0], "t")):
            coef = np.linalg.solve(M, np.array(rhs, dtype=complex))
            out["w" + tag][n] = -1j * kk * (dL[0] @ coef)
            out["u" + tag][n] = dL[1] @ coef
    return out


def layer_surface_displacement(x: np.ndarray, pressure, L: float, G: float, shear=None,
                               box: float = 40.0, n: int = 2**14,
                               tangential: bool = False) -> np.ndarray:
    """Outward (or, with ``tangential``, along-x) surface displacement at points x.

    ``pressure(x)`` and ``shear(x)`` are localized near 0 (periodic box of
    length ``box``).
    """
    xs = (np.arange(n) - n // 2) * (box / n)
    k = 2 * np.pi * np.fft.fftfreq(n, d=box / n)
    T = layer_transfer(k, L, G)
    key = "u" if tangential else "w"
    hat = T[key + "p"] * np.fft.fft(np.fft.ifftshift(pressure(xs)))
    if shear is not None:
        hat = hat + T[key + "t"] * np.fft.fft(np.fft.ifftshift(shear(xs)))
    w = np.real(np.fft.fftshift(np.fft.ifft(hat)))
    return np.interp(x, xs, w)
