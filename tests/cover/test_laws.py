"""Pluggable cover laws (rollnip.cover._laws): pure functions, general and fast Jacobians.

Christensen's law has a hand-written element Jacobian (the fast path); every law has
``jacfwd`` of the element residual built from its pure functions (the general path).
Mooney-Rivlin and neo-Hookean are laws of the package, checked against their strain
energies, against each other (plane strain: the same cover where det F = 1) and by
finite differences of the rolling residual.
"""

from __future__ import annotations

import jax
import numpy as np
import pytest
from fd_helpers import central_difference_jacobian

from rollnip import InputError
from rollnip.cover import (
    Christensen,
    CoverLaw,
    MooneyRivlin,
    NeoHookean,
    PronySeries,
    RollingCoverProblem,
    as_law,
    cover_mesh,
    from_polar,
    law_from_name,
    piola_stress,
    solve_rolling_cover,
    update_history,
)
from rollnip.cover._laws import mat3, sym3

RNG = np.random.default_rng(12)


def _pressure(s: np.ndarray) -> np.ndarray:
    return 0.3 * np.exp(-((s / 0.1) ** 2))


def _rotations(shape: tuple[int, ...]) -> np.ndarray:
    ang = RNG.uniform(-np.pi, np.pi, shape)
    return np.stack([np.stack([np.cos(ang), -np.sin(ang)], -1),
                     np.stack([np.sin(ang), np.cos(ang)], -1)], -2)


def _deformations(n: int, scale: float = 0.3, isochoric: bool = False) -> np.ndarray:
    F = np.eye(2) + scale * RNG.standard_normal((n, 2, 2))
    F[np.linalg.det(F) < 0, 0] *= -1
    if isochoric:
        F /= np.sqrt(np.linalg.det(F))[:, None, None]
    return F


def test_closed_form_hyperelastic_stresses_are_the_gradients_of_their_energies() -> None:
    F = _deformations(7)  # det F != 1: the volumetric part of the energy shows
    for law in (NeoHookean(0.8), MooneyRivlin(0.3, 0.2), MooneyRivlin(0.5, -0.1)):
        p, H = law.params(), np.zeros((7, 0, 3))
        P3 = jax.vmap(jax.grad(lambda f, law=law, p=p: law.energy(f, p)))(
            np.concatenate([np.concatenate([F, np.zeros((7, 2, 1))], 2),
                            np.tile([[[0.0, 0.0, 1.0]]], (7, 1, 1))], 1))
        np.testing.assert_allclose(law.stress(F, H, p), P3[:, :2, :2], rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(law.stress_zz(F, H, p), P3[:, 2, 2], rtol=1e-13, atol=1e-13)
        # the base class derives the same stresses from the energy alone
        base = type(law).__mro__[1]
        np.testing.assert_allclose(base.stress.__func__(type(law), F, H, p),  # type: ignore[attr-defined]
                                   law.stress(F, H, p), rtol=1e-13, atol=1e-13)


def test_plane_strain_mooney_rivlin_is_neo_hookean_where_det_f_is_one() -> None:
    F = _deformations(9, isochoric=True)
    c10, c01 = 0.3, 0.2
    mr, nh = MooneyRivlin(c10, c01), NeoHookean(2 * (c10 + c01))
    H = np.zeros((9, 0, 3))
    # P_MR = 2 (c10 + c01) F + 2 c01 J cof(F): the same as neo-Hookean up to a pressure
    np.testing.assert_allclose(mr.stress(F, H, mr.params()) - nh.stress(F, H, nh.params()),
                               2 * c01 * np.linalg.inv(F).transpose(0, 2, 1), atol=1e-13)
    assert mr.unloaded_pressure() == pytest.approx(nh.unloaded_pressure() + 2 * c01)
    # without c01 it is neo-Hookean at any F
    F = _deformations(9)
    m0 = MooneyRivlin(0.35, 0.0)
    np.testing.assert_allclose(m0.stress(F, H, m0.params()),
                               NeoHookean(0.7).stress(F, H, {"mu": 0.7}), atol=1e-15)


def test_christensen_law_in_the_local_frame_is_the_cartesian_piola_stress() -> None:
    n, K = 6, 2
    series = PronySeries(0.5, (0.3, 0.2), (0.05, 0.4))
    law = Christensen(series)
    F = _deformations(n)
    Q = _rotations((n,))
    h_local = 0.1 * RNG.standard_normal((n, K, 3))
    Fl = F @ Q
    P_law = np.asarray(law.stress(Fl, h_local, law.params())) @ np.swapaxes(Q, -1, -2)
    H_cart = np.asarray(from_polar(np.asarray(mat3(h_local)), Q[:, None]))
    np.testing.assert_allclose(P_law, piola_stress(F, 0.0, H_cart, 0.5, (0.3, 0.2)),
                               atol=1e-14)
    # the update: the exact exponential step, in local components
    F1 = F + 0.05 * RNG.standard_normal(F.shape)
    dt = RNG.uniform(0.01, 0.5, n)
    h1 = np.asarray(law.update(F, h_local, F1 @ Q, dt, law.params()))  # F0 given as Fl
    E = 0.5 * (np.swapaxes(F, -1, -2) @ F - np.eye(2))
    E1 = 0.5 * (np.swapaxes(F1, -1, -2) @ F1 - np.eye(2))
    ref = update_history(mat3(h_local), E, np.swapaxes(Q, -1, -2) @ E1 @ Q, dt, series.times)
    np.testing.assert_allclose(h1, np.asarray(sym3(np.asarray(ref))), atol=1e-14)


@pytest.mark.parametrize("law", [Christensen(PronySeries.from_ratio(0.3, 0.05)),
                                 Christensen(PronySeries(0.5, (0.3, 0.2), (0.05, 0.4))),
                                 NeoHookean(1.0), MooneyRivlin(0.3, 0.2)],
                         ids=["christensen-1", "christensen-2", "neo-hookean", "mooney-rivlin"])
def test_general_jacfwd_path_equals_the_laws_own_jacobian(law: CoverLaw) -> None:
    mesh = cover_mesh(0.1, 5, 2, extent=0.3, nip_length=0.1, radial_ratio=0.7)
    fast = RollingCoverProblem(mesh, law, _pressure, lambda s: 0.1 * np.cos(3 * s))
    general = RollingCoverProblem(mesh, law, _pressure, lambda s: 0.1 * np.cos(3 * s),
                                  element_jacobian="ad")
    x = fast.initial_guess() + 1e-2 * RNG.standard_normal(fast.n)
    r1, J1 = fast.residual_and_jacobian(x)
    r2, J2 = general.residual_and_jacobian(x)
    assert np.array_equal(r1, r2)  # one residual function for both paths
    assert abs(J1 - J2).max() <= 1e-12 * abs(J2).max()
    np.testing.assert_allclose(fast.residual(x), r1, rtol=0, atol=1e-14 * np.abs(r1).max())


@pytest.mark.parametrize("law", [MooneyRivlin(0.3, 0.2), NeoHookean(1.0)],
                         ids=["mooney-rivlin", "neo-hookean"])
def test_hyperelastic_rolling_jacobian_matches_central_differences(law: CoverLaw) -> None:
    mesh = cover_mesh(0.1, 4, 2, extent=0.3)
    prob = RollingCoverProblem(mesh, law, _pressure, lambda s: 0.1 * np.cos(3 * s))
    x = prob.initial_guess() + 0.02 * RNG.standard_normal(prob.n)  # strains ~10%
    J = prob.jacobian(x).toarray()
    fd = central_difference_jacobian(prob.residual, x, 1e-6)
    assert np.abs(J - fd).max() < 1e-7 * np.abs(J).max()
    # no history, no upstream coupling: the element pattern has no upstream columns
    pattern = prob.element_pattern()
    assert pattern.shape == (mesh.n_elements, 21, 39) and not pattern[:, :, 21:].any()


def test_unloaded_state_is_exact_and_the_laws_are_validated() -> None:
    mesh = cover_mesh(0.05, 6, 2, extent=0.3)
    for law in (NeoHookean(2.0), MooneyRivlin(0.3, 0.2), MooneyRivlin(0.6, -0.1),
                Christensen(PronySeries.from_ratio(0.3, (0.1, 1.0)))):
        prob = RollingCoverProblem(mesh, law)
        assert np.abs(prob.residual(prob.initial_guess())).max() < 1e-15
        assert law.dimensionless().stress_scale == pytest.approx(1.0, rel=1e-15)
    for bad, name in ((lambda: NeoHookean(0.0), "mu"), (lambda: MooneyRivlin(0.1, -0.2), "c01"),
                      (lambda: MooneyRivlin(np.nan, 0.1), "c10"), (lambda: as_law(1.0), "law"),
                      (lambda: RollingCoverProblem(mesh, NeoHookean(1.0),
                                                   element_jacobian="fd"), "element_jacobian")):
        with pytest.raises(InputError) as info:
            bad()
        assert info.value.parameter == name
    prob = RollingCoverProblem(mesh, NeoHookean(1.0))
    with pytest.raises(InputError):  # another law class needs another problem
        prob.law = MooneyRivlin(0.3, 0.2)
    prob.law = NeoHookean(0.5)
    assert prob.material is None and prob.initial_guess()[prob.n_u] == 0.5
    assert as_law(PronySeries(1.0)) == Christensen(PronySeries(1.0))


def test_rolling_mooney_rivlin_without_c01_is_the_neo_hookean_cover() -> None:
    """Plane strain, det F = 1: MR(c10, c01) is NH with mu = 2 (c10 + c01) up to a pressure.

    Without c01 the discrete covers are the same (and Christensen's law without modes);
    with it, MR's energy adds the purely volumetric c01 (J^2 - 1), which the discrete
    incompressibility (the mean per element) leaves acting on the pointwise J - 1: a
    discretisation error that falls with the mesh (rate table, test_rates.py).
    """
    load = lambda s: 0.05 * np.exp(-((s / 0.1) ** 2))  # noqa: E731
    mesh = cover_mesh(0.05, 8, 1, extent=0.4)
    nh = solve_rolling_cover(mesh, NeoHookean(1.0), load)
    w = nh.surface_normal_displacement
    mr0 = solve_rolling_cover(mesh, MooneyRivlin(0.5, 0.0), load)
    assert np.abs(mr0.displacement - nh.displacement).max() <= 1e-15 * np.abs(w).max()
    np.testing.assert_allclose(mr0.pi, nh.pi, atol=1e-14)
    chr0 = solve_rolling_cover(mesh, PronySeries(1.0), load)  # Christensen, no modes
    assert np.abs(chr0.displacement - nh.displacement).max() <= 1e-12 * np.abs(w).max()
    mr = solve_rolling_cover(mesh, MooneyRivlin(0.3, 0.2), load)
    assert mr.converged and mr.law == MooneyRivlin(0.3, 0.2) and mr.material is None
    assert np.abs(mr.surface_normal_displacement - w).max() > 1e-3 * np.abs(w).max()


def test_laws_by_name_for_the_cli_and_case_files() -> None:
    assert law_from_name("mooney-rivlin", c10=0.3, c01=0.1) == MooneyRivlin(0.3, 0.1)
    assert law_from_name("neo-hookean") == NeoHookean(1.0)
    series = PronySeries.from_ratio(0.3, 1e-2)
    assert law_from_name("christensen", series=series) == Christensen(series)
    for name, constants, parameter in (("ogden", {}, "law"),
                                       ("mooney-rivlin", {"c10": 0.3}, "law"),
                                       ("mooney-rivlin", {"c10": 0.1, "c01": -0.3}, "c01")):
        with pytest.raises(InputError) as info:
            law_from_name(name, **constants)
        assert info.value.parameter == parameter
