r"""Constitutive laws of the rubber cover: Christensen's model and its limits.

Pure functions of arrays (no hidden state), JAX-traceable so that exact
Jacobians come by automatic differentiation, vectorized over any leading
shape (element, quadrature point, ...). Tensors are 2x2 (plane strain,
``F_zz = 1``) in the last two axes; relaxation modes are the axis just
before them in history arrays, shaped ``(..., K, 2, 2)``.

Christensen (1980), the paper's eq. 3, written for steady rolling on the
stress-free reference annulus (docs/physics.md, section 3.3)::

    sigma = -pi I + Fh [beta0 I + sum_k beta_k (Eh - Hh_k)] Fh^T
    Eh    = (Fh^T Fh - I) / 2
    Hh_k(t) = (1/lambda_k) int_0^inf exp(-s/lambda_k) Eh(t - s) ds

``Fh = I + grad_X u`` (the true deformation gradient is Fh times the rigid
rotation of the roll, which drops out of every objective quantity). Hh_k
obeys ``lambda_k dHh_k/dt + Hh_k = Eh`` along a material path; its exact
discrete form between two states ``dt`` apart, with Eh linear in between, is
(:func:`update_history`)::

    H1 = a H0 + (w - a) E0 + (1 - w) E1,   a = exp(-dt/lambda),
                                           w = (lambda/dt) (1 - a)

exact for linear Eh, second order otherwise, unconditionally stable; the
coefficients are evaluated without cancellation for ``dt/lambda -> 0``
(series) and are finite for ``dt/lambda -> inf`` (a = w = 0, H1 = E1).

Limits and alternatives (each is ``-pi I`` plus an extra stress):

* De -> inf (lambda -> inf, Hh = 0): ``beta0 B + sum beta_k Fh Eh Fh^T``,
  small-strain shear modulus ``beta0 + sum beta_k / 2``
  (:func:`elastic_stress`).
* De -> 0 (Hh = Eh): neo-Hookean ``beta0 B``, modulus beta0
  (:func:`neo_hookean_stress`).
* Mooney-Rivlin ``2 c1 B - 2 c2 B^-1``, modulus ``2 (c1 + c2)``
  (:func:`mooney_rivlin_stress`; the paper writes it
  ``beta0 B + beta1 B^-1`` with beta1 <= 0).

In the weak form the first Piola stress is ``P = Fh S - pi cof(Fh)`` with
``S = beta0 I + sum beta_k (Eh - Hh_k)`` and ``cof(F) = det(F) F^-T``
(:func:`piola_stress`); ``P Fh^T = sigma`` where ``det Fh = 1``.

Scales: stresses in units of ``beta0 + sum beta_k`` (docs/physics.md, section 1),
times in R/V (so lambda_k is the Deborah number De_k); any consistent units
work, nothing here depends on the scaling.
"""

from __future__ import annotations

from typing import Any

import jax.numpy as jnp

from . import _jax  # noqa: F401  (float64 before any array is made)

ArrayLike = Any

__all__ = [
    "christensen_extra_stress",
    "christensen_step",
    "christensen_stress",
    "cofactor",
    "elastic_stress",
    "from_polar",
    "green_strain",
    "history_along_path",
    "history_coefficients",
    "left_cauchy_green",
    "mooney_rivlin_stress",
    "neo_hookean_stress",
    "piola_stress",
    "polar_basis",
    "to_polar",
    "update_history",
]

_SERIES_SWITCH = 1e-2  # below this dt/lambda the coefficients come from their series


def _t(a: ArrayLike) -> ArrayLike:
    return jnp.swapaxes(a, -1, -2)


def _eye(like: ArrayLike) -> ArrayLike:
    return jnp.eye(2, dtype=jnp.result_type(like, float))


def green_strain(F: ArrayLike) -> ArrayLike:
    """Green-Lagrange strain ``(F^T F - I)/2`` of ``F`` shaped (..., 2, 2)."""
    F = jnp.asarray(F)
    return 0.5 * (_t(F) @ F - _eye(F))


def left_cauchy_green(F: ArrayLike) -> ArrayLike:
    """``B = F F^T``."""
    F = jnp.asarray(F)
    return F @ _t(F)


def cofactor(F: ArrayLike) -> ArrayLike:
    """Cofactor ``det(F) F^-T`` of a 2x2 tensor (polynomial in F, no inverse)."""
    F = jnp.asarray(F)
    return jnp.stack(
        [jnp.stack([F[..., 1, 1], -F[..., 1, 0]], -1),
         jnp.stack([-F[..., 0, 1], F[..., 0, 0]], -1)], -2)


def polar_basis(angle: ArrayLike) -> ArrayLike:
    """Rotation ``Q = [e_1 | e_2]`` (columns) of the local basis, angle from the x axis.

    For the rolling cover, ``e_1 = e_R`` and ``e_2`` the direction of motion;
    the cover module builds Q itself from positions, this helper is the
    plain rotation by ``angle``.
    """
    c, s = jnp.cos(angle), jnp.sin(angle)
    return jnp.stack([jnp.stack([c, -s], -1), jnp.stack([s, c], -1)], -2)


def to_polar(T: ArrayLike, Q: ArrayLike) -> ArrayLike:
    """Components ``Q^T T Q`` of a Cartesian tensor in the local basis Q (columns)."""
    return _t(Q) @ T @ Q


def from_polar(T: ArrayLike, Q: ArrayLike) -> ArrayLike:
    """Cartesian components ``Q T Q^T`` of local-basis components T."""
    return Q @ T @ _t(Q)


def history_coefficients(dt: ArrayLike, lam: ArrayLike) -> tuple[Any, Any, Any]:
    """Coefficients ``(a, w - a, 1 - w)`` of the exact exponential history update.

    ``x = dt/lam`` may be 0 (lam = inf: the history is frozen, a = 1) or inf
    (lam = 0: H1 = E1). Series are used for x < 1e-2 (no cancellation in
    1 - w); the ``where`` guards keep derivatives finite.
    """
    dt = jnp.asarray(dt, dtype=float)
    lam = jnp.asarray(lam, dtype=float)
    x = dt / lam
    small = x < _SERIES_SWITCH
    xs = jnp.where(small, 1.0, x)
    xm = jnp.where(small, x, 0.0)
    a = jnp.exp(-x)
    one_minus_a = -jnp.expm1(-x)
    c_direct = (xs + jnp.expm1(-xs)) / xs
    c_series = xm * (1 / 2 - xm * (1 / 6 - xm * (1 / 24 - xm * (1 / 120 - xm / 720))))
    c = jnp.where(small, c_series, c_direct)  # 1 - w
    # lam = 0 gives x = inf: c_direct = (inf - 1)/inf = nan, fix it to 1
    c = jnp.where(jnp.isinf(x), 1.0, c)
    b = one_minus_a - c  # w - a
    return a, b, c


def update_history(H0: ArrayLike, E0: ArrayLike, E1: ArrayLike, dt: ArrayLike,
                   lam: ArrayLike) -> ArrayLike:
    """One exact step ``H1 = a H0 + (w - a) E0 + (1 - w) E1`` for every mode.

    Shapes: ``H0`` (..., K, 2, 2); ``E0, E1`` (..., 2, 2); ``dt`` (...) or
    scalar; ``lam`` (K,). Returns (..., K, 2, 2).
    """
    a, b, c = history_coefficients(jnp.asarray(dt)[..., None], lam)
    a, b, c = (v[..., None, None] for v in (a, b, c))
    return a * H0 + b * E0[..., None, :, :] + c * E1[..., None, :, :]


def history_along_path(E: ArrayLike, dt: ArrayLike, lam: ArrayLike,
                       H_entry: ArrayLike | None = None,
                       E_entry: ArrayLike | None = None) -> ArrayLike:
    """Histories at a sequence of states met along a material path (pure scan).

    ``E`` (N, ..., 2, 2): strains at the successive points; ``dt`` (N, ...):
    time from the previous point (the first from the entry state). The entry
    state is relaxed and undeformed unless ``H_entry`` (..., K, 2, 2) and
    ``E_entry`` (..., 2, 2) are given. Returns (N, ..., K, 2, 2).
    """
    import jax

    E = jnp.asarray(E, dtype=float)
    lam = jnp.atleast_1d(jnp.asarray(lam, dtype=float))
    K = lam.shape[0]
    if E_entry is None:
        E_entry = jnp.zeros(E.shape[1:])
    if H_entry is None:
        H_entry = jnp.zeros(E.shape[1:-2] + (K, 2, 2))

    def step(carry: tuple[Any, Any], inp: tuple[Any, Any]) -> tuple[tuple[Any, Any], Any]:
        H0, E0 = carry
        E1, d = inp
        H1 = update_history(H0, E0, E1, d, lam)
        return (H1, E1), H1

    _, H = jax.lax.scan(step, (jnp.asarray(H_entry), jnp.asarray(E_entry)),
                        (E, jnp.asarray(dt, dtype=float)))
    return H


def _second_piola_like(F: ArrayLike, H: ArrayLike, beta0: ArrayLike,
                       betas: ArrayLike) -> ArrayLike:
    """``S = beta0 I + sum_k beta_k (E - H_k)`` with E the Green strain of F."""
    E = green_strain(F)
    betas = jnp.atleast_1d(jnp.asarray(betas, dtype=float))
    mem = jnp.einsum("k,...kij->...ij", betas, E[..., None, :, :] - H)
    return beta0 * _eye(E) + mem


def christensen_extra_stress(F: ArrayLike, H: ArrayLike, beta0: ArrayLike,
                             betas: ArrayLike) -> ArrayLike:
    """``F [beta0 I + sum_k beta_k (E - H_k)] F^T`` (Cauchy stress without -pi I).

    ``F`` (..., 2, 2); ``H`` (..., K, 2, 2) Cartesian components at the same
    point; ``betas`` (K,).
    """
    F = jnp.asarray(F)
    return F @ _second_piola_like(F, H, beta0, betas) @ _t(F)


def christensen_stress(F: ArrayLike, pi: ArrayLike, H: ArrayLike, beta0: ArrayLike,
                       betas: ArrayLike) -> ArrayLike:
    """Cauchy stress of Christensen's model, ``-pi I + F [beta0 I + sum beta_k (E - H_k)] F^T``."""
    ext = christensen_extra_stress(F, H, beta0, betas)
    return ext - jnp.asarray(pi)[..., None, None] * _eye(ext)


def christensen_step(F1: ArrayLike, pi: ArrayLike, E0: ArrayLike, H0: ArrayLike,
                     dt: ArrayLike, beta0: ArrayLike, betas: ArrayLike,
                     lams: ArrayLike) -> tuple[Any, Any]:
    """Strain and upstream history in, stress and history out.

    ``E0, H0``: strain and histories at the upstream state (same basis as
    F1's strain, e.g. both Cartesian for a point that does not rotate, or
    the caller rotates); ``dt``: time since it. Returns ``(sigma, H1)``.
    """
    E1 = green_strain(F1)
    H1 = update_history(H0, E0, E1, dt, lams)
    return christensen_stress(F1, pi, H1, beta0, betas), H1


def piola_stress(F: ArrayLike, pi: ArrayLike, H: ArrayLike, beta0: ArrayLike,
                 betas: ArrayLike) -> ArrayLike:
    """First Piola stress ``P = F S - pi cof(F)`` of Christensen's model (weak form)."""
    F = jnp.asarray(F)
    S = _second_piola_like(F, H, beta0, betas)
    return F @ S - jnp.asarray(pi)[..., None, None] * cofactor(F)


def elastic_stress(F: ArrayLike, pi: ArrayLike, beta0: ArrayLike, betas: ArrayLike) -> ArrayLike:
    """De -> inf limit: ``-pi I + beta0 B + (sum beta_k) F E F^T``."""
    F = jnp.asarray(F)
    b1 = jnp.sum(jnp.atleast_1d(jnp.asarray(betas, dtype=float)))
    ext = beta0 * left_cauchy_green(F) + b1 * (F @ green_strain(F) @ _t(F))
    return ext - jnp.asarray(pi)[..., None, None] * _eye(ext)


def neo_hookean_stress(F: ArrayLike, pi: ArrayLike, G: ArrayLike) -> ArrayLike:
    """Incompressible neo-Hookean ``-pi I + G B`` (De -> 0 limit with G = beta0)."""
    B = left_cauchy_green(F)
    return G * B - jnp.asarray(pi)[..., None, None] * _eye(B)


def mooney_rivlin_stress(F: ArrayLike, pi: ArrayLike, c1: ArrayLike, c2: ArrayLike) -> ArrayLike:
    """Incompressible plane-strain Mooney-Rivlin ``-pi I + 2 c1 B - 2 c2 B^-1``.

    ``B^-1`` is the in-plane inverse (B_zz = 1 in plane strain); shear
    modulus ``2 (c1 + c2)``.
    """
    B = left_cauchy_green(F)
    det = B[..., 0, 0] * B[..., 1, 1] - B[..., 0, 1] * B[..., 1, 0]
    Binv = cofactor(B) / det[..., None, None]  # B symmetric: cof(B)^T = cof(B)
    return 2 * c1 * B - 2 * c2 * Binv - jnp.asarray(pi)[..., None, None] * _eye(B)
