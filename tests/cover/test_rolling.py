"""Structural checks of the rolling cover (docs/physics.md, section 3.3).

Its convergence rates (mesh refinement, the Deborah limits of the asymmetry, the
curvature effect) are rows of the rate table in test_rates.py.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from fd_helpers import central_difference_jacobian

from rollnip import NewtonOptions, convergence_orders
from rollnip.cover import (
    CoverMesh,
    PronySeries,
    RollingCoverProblem,
    cover_mesh,
    solve_rolling_cover,
)

from ._exact import layer_surface_displacement

ELASTIC = PronySeries(0.6, (0.4,), (np.inf,))  # De -> inf: G = 0.6 + 0.4/2 = 0.8
RNG = np.random.default_rng(44)


def _gauss(p0: float, b: float):
    return lambda s: p0 * np.exp(-((s / b) ** 2))


def _gauss_dd(p0: float, b: float):
    return lambda s: p0 * (4 * s**2 / b**4 - 2 / b**2) * np.exp(-((s / b) ** 2))


def _distorted(mesh: CoverMesh, amount: float) -> CoverMesh:
    """Same topology, every node moved by up to ``amount`` of the local node spacing."""
    ds = np.min(np.diff(mesh.stations))
    dr = np.min(np.diff(mesh.radii))
    nodes = mesh.nodes + amount * RNG.uniform(-1, 1, mesh.nodes.shape) * [ds, dr]
    return dataclasses.replace(mesh, nodes=nodes)


def test_patch_test_homogeneous_finite_deformation_on_a_distorted_mesh() -> None:
    mesh = _distorted(cover_mesh(0.2, 3, 2, extent=0.3, geometry="strip"), 0.2)
    A = np.array([[0.25, 0.3], [-0.1, 0.0]])
    A[1, 1] = (1 - 0.1 * 0.3) / 1.25 - 1  # det(I + A) = 1: isochoric
    F = np.eye(2) + A
    assert np.linalg.det(F) == pytest.approx(1.0, abs=1e-14)
    pi0 = 0.37
    u_exact = mesh.nodes @ A.T
    # every boundary node prescribed; one pressure dof fixes pi's constant (the only null mode)
    sn = np.unique(np.concatenate([mesh.core_nodes, mesh.end_nodes, mesh.surface_nodes]))
    n_u = 2 * mesh.n_nodes
    fixed = {int(2 * n + i): float(u_exact[n, i]) for n in sn for i in range(2)}
    fixed[n_u] = pi0
    for material in (PronySeries(1.0), PronySeries(0.5, (0.3, 0.2), (0.0, 0.0))):
        prob = RollingCoverProblem(mesh, material, fixed=fixed)
        x0 = prob.initial_guess()
        free_u = np.flatnonzero(~prob.dofmap.is_prescribed[:n_u])  # start near the answer
        x0[free_u] = u_exact.ravel()[free_u] + 2e-3 * RNG.uniform(-1, 1, free_u.size)
        res = _solve(prob, x0)
        assert res.iterations >= 3
        z = res.x
        np.testing.assert_allclose(z[:n_u].reshape(-1, 2), u_exact, atol=1e-12)
        pc = z[n_u: n_u + prob.n_p].reshape(-1, 3)
        np.testing.assert_allclose(pc[:, 0], pi0, atol=1e-11)
        np.testing.assert_allclose(pc[:, 1:], 0.0, atol=1e-11)
        out = prob.result(res.x, res)
        # uniform Cauchy stress -pi I + beta0 B + sum beta_k F (E - H_k) F^T, here H_k = E
        B = F @ F.T
        expected = np.broadcast_to(-pi0 * np.eye(2) + material.beta0 * B, out.stress.shape)
        np.testing.assert_allclose(out.stress, expected, atol=1e-11)


def _solve(prob: RollingCoverProblem, x0: np.ndarray | None = None):
    from rollnip import newton

    res = newton(prob.residual, prob.jacobian, prob.initial_guess() if x0 is None else x0,
                 admissible=prob.admissible)
    assert res.converged, res.message
    return res


def test_jacobian_matches_finite_differences_including_history_terms() -> None:
    mesh = cover_mesh(0.1, 4, 2, extent=0.3)
    mat = PronySeries(0.5, (0.3, 0.2), (0.05, 0.4))
    prob = RollingCoverProblem(mesh, mat, _gauss(0.3, 0.1), lambda s: 0.1 * np.cos(3 * s))
    x = 0.02 * RNG.standard_normal(prob.n)
    J = prob.jacobian(x).toarray()
    Jfd = central_difference_jacobian(prob.residual, x, 1e-6)
    err = np.abs(J - Jfd).max() / np.abs(J).max()
    assert err < 1e-7
    # the history block is really there: history rows depend on upstream displacement
    n_uf = prob.n_u
    n_pf = prob.n_p
    hist_rows = slice(n_uf + n_pf, None)
    assert np.abs(Jfd[hist_rows, :n_uf]).max() > 1e-3  # dH-eq/du (strain terms)
    assert np.abs(Jfd[:n_uf, n_uf + n_pf:]).max() > 1e-3  # momentum depends on H
    np.testing.assert_allclose(J[hist_rows], Jfd[hist_rows], atol=1e-7 * np.abs(J).max())


def test_single_mode_equals_multi_mode_spectrum_with_one_active_mode() -> None:
    mesh = cover_mesh(0.05, 12, 2, extent=0.3)
    load = _gauss(0.05, 0.08)
    one = solve_rolling_cover(mesh, PronySeries.single(0.7, 0.3, 0.05), load)
    padded = solve_rolling_cover(mesh, PronySeries(0.7, (0.0, 0.3), (3.0, 0.05)), load)
    split = solve_rolling_cover(mesh, PronySeries(0.7, (0.1, 0.2), (0.05, 0.05)), load)
    other = solve_rolling_cover(mesh, PronySeries(0.7, (0.1, 0.2), (3.0, 0.05)), load)
    w = one.surface_normal_displacement
    scale = np.abs(w).max()
    assert np.abs(padded.surface_normal_displacement - w).max() < 1e-10 * scale
    assert np.abs(split.surface_normal_displacement - w).max() < 1e-10 * scale
    assert np.abs(other.surface_normal_displacement - w).max() > 1e-3 * scale


@pytest.mark.parametrize(("material", "G"), [
    (ELASTIC, 0.8),  # De -> inf: beta0 + beta1/2
    (PronySeries(0.6, (0.4,), (1e-9,)), 0.6),  # De -> 0: beta0
])
def test_long_wave_pressure_gives_thin_layer_displacement(material: PronySeries,
                                                          G: float) -> None:
    # width b = 40 L: the exact layer differs from thin-layer theory by ~10 (L/b)^2 = 0.7%.
    # Elements along the surface must be shorter than ~L/2 (measured: 6% error at 1.2 L,
    # 1.4% at 0.5 L): the P1 pressure error O(h^2 p'') competes with the O(L^2 p'')
    # stresses that drive the normal displacement.
    L, b, p0 = 0.01, 0.4, 1e-4
    mesh = cover_mesh(L, 500, 1, extent=1.4, geometry="strip")
    res = solve_rolling_cover(mesh, material, _gauss(p0, b))
    assert res.converged
    s = res.surface_s
    w_thin = L**3 / (3 * G) * _gauss_dd(p0, b)(s)
    err = np.abs(res.surface_normal_displacement - w_thin).max() / np.abs(w_thin).max()
    assert err < 0.02


def test_short_wave_load_gives_exact_bonded_incompressible_layer_solution() -> None:
    L, b, p0 = 0.05, 0.05, 1e-4
    mesh = cover_mesh(L, 80, 4, extent=1.0, nip_length=0.1, geometry="strip")
    res = solve_rolling_cover(mesh, ELASTIC, _gauss(p0, b))
    s = res.surface_s
    w_exact = layer_surface_displacement(s, _gauss(p0, b), L, 0.8)
    err = np.abs(res.surface_normal_displacement - w_exact).max() / np.abs(w_exact).max()
    assert err < 0.01
    # and the thin-layer formula is far off at this wavelength (the test discriminates)
    w_thin = L**3 / (3 * 0.8) * _gauss_dd(p0, b)(s)
    assert np.abs(w_thin - w_exact).max() / np.abs(w_exact).max() > 0.2


def test_short_wave_shear_and_pressure_give_exact_layer_displacements() -> None:
    L, b = 0.05, 0.05
    mesh = cover_mesh(L, 80, 4, extent=1.0, nip_length=0.1, geometry="strip")
    p, tau = _gauss(1e-4, b), (lambda s: -6e-5 * (s / b) * np.exp(-((s - 0.02) / b) ** 2))
    res = solve_rolling_cover(mesh, ELASTIC, p, tau)
    s = res.surface_s
    for fe, tangential in ((res.surface_normal_displacement, False),
                           (res.surface_tangential_displacement, True)):
        exact = layer_surface_displacement(s, p, L, 0.8, shear=tau, tangential=tangential)
        assert np.abs(fe - exact).max() / np.abs(exact).max() < 0.01
    # the shear matters: without it the tangential displacement is different
    alone = layer_surface_displacement(s, p, L, 0.8, tangential=True)
    assert np.abs(alone - res.surface_tangential_displacement).max() > 0.3 * np.abs(alone).max()


def test_dry_indentation_pressure_reproduces_the_indenter_as_the_contact_widens() -> None:
    # docs/physics.md 3.3: p = G (a^2 - x^2)^2 / (8 R_eff L^3), a = sqrt(6 R_eff d), a/L >> 1,
    # must press the layer into the indenter's shape w = x^2 / (2 R_eff) - d. Loads scaled
    # by eps (small strain, the formula is linear theory).
    G, r_eff, L = 0.8, 0.5, 0.005
    errs = []
    for a_over_l in (10, 20):
        a = a_over_l * L
        d = a**2 / (6 * r_eff)
        eps = 1e-3 * (10 / a_over_l) ** 3

        def p(x, a=a, eps=eps):
            return eps * np.where(np.abs(x) < a, G * (a**2 - x**2) ** 2 / (8 * r_eff * L**3), 0)

        mesh = cover_mesh(L, 120, 2, extent=1.5 * a, geometry="strip")
        res = solve_rolling_cover(mesh, ELASTIC, p)
        s = res.surface_s
        w = res.surface_normal_displacement / eps
        inner = np.abs(s) < 0.5 * a
        exact = layer_surface_displacement(s, p, L, G, box=40 * a, n=2**15) / eps
        assert np.abs(w - exact)[inner].max() < 0.01 * d
        errs.append(np.abs(w - (s**2 / (2 * r_eff) - d))[inner].max() / d)
    # the thin-layer formula is the a/L -> inf limit: its error falls like (L/a)^2
    assert errs[1] < 0.04
    assert 3.0 < errs[0] / errs[1] < 5.0


def test_unloaded_initial_guess_is_an_exact_solution() -> None:
    prob = RollingCoverProblem(cover_mesh(0.05, 6, 2, extent=0.3),
                               PronySeries.from_ratio(0.3, (0.1, 1.0)))
    assert np.abs(prob.residual(prob.initial_guess())).max() < 1e-15


def test_uniform_pressure_only_raises_the_pressure_like_function() -> None:
    mesh = cover_mesh(0.05, 10, 2, extent=0.3)
    mat = PronySeries.from_ratio(0.4, 0.1)
    res = solve_rolling_cover(mesh, mat, lambda s: np.full_like(s, 0.3))
    assert res.converged
    assert np.abs(res.displacement).max() < 1e-12
    # sigma = -pi I + beta0 I = -p I on the surface: pi = beta0 + p everywhere
    np.testing.assert_allclose(res.pi[:, 0], mat.beta0 + 0.3, atol=1e-12)
    np.testing.assert_allclose(res.stress, np.broadcast_to(-0.3 * np.eye(2), res.stress.shape),
                               atol=1e-12)
    np.testing.assert_allclose(res.stress_local, res.stress, atol=1e-12)  # isotropic


def test_local_stress_components_under_a_nip_load() -> None:
    mesh = cover_mesh(0.05, 20, 3, extent=0.3, nip_length=0.1)
    res = solve_rolling_cover(mesh, ELASTIC, _gauss(0.05, 0.05))
    # surface row near the nip centre: radial stress ~ -p (traction balance), shear ~ 0
    e = mesh.surface_elements[mesh.n_t // 2]
    s_rr = res.stress_local[e, 6:9, 1, 1]  # top Gauss row
    assert np.all(s_rr < 0) and np.abs(s_rr + 0.05).max() < 0.1 * 0.05
    Q = np.swapaxes(res.stress_local, -1, -2)
    np.testing.assert_allclose(res.stress_local, Q, atol=1e-12)  # symmetric


def _asymmetry(res) -> tuple[float, float]:
    """Relative antisymmetric part of w, and where the dent is deepest (parabolic fit)."""
    w = res.surface_normal_displacement
    s = res.surface_s
    a = np.abs(w - w[::-1]).max() / np.abs(w).max()
    i = int(np.argmin(w))
    c = np.polyfit(s[i - 1: i + 2], w[i - 1: i + 2], 2)
    return float(a), float(-c[1] / (2 * c[0]))


def test_viscoelastic_cover_deforms_asymmetrically_and_the_asymmetry_vanishes_in_both_limits(
) -> None:
    mesh = cover_mesh(0.05, 30, 2, extent=0.5, nip_length=0.15)
    assert np.allclose(mesh.stations, -mesh.stations[::-1])
    load = _gauss(0.02, 0.08)
    asym, dent = {}, {}
    for de in (1e-7, 1e-5, 0.08, 1e5, 1e7):
        res = solve_rolling_cover(mesh, PronySeries.from_ratio(0.5, de), load)
        assert res.converged
        asym[de], dent[de] = _asymmetry(res)
    assert asym[0.08] > 0.1
    assert dent[0.08] > 0.003  # the dent lags downstream of the symmetric load (b = 0.08)
    assert abs(dent[1e-7]) < 1e-5 and abs(dent[1e7]) < 1e-5
    for lo in (1e-7, 1e7):  # vanishes like De and like 1/De (rates: test_rates.py)
        assert asym[lo] < 1e-4 * asym[0.08]


def test_newton_converges_quadratically_up_to_30_percent_strain() -> None:
    mesh = cover_mesh(0.05, 30, 3, extent=0.4, nip_length=0.15)
    res = solve_rolling_cover(mesh, PronySeries.from_ratio(0.3, 0.1), _gauss(2.0, 0.06),
                              load_steps=3, options=NewtonOptions(atol=1e-11, rtol=0.0))
    assert res.converged
    assert res.max_strain > 0.3
    for step in res.load_steps:
        assert step.converged and step.iterations <= 8
        assert all(t == 1.0 for t in step.damping)  # full Newton steps
    r = np.asarray(res.newton.residual_norms)
    orders = convergence_orders(r)
    # from the second iteration on, every order measured above round-off is ~2
    measured = orders[1:][r[3:] > 1e-12 * r[0]]
    assert measured.size >= 1 and np.all(measured > 1.7), (r, orders)


def test_surface_material_velocity_is_tangent_and_its_speed_is_the_surface_stretch() -> None:
    mesh = cover_mesh(0.05, 16, 2, extent=0.3, nip_length=0.1)
    prob = RollingCoverProblem(mesh, PronySeries.from_ratio(0.3, 0.05), _gauss(0.5, 0.05),
                               lambda s: 0.05 * np.exp(-((s / 0.05) ** 2)))
    res = _solve(prob)
    kin = prob.surface_kinematics(res.x, np.linspace(-1, 1, 5))
    t, v = kin["tangent"], kin["velocity"]
    cross = t[..., 0] * v[..., 1] - t[..., 1] * v[..., 0]
    assert np.abs(cross).max() < 1e-13 * np.abs(t).max()  # no flux through the surface
    dX = prob.surface_kinematics(np.zeros_like(res.x), np.linspace(-1, 1, 5))["tangent"]
    stretch = np.linalg.norm(t, axis=-1) / np.linalg.norm(dX, axis=-1)
    W = kin["rigid_velocity"]
    np.testing.assert_allclose(np.linalg.norm(v, axis=-1),
                               stretch * np.linalg.norm(W, axis=-1), rtol=1e-12)
    assert np.abs(stretch - 1).max() > 1e-3  # the surface really is stretched
    # the discrete rigid velocity is Omega e_z x X up to the O(h^2) error of the Q2 circle
    exact = np.stack([kin["X"][..., 1], -kin["X"][..., 0]], -1)
    h = np.diff(mesh.stations[::2])
    err = np.abs(W - exact).max(axis=(1, 2))
    assert np.all(err < 2 * h**2) and err.max() > 1e-6
    # edge end points are the surface nodes, in the direction of motion
    out = prob.result(res.x, res)
    np.testing.assert_allclose(kin["x"][:, 0], out.surface_x[:-1:2], atol=1e-14)
    np.testing.assert_allclose(kin["x"][:, -1], out.surface_x[2::2], atol=1e-14)
    np.testing.assert_allclose(out.surface_velocity[1::2], kin["velocity"][:, 2], atol=1e-14)
    data = prob.surface_element_data
    u_top = res.x[data["u_dofs"]].reshape(-1, 9, 2)[:, 6:9]
    idx = 2 * np.arange(mesh.n_t)[:, None] + np.arange(3)
    np.testing.assert_allclose(u_top, out.displacement[mesh.surface_nodes][idx], atol=0)
    np.testing.assert_allclose(data["s"], mesh.stations[idx], atol=0)
    r, J = prob.residual_and_jacobian(res.x)
    np.testing.assert_allclose(r, prob.residual(res.x))
    assert abs(J - prob.jacobian(res.x)).max() == 0.0


def test_cover_surface_nodes_match_the_liquid_mesh_stations() -> None:
    from rollnip.fem._mesh import nip_stations

    x = nip_stations(25, (0.4, 0.5), 0.06)
    mesh = cover_mesh(0.05, n_r=3, x_stations=x)
    assert mesh.n_t == 25
    np.testing.assert_allclose(mesh.x_stations, x, atol=1e-15)
    Xs = mesh.nodes[mesh.surface_nodes]
    np.testing.assert_allclose(Xs[:, 0], x, atol=1e-15)
    np.testing.assert_allclose(np.hypot(*Xs.T), 1.0, atol=1e-15)  # on the undeformed roll
    core = mesh.nodes[mesh.core_nodes]
    np.testing.assert_allclose(np.hypot(*core.T), 0.95, atol=1e-15)


@pytest.mark.parametrize("kwargs", [
    {"thickness": 1.5}, {"n_r": 0}, {"geometry": "sphere"}, {"extent": 1.2},
    {"x_stations": np.array([0.0, 0.1])}, {"radial_ratio": 0.0},
])
def test_invalid_cover_meshes_are_rejected(kwargs: dict) -> None:
    from rollnip import InputError

    with pytest.raises(InputError):
        cover_mesh(**kwargs)


def test_non_convergence_is_reported_not_raised_and_bad_supports_are_rejected() -> None:
    from rollnip import InputError

    mesh = cover_mesh(0.05, 8, 1, extent=0.3)
    res = solve_rolling_cover(mesh, PronySeries(1.0), _gauss(5.0, 0.05),
                              options=NewtonOptions(max_iterations=1))
    assert not res.converged and res.newton.message
    with pytest.raises(InputError):
        RollingCoverProblem(mesh, PronySeries(1.0), fixed={10**9: 0.0})
    with pytest.raises(InputError):
        solve_rolling_cover(mesh, PronySeries(1.0), load_steps=0)
    with pytest.raises(InputError):
        RollingCoverProblem(mesh, {"beta0": 1.0})  # type: ignore[arg-type]
