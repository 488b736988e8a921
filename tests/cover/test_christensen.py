"""Pure-function checks of the cover's constitutive laws (docs/physics.md, section 3.3)."""

from __future__ import annotations

from decimal import Decimal, getcontext

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rollnip.cover import (
    christensen_step,
    christensen_stress,
    cofactor,
    elastic_stress,
    green_strain,
    history_along_path,
    history_coefficients,
    mooney_rivlin_stress,
    neo_hookean_stress,
    piola_stress,
    polar_basis,
    update_history,
)

RNG = np.random.default_rng(4)


def _random_incompressible_F(shape: tuple[int, ...], scale: float = 0.3) -> np.ndarray:
    """Random 2x2 deformation gradients with det = 1 (plane-strain incompressible)."""
    F = np.eye(2) + scale * RNG.standard_normal(shape + (2, 2))
    det = np.linalg.det(F)
    F[det < 0, :, 0] *= -1
    return F / np.sqrt(np.abs(np.linalg.det(F)))[..., None, None]


def _strain_path(n: int, scale: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """A smooth path of deformation gradients F(t_i), t_i in (0, 2], and the steps dt."""
    t = np.sort(RNG.uniform(0.0, 2.0, n))
    g = scale * np.sin(2 * t)
    F = np.zeros((n, 2, 2))
    F[:, 0, 0] = 1.0 + 0.5 * g
    F[:, 1, 1] = 1.0 / (1.0 + 0.5 * g)
    F[:, 0, 1] = g
    dt = np.diff(np.concatenate([[0.0], t]))
    return F, dt


def test_deborah_to_infinity_gives_the_elastic_law() -> None:
    F, dt = _strain_path(40)
    E = green_strain(F)
    beta0, betas = 0.6, np.array([0.4])
    pi = RNG.standard_normal(40)
    for lam in (np.inf, 1e12):
        H = history_along_path(E, dt, np.array([lam]))
        s = christensen_stress(F, pi, H, beta0, betas)
        np.testing.assert_allclose(s, elastic_stress(F, pi, beta0, betas), atol=1e-10)
    # the approach is first order in 1/De: a row of the rate table (test_rates.py)


def test_deborah_to_zero_gives_neo_hookean_of_modulus_beta0() -> None:
    F, dt = _strain_path(40)
    E = green_strain(F)
    pi = RNG.standard_normal(40)
    beta0, betas = 0.7, np.array([0.3])
    H = history_along_path(E, dt, np.array([0.0]))
    np.testing.assert_allclose(christensen_stress(F, pi, H, beta0, betas),
                               neo_hookean_stress(F, pi, beta0), atol=1e-13)
    H = history_along_path(E, dt, np.array([1e-9]))
    np.testing.assert_allclose(christensen_stress(F, pi, H, beta0, betas),
                               neo_hookean_stress(F, pi, beta0), atol=1e-7)


def test_single_mode_equals_multi_mode_with_one_mode() -> None:
    F, dt = _strain_path(30)
    E = green_strain(F)
    pi = np.zeros(30)
    one = christensen_stress(F, pi, history_along_path(E, dt, np.array([0.3])), 0.5,
                             np.array([0.5]))
    # the same mode split in two halves, and padded with a zero-modulus mode
    split = christensen_stress(F, pi, history_along_path(E, dt, np.array([0.3, 0.3])), 0.5,
                               np.array([0.2, 0.3]))
    padded = christensen_stress(F, pi, history_along_path(E, dt, np.array([7.0, 0.3])), 0.5,
                                np.array([0.0, 0.5]))
    np.testing.assert_allclose(split, one, atol=1e-14)
    np.testing.assert_allclose(padded, one, atol=1e-14)
    # and a genuinely different second mode changes the answer
    other = christensen_stress(F, pi, history_along_path(E, dt, np.array([7.0, 0.3])), 0.5,
                               np.array([0.1, 0.4]))
    assert float(jnp.max(jnp.abs(other - one))) > 1e-3


def test_history_update_is_exact_for_strain_linear_in_time() -> None:
    lam = np.array([0.05, 0.7, 30.0])
    t = np.sort(RNG.uniform(0.0, 3.0, 25))
    dt = np.diff(np.concatenate([[0.0], t]))
    A = RNG.standard_normal((2, 2))
    A = A + A.T
    E = t[:, None, None] * A  # relaxed, undeformed at t = 0
    H = history_along_path(E, dt, lam)
    exact = (t[:, None] - lam * (1 - np.exp(-t[:, None] / lam)))[..., None, None] * A
    np.testing.assert_allclose(H, exact, rtol=1e-12, atol=1e-14)


# second order of the history update for a smooth strain: test_rates.py


@pytest.mark.parametrize("x", [0.0, 1e-12, 1e-6, 9.99e-3, 1.001e-2, 0.5, 3.0, 50.0, 800.0,
                               np.inf])
def test_history_coefficients_are_accurate_over_all_step_ratios(x: float) -> None:
    a, b, c = (float(v) for v in history_coefficients(x, 1.0))
    if x == np.inf:
        ra, rb, rc = 0.0, 0.0, 1.0
    else:  # 50-digit decimal reference, no cancellation issue
        getcontext().prec = 50
        X = Decimal(x)
        ea = (-X).exp()
        rw = (1 - ea) / X if x > 0 else Decimal(1)
        ra, rb, rc = float(ea), float(rw - ea), float(1 - rw)
    assert a == pytest.approx(ra, rel=1e-14, abs=1e-300)
    assert c == pytest.approx(rc, rel=1e-12, abs=1e-300)
    assert b == pytest.approx(rb, rel=1e-12, abs=1e-300)
    assert a + b + c == pytest.approx(1.0, rel=1e-14)  # constant strain is preserved


def test_history_coefficients_have_finite_derivatives_at_the_limits() -> None:
    g = jax.grad(lambda d: sum(history_coefficients(d, 1.0)[i] * (i + 1) for i in range(3)))
    for d in (0.0, 1e-8, 1e-2, 1.0, 1e3):
        assert np.isfinite(float(g(d)))


def test_rigid_rotation_of_the_deformed_state_gives_zero_stress_change() -> None:
    F = _random_incompressible_F((20,))
    H = 0.1 * RNG.standard_normal((20, 2, 2, 2))
    H = H + np.swapaxes(H, -1, -2)
    pi = RNG.standard_normal(20)
    R = np.asarray(polar_basis(RNG.uniform(0, 2 * np.pi, 20)))
    for law in (
        lambda F: christensen_stress(F, pi, H, 0.4, np.array([0.35, 0.25])),
        lambda F: mooney_rivlin_stress(F, pi, 0.3, 0.1),
    ):
        s = np.asarray(law(F))
        s_rot = np.asarray(law(R @ F))
        # the material (history) components are unchanged; the stress just turns with R
        np.testing.assert_allclose(np.swapaxes(R, -1, -2) @ s_rot @ R, s, atol=1e-13)
        assert np.max(np.abs(s_rot - s)) > 1e-2  # but is not trivially the same
    np.testing.assert_allclose(green_strain(R @ F), green_strain(F), atol=1e-14)


def test_small_strain_shear_moduli() -> None:
    gam = 1e-6
    F = np.array([[1.0, gam], [0.0, 1.0]])
    b0, b1 = 0.6, 0.4
    assert float(elastic_stress(F, 0.0, b0, [b1])[0, 1]) / gam == pytest.approx(b0 + b1 / 2,
                                                                                rel=1e-5)
    assert float(neo_hookean_stress(F, 0.0, b0)[0, 1]) / gam == pytest.approx(b0, rel=1e-5)
    c1, c2 = 0.3, 0.1
    assert float(mooney_rivlin_stress(F, 0.0, c1, c2)[0, 1]) / gam == pytest.approx(
        2 * (c1 + c2), rel=1e-5)


def test_mooney_rivlin_without_second_constant_is_neo_hookean() -> None:
    F = _random_incompressible_F((10,))
    pi = RNG.standard_normal(10)
    np.testing.assert_allclose(mooney_rivlin_stress(F, pi, 0.35, 0.0),
                               neo_hookean_stress(F, pi, 0.7), atol=1e-14)


def test_plane_strain_mooney_rivlin_is_neo_hookean_up_to_the_pressure() -> None:
    # Cayley-Hamilton for det B = 1: B^-1 = tr(B) I - B, so the isotropic part goes into pi
    F = _random_incompressible_F((10,))
    pi = RNG.standard_normal(10)
    c1, c2 = 0.3, 0.15
    trB = np.trace(np.asarray(F @ np.swapaxes(F, -1, -2)), axis1=-2, axis2=-1)
    np.testing.assert_allclose(mooney_rivlin_stress(F, pi, c1, c2),
                               neo_hookean_stress(F, pi + 2 * c2 * trB, 2 * (c1 + c2)),
                               atol=1e-13)


def test_piola_stress_maps_to_cauchy_stress_for_isochoric_states() -> None:
    F = _random_incompressible_F((15,))
    H = 0.05 * RNG.standard_normal((15, 1, 2, 2))
    H = H + np.swapaxes(H, -1, -2)
    pi = RNG.standard_normal(15)
    P = piola_stress(F, pi, H, 0.5, [0.5])
    np.testing.assert_allclose(P @ np.swapaxes(F, -1, -2),
                               christensen_stress(F, pi, H, 0.5, [0.5]), atol=1e-13)
    np.testing.assert_allclose(cofactor(F), np.swapaxes(np.linalg.inv(F), -1, -2), atol=1e-12)


def test_step_function_returns_updated_history_and_its_stress() -> None:
    F = _random_incompressible_F((6,))
    E0 = green_strain(_random_incompressible_F((6,)))
    H0 = 0.1 * RNG.standard_normal((6, 2, 2, 2))
    lams = np.array([0.2, 5.0])
    s, H1 = christensen_step(F, 0.0, E0, H0, 0.3, 0.5, [0.3, 0.2], lams)
    np.testing.assert_allclose(H1, update_history(H0, E0, green_strain(F), 0.3, lams))
    np.testing.assert_allclose(s, christensen_stress(F, 0.0, H1, 0.5, [0.3, 0.2]))
    # traceable: the stress has an exact derivative with respect to F
    dsdF = jax.jacfwd(lambda F: christensen_step(F, 0.0, E0, H0, 0.3, 0.5, [0.3, 0.2],
                                                  lams)[0])(jnp.asarray(F))
    assert dsdF.shape == (6, 2, 2, 6, 2, 2) and np.all(np.isfinite(dsdF))
