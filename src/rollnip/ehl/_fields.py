r"""Solid fields of the rolling cover for output: strain, Cauchy stress, histories, pressure.

Plain numpy functions over arrays shaped ``(element, quadrature point, ...)``
(any leading axes), plus :func:`cover_fields` that gathers them for a
:class:`rollnip.cover.RollingCoverProblem` state and :func:`cell_data` (the
element means written to the cover VTU by :meth:`NipResult.write_vtu`).

Plane strain (``F_zz = 1``), 3x3 tensors with the zz row and column; for
Christensen's incompressible law (:mod:`rollnip.cover._christensen`; any other
cover law gives its own ``P`` and ``P_zz``, :mod:`rollnip.cover._laws`)::

    F = Fh = I + grad_X u                    (reference configuration X)
    E = (F^T F - I) / 2                      Green-Lagrange, E_zz = 0
    S = beta0 I + sum_k beta_k (E - H_k)     S_zz = beta0 (E_zz = H_zz = 0)
    P = F S - pi cof(F)                      first Piola stress of the weak form
    sigma = P F^T / J = F S F^T / J - pi I,  sigma_zz = beta0 / J - pi

with ``J = det F``. The discrete incompressibility holds weakly
(``int (J - 1) psi dX = 0`` for the P1 ``psi``), so ``J`` is 1 only to the
discretisation error at a point, exactly in the element mean
(quadrature-weighted). ``sigma`` is the Cauchy stress of the discrete first
Piola stress (the same as :attr:`RollingCoverResult.stress`). Histories
``H_k`` are strain-like tensors of the reference configuration (stored in the
local basis ``(e_t, e_R)``; here turned to Cartesian components).

**Units**: stresses (``sigma``, ``pi``) in the cover law's stress scale
(``beta0 + sum_k beta_k`` for Christensen's law), the unit the cover solver works
in. The coupled model loads the cover with ``Es`` times the liquid traction, so a
liquid stress in ``mu V / R`` is the cover stress divided by ``Es`` (``Es = 0``:
the rigid cover, stress-free). ``pi`` is the law's unloaded pressure in the unloaded state
(``beta0`` for Christensen's law, ``sigma = 0``); the mean stress is ``tr(sigma) / 3``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..fem._element import NODE_COORDS, gauss_legendre, map_to_physical, shape_q2, shape_q2_grad

__all__ = [
    "cauchy_stress",
    "cell_data",
    "cover_fields",
    "cover_surface_traction",
    "deformation_gradient",
    "element_mean",
    "from_gauss_points",
    "gauss_extrapolation",
    "green_lagrange_strain",
    "local_to_cartesian",
    "plane_strain_3x3",
]


def _det2(F: np.ndarray) -> np.ndarray:
    return F[..., 0, 0] * F[..., 1, 1] - F[..., 0, 1] * F[..., 1, 0]


def deformation_gradient(u_e: np.ndarray, X_e: np.ndarray,
                         points: np.ndarray | None = None) -> np.ndarray:
    """``F = I + grad_X u`` at reference ``points (n, 2)`` (default the 3x3 Gauss points).

    ``u_e, X_e (..., 9, 2)`` nodal displacements and reference positions; returns
    ``(..., n, 2, 2)``.
    """
    if points is None:
        from ..fem._element import Q2

        N, dN = Q2.shape, Q2.dshape
    else:
        N, dN = shape_q2(points), shape_q2_grad(points)
    _, _, _, grad = map_to_physical(np.asarray(X_e, dtype=float), N, dN)
    return np.eye(2) + np.einsum("...ai,...qaj->...qij", u_e, grad)


def green_lagrange_strain(F: np.ndarray) -> np.ndarray:
    """``E = (F^T F - I) / 2`` of ``F (..., d, d)`` (any d)."""
    F = np.asarray(F, dtype=float)
    return 0.5 * (np.swapaxes(F, -1, -2) @ F - np.eye(F.shape[-1]))


def plane_strain_3x3(T: np.ndarray, zz: Any = 0.0) -> np.ndarray:
    """In-plane ``T (..., 2, 2)`` with ``T_zz = zz`` (broadcast) as ``(..., 3, 3)``."""
    T = np.asarray(T, dtype=float)
    out = np.zeros(T.shape[:-2] + (3, 3))
    out[..., :2, :2] = T
    out[..., 2, 2] = zz
    return out


def local_to_cartesian(h: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Symmetric tensors from local components ``h (..., 3)`` = ``(tt, tR, RR)``.

    ``Q (..., 2, 2)`` the local basis ``[e_t | e_R]`` (columns); returns the
    Cartesian ``Q h Q^T (..., 2, 2)``. ``h`` may carry a mode axis before its
    last axis that ``Q`` lacks: ``h (ne, nq, K, 3)``, ``Q (ne, nq, 2, 2)``.
    """
    h = np.asarray(h, dtype=float)
    Q = np.asarray(Q, dtype=float)
    m = np.stack([np.stack([h[..., 0], h[..., 1]], -1),
                  np.stack([h[..., 1], h[..., 2]], -1)], -2)
    if m.ndim == Q.ndim + 1:  # a mode axis
        Q = Q[..., None, :, :]
    return Q @ m @ np.swapaxes(Q, -1, -2)


def cauchy_stress(F: np.ndarray, pi: np.ndarray, H: np.ndarray, beta0: float,
                  betas: Any) -> np.ndarray:
    """Plane-strain Cauchy stress ``(..., 3, 3)`` of Christensen's law (module docstring).

    ``F (..., 2, 2)``, ``pi (...)``, ``H (..., K, 2, 2)`` Cartesian histories,
    ``betas (K,)``; ``sigma = F S F^T / J - pi I``, ``sigma_zz = beta0 / J - pi``.
    """
    F = np.asarray(F, dtype=float)
    pi = np.asarray(pi, dtype=float)
    betas = np.atleast_1d(np.asarray(betas, dtype=float))
    E = green_lagrange_strain(F)
    S = beta0 * np.eye(2) + np.einsum("k,...kij->...ij", betas, E[..., None, :, :] - H)
    J = _det2(F)
    sig = F @ S @ np.swapaxes(F, -1, -2) / J[..., None, None] - pi[..., None, None] * np.eye(2)
    return plane_strain_3x3(sig, beta0 / J - pi)


def element_mean(values: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Quadrature-weighted mean over axis 1: ``values (ne, nq, ...)``, ``weights (ne, nq)``.

    With ``weights = w_q det(dX/dxi)`` this is the L2 projection onto constants
    (the element average over the reference element).
    """
    v = np.asarray(values, dtype=float)
    w = np.asarray(weights, dtype=float)
    wb = w.reshape(w.shape + (1,) * (v.ndim - 2))
    return np.sum(wb * v, axis=1) / np.sum(w, axis=1).reshape((-1,) + (1,) * (v.ndim - 2))


_G3 = gauss_legendre(3)[0]


def _lagrange_gauss(s: np.ndarray) -> np.ndarray:
    """1D Lagrange functions through the 3 Gauss points at ``s (n,)``: ``(n, 3)``."""
    s = np.asarray(s, dtype=float)[:, None]
    g = _G3
    out = np.ones((s.shape[0], 3))
    for i in range(3):
        for j in range(3):
            if j != i:
                out[:, i] *= (s[:, 0] - g[j]) / (g[i] - g[j])
    return out


def gauss_extrapolation(points: np.ndarray) -> np.ndarray:
    """``(n, 9)`` matrix taking values at the 3x3 Gauss points (``q = i + 3 j``) to
    reference ``points (n, 2)``: the biquadratic interpolant through the Gauss points
    (exact for Q2 fields; outside the Gauss box it extrapolates, e.g. to the nodes)."""
    p = np.atleast_2d(np.asarray(points, dtype=float))
    lx, ly = _lagrange_gauss(p[:, 0]), _lagrange_gauss(p[:, 1])
    return (ly[:, :, None] * lx[:, None, :]).reshape(p.shape[0], 9)


def from_gauss_points(values: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Gauss-point ``values (ne, 9, ...)`` interpolated to ``points (n, 2)``: ``(ne, n, ...)``."""
    return np.einsum("nq,eq...->en...", gauss_extrapolation(points), values)


def cover_fields(problem: Any, x_cover: np.ndarray, material: Any = None
                 ) -> dict[str, np.ndarray]:
    """Solid fields at the Gauss points of a :class:`RollingCoverProblem` state ``x_cover``.

    Returns ``F (ne, 9, 2, 2)``, ``J (ne, 9)``, ``green_lagrange_strain`` and
    ``cauchy_stress`` ``(ne, 9, 3, 3)`` (the cover law's, from the solver's
    quadrature fields: in-plane ``P F^T / J``, ``zz = Pzz / J - pi``),
    ``history (ne, 9, K, 3, 3)`` (Cartesian, zz = 0; ``K = 0`` for a law without
    history), ``solid_pressure (ne, 9)`` (``pi``), ``weights (ne, 9)``, ``points``
    (reference Gauss points). ``material`` (a :class:`CoverLaw` or
    :class:`PronySeries` of the same kind) overrides the problem's law (a result of
    a parameter continuation that shares the problem object). For Christensen's law
    the stress equals :func:`cauchy_stress` of these fields (tested).
    """
    q = problem.quadrature_fields(x_cover, material)
    F = q["F"]
    H = local_to_cartesian(q["history"], q["Q"])
    return {
        "F": F, "J": _det2(F), "green_lagrange_strain": plane_strain_3x3(green_lagrange_strain(F)),
        "cauchy_stress": plane_strain_3x3(q["cauchy"], q["cauchy_zz"]),
        "history": plane_strain_3x3(H), "solid_pressure": q["pi"], "weights": q["weights"],
        "points": q["points"],
    }


def cell_data(fields: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Element means of :func:`cover_fields` for a VTU: tensors as 9 components
    (row-major xx, xy, xz, yx, ..., zz), one ``history_mode_k`` per mode."""
    w = fields["weights"]
    ne = w.shape[0]
    out = {name: element_mean(fields[name], w).reshape(ne, 9)
           for name in ("cauchy_stress", "green_lagrange_strain")}
    hist = element_mean(fields["history"], w)  # (ne, K, 3, 3)
    for k in range(hist.shape[1]):
        out[f"history_mode_{k}"] = hist[:, k].reshape(ne, 9)
    out["solid_pressure"] = element_mean(fields["solid_pressure"], w)
    return out


_TOP_NODES = NODE_COORDS[6:9]  # (xi, eta) = (-1, 1), (0, 1), (1, 1)


def cover_surface_traction(problem: Any, fields: dict[str, np.ndarray]) -> np.ndarray:
    """First Piola traction ``P N`` on the cover surface at its nodes ``(2 n_t + 1, 2)``.

    ``P = J sigma F^-T`` is extrapolated from the Gauss points of the surface
    elements to their top-edge nodes (:func:`gauss_extrapolation`, O(h^2) in the
    stress) and averaged at shared element ends; ``N`` is the outward reference
    normal. Per unit reference length, cover stress units: the load of the coupled
    model is ``Es`` times the interface multiplier
    (:meth:`CoupledNipProblem.interface_traction`).
    """
    mesh = problem.mesh
    se = mesh.surface_elements
    F = fields["F"][se]
    sig = fields["cauchy_stress"][se][..., :2, :2]
    J = _det2(F)
    Finv_T = np.swapaxes(np.linalg.inv(F), -1, -2)
    P = J[..., None, None] * sig @ Finv_T  # (n_t, 9, 2, 2)
    Pt = from_gauss_points(P, _TOP_NODES)  # (n_t, 3, 2, 2)
    Xt = problem.X[se][:, 6:9]
    _, Q = mesh.local_basis(Xt)
    t = np.einsum("enij,enj->eni", Pt, Q[..., 1])  # N = e_R
    n = 2 * mesh.n_t + 1
    idx = 2 * np.arange(mesh.n_t)[:, None] + np.arange(3)
    out = np.zeros((n, 2))
    cnt = np.zeros(n)
    np.add.at(out, idx, t)
    np.add.at(cnt, idx, 1.0)
    return out / cnt[:, None]


# --------------------------------------------------------------------- profile extremes
