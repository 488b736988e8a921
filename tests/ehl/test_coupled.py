"""The coupled nip (rollnip.ehl) on coarse meshes: exactness and the paper's trends."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rollnip import ConvergenceError, InputError
from rollnip.cover import PronySeries
from rollnip.ehl import (
    DEFAULT_EXTENT,
    DEFAULT_NEWTON,
    CoupledNipProblem,
    LoadedNip,
    load_and_gradient,
    make_material,
    newton_at,
    nip_mesh_spec,
    solve_for_load,
    solve_nip,
    trace_nip,
    trace_parameter,
)
from rollnip.fem import solve_rigid_fem
from rollnip.numerics.continuation import ContinuationOptions
from rollnip.numerics.newton import convergence_orders

ES = 1e-4
BASE = {"ratio": 0.3, "de": 1e-2, "thickness": 0.05, "mesh": "coarse"}


@pytest.fixture(scope="module")
def base_trace():
    """Viscoelastic base case of the paper (Es 1e-4, ratio 0.3, De 1e-2) from 4e-3 to -2e-3."""
    return trace_nip([4e-3, 2e-3, 0.0, -1e-3, -2e-3], ES, **BASE)


@pytest.fixture(scope="module")
def elastic_trace():
    return trace_nip([4e-3, 2e-3, 0.0, -2e-3, -4e-3], ES, ratio=0.3, mesh="coarse")


def _fd_check(P: CoupledNipProblem, y: np.ndarray, h0: float, seed: int = 1) -> tuple[float, float]:
    rng = np.random.default_rng(seed)
    d = rng.standard_normal(P.n) * np.maximum(np.abs(y), 1e-3)
    h = 1e-6
    J = P.jacobian(y, h0)
    fd = (P.residual(y + h * d, h0) - P.residual(y - h * d, h0)) / (2 * h)
    err_y = np.linalg.norm(fd - J @ d) / np.linalg.norm(J @ d)
    dh = 1e-9
    fl = (P.residual(y, h0 + dh) - P.residual(y, h0 - dh)) / (2 * dh)
    err_h = np.linalg.norm(fl - P.dF_dh0(y, h0)) / np.linalg.norm(fl)
    return float(err_y), float(err_h)


def test_jacobian_matches_central_differences_with_shape_terms_and_histories(base_trace):
    r = base_trace.results[-1]  # H0 = -2e-3: deformed cover, sliding spines, histories active
    P, y = r.problem, r.state
    assert P.cover.n_modes == 1
    err_y, err_h = _fd_check(P, y, r.h0)
    assert err_y < 1e-6, err_y
    assert err_h < 1e-5, err_h
    # a perturbed (non-converged) state with Re > 0 and S != 1, two Prony modes
    P2 = CoupledNipProblem(nip_mesh_spec((12, 2, 2)), 0.05,
                           PronySeries.from_ratio(0.4, (1e-2, 1e-1)), 3e-4, re=5.0,
                           speed_ratio=0.7)
    rng = np.random.default_rng(3)
    y2 = P2.initial_state() + 1e-4 * rng.standard_normal(P2.n)
    err_y2, err_h2 = _fd_check(P2, y2, 1e-3)
    assert err_y2 < 1e-6, err_y2
    assert err_h2 < 1e-5, err_h2


def test_one_pass_assembly_equals_the_block_formula_and_drops_only_structural_zeros():
    # two modes, Re > 0, S != 1, a perturbed state: every coupling block is non-zero
    P = CoupledNipProblem(nip_mesh_spec((12, 2, 2)), 0.05,
                          PronySeries.from_ratio(0.4, (1e-2, 1e-1)), 3e-4, re=5.0,
                          speed_ratio=0.7)
    rng = np.random.default_rng(5)
    y = P.initial_state() + 1e-3 * rng.standard_normal(P.n)
    r1, J1 = P.residual_and_jacobian(y, -1e-3)
    r2, J2 = P.residual_and_jacobian_blocks(y, -1e-3)
    assert np.array_equal(r1, r2)
    # dF/dH0 reuses the shape element matrices of this point: same as the assembled one
    shift = np.tile([0.0, -2.0], P.n_columns)
    uL = P.split(y)[0]
    d_ref = P.liquid.shape_jacobian(uL, P.bottom(y, -1e-3)) @ shift
    d = P.dF_dh0(y, -1e-3)[: P.n_liquid]
    off_b = np.setdiff1d(np.arange(P.n_liquid), P.b_dofs)
    assert np.allclose(d[off_b], d_ref[off_b], rtol=1e-12, atol=1e-12 * np.abs(d_ref).max())
    assert np.abs(d_ref[off_b]).max() > 0
    scale = abs(J2).max()
    assert abs(J1 - J2).max() <= 1e-13 * scale
    # the one-pass pattern leaves out no non-zero of the block formula ...
    missing = (abs(J2) > 0).astype(int) - (abs(J1) > 0).astype(int)
    assert missing.max() <= 0
    # ... and the cover pattern only drops entries that the AD Jacobian has as exact zeros
    from rollnip.cover import _rolling
    from rollnip.ehl._coupled import cover_element_pattern

    cov = P.cover
    xc = P.split(y)[1]
    _, k_ad = _rolling._KERNEL.residual_and_jacobian_ad(xc, cov._jdofs, cov._data,
                                                         params=cov.params())
    mask = cover_element_pattern(cov)
    assert np.all(k_ad[~mask] == 0.0)
    assert np.count_nonzero(k_ad[mask]) > 0.9 * mask.sum()
    # the station-ordered CSC gather equals the plain permutation
    band = P.linear_solver().ordered(J1)
    ref = J1[P.perm][:, P.perm].tocsc()
    assert abs(band - ref).max() == 0.0 and band.nnz == ref.nnz


def test_newton_converges_quadratically_at_a_positive_gap():
    P = CoupledNipProblem(nip_mesh_spec("coarse"), 0.05, make_material("viscoelastic", 0.3, 1e-2),
                          ES)
    res = newton_at(P, 2e-3, P.initial_state())
    assert res.converged
    orders = convergence_orders(res.residual_norms)
    assert orders.size >= 2
    assert np.max(orders[-2:]) > 1.7, (res.residual_norms, orders)
    # from the liquid at rest the no-penetration rows do not yet see the surface's slope
    # (their derivative in the cover's position is proportional to the velocity, zero at
    # rest), so the first steps may be halved; the last three are full Newton steps
    assert all(t == 1.0 for t in res.damping[-3:]) and res.iterations <= 7


def test_base_case_reached_and_the_landing_newton_converges_quadratically(base_trace):
    assert base_trace.completed
    chord = base_trace.results[-1]
    # the traces' default correctors take chord steps; with full Newton (the options the
    # trace had before) the landing is quadratic, and both land on the same nip
    from dataclasses import replace

    from rollnip.ehl._solve import DEFAULT_NEWTON, TRACE_NEWTON

    opts = ContinuationOptions(initial_step=0.1, max_step=0.5, min_step=1e-4,
                               newton=DEFAULT_NEWTON, easy_iterations=5, rescale_state=True)
    assert TRACE_NEWTON == replace(DEFAULT_NEWTON, chord=True)
    full = trace_nip([4e-3, 2e-3, 0.0, -1e-3, -2e-3], ES, **BASE, options=opts)
    r = full.results[-1]
    assert chord.q_star == pytest.approx(r.q_star, rel=1e-10)
    assert sum(p.newton.factorizations for p in base_trace.results) < sum(
        p.newton.factorizations for p in full.results)
    assert r.h0 == -2e-3 and r.converged
    # the landing starts from the interpolated arclength points (residual ~10 with the
    # rescaled state, steps of ~1e-3 in H0/R) and converges in a few full Newton steps
    assert r.newton_iterations <= 6
    assert all(d == 1.0 for d in r.newton.damping)
    norms = np.array(r.newton.residual_norms)
    orders = convergence_orders(norms[norms > 1e-11])
    assert orders.size and orders[-1] > 1.7, orders
    s = r.summary()
    for key in ("q_star", "load", "p_max", "x_p_max", "h_min", "h0", "converged",
                "newton_iterations", "film_min", "nip_width"):
        assert key in s
    assert s["film_min"] > 0 and s["load"] > 0 and s["nip_width"] > 0
    # interference: the cover is pushed in at the nip by more than the interference
    assert np.min(r.surface_normal_displacement) < 2 * r.h0


def test_no_flux_through_the_deformed_cover_surface(base_trace):
    for r in base_trace.results:
        # the surface flux is the sum of the edges' flux rows (the multipliers'
        # constraints), which the last Newton step leaves at <= 4e-15 each on these 40
        # edges while the whole residual is 5e-10: far below the Newton tolerance
        problem = r.problem
        rows = problem.residual(r.state, r.h0)[problem.n_liquid + problem.n_cover:]
        assert rows.size == 40 and np.abs(rows).max() < 1e-13, np.abs(rows).max()
        assert abs(r.surface_flux) < 1e-11 * abs(r.q_star), (r.h0, r.surface_flux)
        # local leak through single element edges: discretisation error, below 5% on coarse
        assert np.ptp(r.q_star_sections) < 5e-2 * r.q_star


@pytest.mark.parametrize("mesh", ["coarse", "default",
                                  pytest.param("fine", marks=pytest.mark.slow)])
def test_the_same_flux_through_every_section_to_solver_precision(mesh):
    # no liquid through any cover edge (the zero-flux interface), so every section of
    # the nip carries the same flux, at the base case and at a deep interference
    tr = trace_nip([-2e-3, -5e-3], ES, **{**BASE, "mesh": mesh})
    for r in tr.results:
        assert np.ptp(r.q_star_sections) <= 1e-8 * r.q_star, (mesh, r.h0)
    # the plain projection (no_penetration=False) leaks: percent on the coarse mesh
    if mesh == "coarse":
        r = tr.results[0]
        from rollnip.ehl._solve import _result

        leaky = CoupledNipProblem(r.problem.spec, 0.05, r.law, ES, no_penetration=False)
        res = newton_at(leaky, 4e-3, leaky.initial_state())
        lt = trace_nip([-2e-3], ES, guess=_result(leaky, res.x, 4e-3, res, "viscoelastic", {}))
        assert np.ptp(lt.results[-1].q_star_sections) > 1e-2 * lt.results[-1].q_star
        # q* moves by less than the leak: the constraint changes q* within its mesh error
        assert abs(lt.results[-1].q_star / r.q_star - 1) < 1e-3



def test_es_to_zero_reproduces_the_rigid_fem_run():
    h0 = 2e-3
    r = solve_nip(h0, 0.0, cover="rigid", mesh="coarse", extent=0.25)
    rig = solve_rigid_fem(h0, 0.25)
    assert np.max(np.abs(r.surface_normal_displacement)) < 1e-12
    # coarse (n_y = 2) discretisation error 2.2e-5; the default mesh agrees to 7e-6
    assert abs(r.q_star / rig.q_star - 1) < 5e-5, (r.q_star, rig.q_star)
    assert abs(r.p_max / rig.p_max - 1) < 1e-2, (r.p_max, rig.p_max)
    # a very stiff cover is rigid to first order in Es
    r6 = solve_nip(h0, 1e-8, ratio=0.3, mesh="coarse", extent=0.25)
    assert abs(r6.q_star / r.q_star - 1) < 1e-3


def test_q_star_falls_as_rolls_are_pressed_and_flattens_at_interference(elastic_trace):
    q, h = elastic_trace.q_star, elastic_trace.h0
    assert np.all(np.diff(q) < 0)  # h0 decreasing
    slope = np.diff(q) / np.diff(h)
    assert slope[-1] < 0.5 * slope[0], slope
    # deformable cover opens the gap compared with rigid rolls at the same positive gap
    rig = solve_rigid_fem(2e-3, DEFAULT_EXTENT)
    assert q[1] > rig.q_star


def test_softer_cover_gives_larger_q_star_and_merges_with_rigid_at_large_gaps(elastic_trace):
    r_soft = elastic_trace.results[2]  # H0 = 0, Es = 1e-4
    stiff = trace_nip([4e-3, 0.0], 1e-5, ratio=0.3, mesh="coarse")
    assert stiff.results[1].q_star < r_soft.q_star
    rig = solve_rigid_fem(4e-3, DEFAULT_EXTENT)
    far = solve_nip(4e-3, 1e-6, ratio=0.3, mesh="coarse")
    assert abs(far.q_star / rig.q_star - 1) < 5e-3
    assert abs(stiff.results[0].q_star / rig.q_star - 1) < abs(
        elastic_trace.results[0].q_star / rig.q_star - 1)


def _base_point():
    """A fresh converged base case."""
    return trace_nip([4e-3, -2e-3], ES, **BASE).results[-1]


def _pressure_centroid(r) -> float:
    p = np.clip(r.pressure, 0.0, None)
    return float(np.trapezoid(r.x * p, r.x) / np.trapezoid(p, r.x))


def test_q_star_rises_with_ratio():
    b = _base_point()
    tr = trace_parameter(b, "ratio", [0.2, 0.1, 0.0])
    q = np.array([b.q_star] + [r.q_star for r in tr.results])
    assert np.all(np.diff(q) < 0), q  # ratio 0.3, 0.2, 0.1, 0
    assert [r.material.ratio for r in tr.results] == pytest.approx([0.2, 0.1, 0.0])


def test_q_star_falls_towards_the_elastic_value_as_de_grows_and_the_peak_moves():
    b = _base_point()
    tr = trace_parameter(b, "de", [1e-1, 1.0, 1e3])
    q = [b.q_star] + [r.q_star for r in tr.results]
    assert q[0] > q[1] > q[2], q
    el = trace_nip([-2e-3], ES, ratio=0.3, mesh="coarse", start_h0=4e-3).results[-1]
    assert abs(q[3] / el.q_star - 1) < 1e-3 * abs(q[0] / el.q_star - 1), (q, el.q_star)
    # Fig. 9: as De falls (1e3 -> 1 -> 0.1) the pressure peak falls and moves upstream
    r01, r1, r1000 = tr.results
    assert r01.p_max < r1.p_max < r1000.p_max
    assert _pressure_centroid(r01) < _pressure_centroid(r1) < _pressure_centroid(r1000)


def test_q_star_falls_with_a_stiffer_cover_by_continuation_in_es():
    b = _base_point()
    tr = trace_parameter(b, "es", [3e-5, 1e-5])
    q = [b.q_star] + [r.q_star for r in tr.results]
    assert q[0] > q[1] > q[2], q
    assert tr.results[-1].es == pytest.approx(1e-5)
    with pytest.raises(InputError):
        trace_parameter(b, "speed", [1.0])
    # a result of the Es trace carries its own groups: Newton from it at the same gap
    # confirms it (one problem, evaluated at the result's Es, not the problem's 1e-4)
    again = solve_nip(b.h0, ES, guess=tr.results[-1])
    assert again.es == pytest.approx(1e-5) and again.newton_iterations <= 1
    assert again.q_star == pytest.approx(tr.results[-1].q_star, rel=1e-10)
    assert b.problem.es == ES  # the start's problem was not changed


def test_ratio_zero_viscoelastic_equals_the_neo_hookean_elastic_run():
    a = solve_nip(2e-3, ES, ratio=0.0, mesh="coarse")
    b = solve_nip(2e-3, ES, ratio=1e-9, de=1e-2, mesh="coarse")
    assert abs(b.q_star / a.q_star - 1) < 1e-7
    assert np.allclose(b.pressure, a.pressure, rtol=1e-6, atol=1e-6 * a.p_max)


def test_failure_names_the_last_converged_gap_and_keeps_the_points():
    opts = ContinuationOptions(initial_step=0.05, max_step=0.05, max_steps=6,
                               newton=DEFAULT_NEWTON)
    with pytest.raises(ConvergenceError) as exc:
        trace_nip([4e-3, -3e-2], ES, ratio=0.3, mesh="coarse", options=opts)
    err = exc.value
    assert err.last_converged is not None and -3e-2 < err.last_converged < 4e-3
    assert f"{err.last_converged:.6g}" in str(err)
    assert err.trace.results[0].h0 == 4e-3  # type: ignore[attr-defined]


def test_a_branch_that_turns_back_is_named_in_the_error():
    # a stiff cover (Es = 1e-5) on a very coarse mesh: the discrete branch has a turning
    # point near H0/R = -2.9e-3 (it moves to -4.5e-3 on "coarse"; "default" passes -5e-3)
    with pytest.raises(ConvergenceError) as exc:
        trace_nip([4e-3, -5e-3], 1e-5, ratio=0.0, mesh=(20, 2, 2))
    err = exc.value
    folds = err.trace.folds  # type: ignore[attr-defined]
    assert folds and -5e-3 < folds[0] < 0.0
    assert f"turned back at H0/R = {folds[0]:.4g}" in str(err)
    assert err.trace.results[0].h0 == 4e-3  # type: ignore[attr-defined]


def test_inputs_are_validated():
    with pytest.raises(InputError):
        make_material("plastic", 0.3, 1.0)  # type: ignore[arg-type]
    with pytest.raises(InputError):
        make_material("viscoelastic", 0.3, None)
    with pytest.raises(InputError):
        CoupledNipProblem(nip_mesh_spec("coarse"), 0.05, make_material("elastic", 0.0, None),
                          -1.0)
    with pytest.raises(InputError):
        nip_mesh_spec("huge")
    assert math.isinf(make_material("elastic", 0.3, None).times[0])


def test_load_gradient_matches_differences_and_prescribed_load_recovers_the_gap(base_trace):
    r0, r1 = base_trace.results[2], base_trace.results[3]  # H0 = 0 and -1e-3
    P = r0.problem
    L, gy, gh = load_and_gradient(P, r0.state, r0.h0)
    assert abs(L / r0.load - 1) < 1e-13
    rng = np.random.default_rng(5)
    d = rng.standard_normal(P.n) * np.maximum(np.abs(r0.state), 1e-3)
    h = 1e-6
    fd = (load_and_gradient(P, r0.state + h * d, 0.0)[0]
          - load_and_gradient(P, r0.state - h * d, 0.0)[0]) / (2 * h)
    assert abs(fd - gy @ d) < 1e-6 * abs(fd)
    fh = (load_and_gradient(P, r0.state, 1e-8)[0] - load_and_gradient(P, r0.state, -1e-8)[0]) / 2e-8
    assert abs(fh - gh) < 1e-4 * abs(gh)
    y, h0, _ = LoadedNip(P, r1.load).solve(r0.state, r0.h0, r1.load)
    assert abs(h0 - r1.h0) < 1e-9
    r = solve_for_load(r1.load, ES, h0_guess=0.0, **BASE)
    assert abs(r.h0 - r1.h0) < 1e-9 and abs(r.q_star / r1.q_star - 1) < 1e-7


def test_vtu_of_both_domains_holds_the_deformed_meshes(base_trace, tmp_path):
    meshio = pytest.importorskip("meshio")
    r = base_trace.results[-1]
    f_l, f_c = r.write_vtu(str(tmp_path / "nip"))
    liq, cov = meshio.read(f_l), meshio.read(f_c)
    P = r.problem
    assert liq.points.shape[0] == P.liquid.mesh.n_nodes
    assert cov.points.shape[0] == P.cover.mesh.n_nodes
    # the liquid's roll B boundary is the deformed cover surface
    sn = P.cover.mesh.surface_nodes
    bn = P.liquid.mesh.roll_b_nodes
    assert np.allclose(liq.points[bn, :2], cov.points[sn, :2], atol=1e-12)
    an = P.liquid.mesh.roll_a_nodes  # roll A's nodes slid above the cover's
    assert np.allclose(liq.points[an, 0], liq.points[bn, 0], atol=1e-14)
    assert np.allclose(liq.points[an, 1], 1 - np.sqrt(1 - liq.points[an, 0] ** 2), atol=1e-14)


@pytest.mark.slow
def test_q_star_converges_with_the_mesh_at_the_base_case():
    # docs/guide.md: coarse 1.800167e-3, default 1.801118e-3, fine 1.801141e-3
    q = np.array([trace_nip([4e-3, -2e-3], ES, ratio=0.3, de=1e-2, mesh=m).results[-1].q_star
                  for m in ("coarse", "default", "fine")])
    coarse, default = abs(q[0] - q[2]), abs(q[1] - q[2])
    assert default < 0.05 * coarse and default < 2e-5 * q[2], q
    assert coarse < 1e-3 * q[2], q


def test_summary_is_strict_json(base_trace, elastic_trace):
    import json

    for r in (base_trace.results[-1], elastic_trace.results[-1]):
        text = json.dumps(r.summary(), allow_nan=False)
        assert json.loads(text)["h0"] == r.h0
    assert elastic_trace.results[-1].summary()["de"] is None


def test_inertia_and_speed_ratio_match_the_rigid_fem_at_es_zero_and_converge_deformed():
    rig = solve_rigid_fem(2e-3, 0.25, re=20.0, speed_ratio=0.5)
    r0 = solve_nip(2e-3, 0.0, cover="rigid", re=20.0, speed_ratio=0.5, mesh="coarse",
                   extent=0.25)
    assert abs(r0.q_star / rig.q_star - 1) < 5e-5, (r0.q_star, rig.q_star)
    r = solve_nip(2e-3, ES, ratio=0.3, de=1e-2, re=20.0, speed_ratio=0.5, mesh="coarse")
    assert r.converged and r.q_star > r0.q_star


def test_the_results_forces_share_one_residual_and_equal_their_own_evaluations(
        base_trace):
    """A result's roll A force and the cover's traction come from one assembly of the
    liquid's element residuals: each equals its own evaluation (the liquid's residual on
    its rows) to round-off."""
    from rollnip.fem import _outputs as outputs

    r = base_trace.results[-1]
    P = r.problem
    u, _ = P.split(r.state)
    b = P.bottom(r.state, r.h0)
    full = outputs.reactions(P.liquid, u, b)
    assert np.allclose(P.liquid.residual(u, b)[P.b_dofs], full[P.b_dofs], rtol=0,
                       atol=1e-13 * np.abs(full[P.b_dofs]).max())
    np.testing.assert_allclose(r.traction, P.interface_traction(r.state, r.h0),
                               rtol=1e-13, atol=1e-13 * np.abs(r.traction).max())
    np.testing.assert_allclose(r.force_a, outputs.wall_force(P.liquid, u, "a", b),
                               rtol=1e-13)


def test_interface_traction_balances_the_force_on_roll_a(base_trace):
    r = base_trace.results[-1]
    P = r.problem
    f = P.interface_force(r.state, r.h0)  # consistent nodal force of the liquid on the cover
    assert np.allclose(f.sum(axis=0), -r.force_a, rtol=1e-9, atol=1e-9 * abs(r.force_a[1]))
    lam = P.interface_traction(r.state, r.h0)  # multiplier: traction per reference length
    assert np.allclose(P.interface_mass @ lam, f, rtol=1e-10, atol=1e-10 * np.abs(f).max())
    # at the nip line the traction is (about) the liquid pressure pushing the cover in,
    # per reference length: times the surface stretch ds/dS
    k = int(np.argmin(np.abs(r.x)))
    Xs = P.X_surface
    stretch = (np.linalg.norm(r.surface[k + 1] - r.surface[k - 1])
               / np.linalg.norm(Xs[k + 1] - Xs[k - 1]))
    assert stretch > 1.05  # the surface is stretched where it is pressed in
    assert abs(-lam[k, 1] / (r.pressure[k] * stretch) - 1) < 0.03, (lam[k], r.pressure[k])


def test_q_star_converges_as_the_synthetic_inlet_and_outlet_move_away():
    q = np.array([trace_nip([4e-3, -2e-3], ES, extent=e, **BASE).results[-1].q_star
                  for e in (0.3, 0.4, 0.5)])
    d1, d2 = q[1] - q[0], q[2] - q[1]
    # free ends (the default): the liquid's truncation dominates and decays slowly
    # (increments 1.8e-6, 1.5e-6 on this mesh; clamped ends: ratio < 0.5, docs/ehl.md)
    assert d1 > 0 and 0 < d2 < 0.9 * d1, q
    assert abs(q[2] / q[0] - 1) < 1e-2, q  # truncation at extent 0.3 costs < 1%


def test_the_groups_are_an_argument_of_the_equations_not_state_of_the_problem():
    # one problem evaluated at other groups equals a problem built with them, and is
    # not changed by it (a continuation in Es or De never mutates the problem)
    from rollnip.cover import Christensen
    from rollnip.ehl import NipGroups
    from rollnip.materials import PronySeries

    law_a = Christensen(PronySeries.from_ratio(0.3, 1e-2))
    law_b = Christensen(PronySeries.from_ratio(0.4, 3e-2))
    spec = nip_mesh_spec((8, 1, 1))
    one = CoupledNipProblem(spec, 0.05, law_a, 1e-4)
    other = CoupledNipProblem(spec, 0.05, law_b, 3e-4)
    y = one.initial_state() + 1e-5 * np.random.default_rng(5).standard_normal(one.n)
    at = NipGroups(-1e-3, 3e-4, law_b)
    r1, J1 = one.residual_and_jacobian(y, at)
    r2, J2 = other.residual_and_jacobian(y, -1e-3)
    np.testing.assert_allclose(r1, r2, rtol=0, atol=1e-14 * np.abs(r2).max())
    assert abs(J1 - J2).max() <= 1e-14 * abs(J2).max()
    assert one.es == 1e-4 and one.law == law_a
    assert one.groups(-1e-3) == NipGroups(-1e-3, 1e-4, law_a)
    np.testing.assert_array_equal(one.residual(y, one.groups(-1e-3)), one.residual(y, -1e-3))


def test_free_cover_ends_leave_only_the_core_bonded():
    from rollnip.cover import NeoHookean

    spec = nip_mesh_spec((8, 1, 1))
    clamped = CoupledNipProblem(spec, 0.05, NeoHookean(1.0), 1e-4, cover_ends="clamped")
    free = CoupledNipProblem(spec, 0.05, NeoHookean(1.0), 1e-4)  # free: the default
    sector = free.cover.mesh
    assert free.cover.dofmap.prescribed.size == 2 * sector.core_nodes.size
    assert clamped.cover.dofmap.prescribed.size > free.cover.dofmap.prescribed.size
    assert np.all(free.surface_rows >= 0)  # every surface node is loaded by the liquid
    assert np.count_nonzero(clamped.surface_rows < 0) == 4  # the two end nodes, x and y
    with pytest.raises(InputError) as info:
        CoupledNipProblem(spec, 0.05, NeoHookean(1.0), 1e-4, cover_ends="sliding")
    assert info.value.parameter == "cover_ends"


def test_the_cover_mesh_can_be_graded_towards_the_surface():
    from rollnip.cover import NeoHookean

    P = CoupledNipProblem(nip_mesh_spec((8, 1, 3), radial_ratio=2.0), 0.3, NeoHookean(1.0),
                          1e-4)
    r = P.cover.mesh.radii
    h = r[2::2] - r[:-2:2]  # element thicknesses from the core out
    np.testing.assert_allclose(h[:-1] / h[1:], 2.0, rtol=1e-12)
    assert abs(h.sum() - 0.3) < 1e-14
    with pytest.raises(InputError) as info:
        nip_mesh_spec("coarse", radial_ratio=0.0)
    assert info.value.parameter == "radial_ratio"


def test_a_case_chooses_free_cover_ends_and_its_result_says_so():
    import rollnip

    case = rollnip.Case(model="fem", cover="elastic", h0=2e-3, es=ES, ratio=0.3, extent=0.3,
                        numerics={"mesh": "coarse", "cover_ends": "clamped"})
    clamped = rollnip.solve(case)
    free = rollnip.solve(case.replace(numerics={"mesh": "coarse"}))  # free: the default
    assert free.extras["cover_ends"] == "free" and clamped.extras["cover_ends"] == "clamped"
    assert 1e-5 < free.q_star / clamped.q_star - 1 < 2e-3  # docs/ehl.md, "Cover ends"
    with pytest.raises(InputError) as info:
        rollnip.Case(model="fem", numerics={"cover_ends": "sliding"})
    assert info.value.parameter == "numerics.cover_ends"


def test_the_registry_defaults_are_the_coupled_models_and_the_inputs_record_them():
    import rollnip
    from rollnip._models import MODELS
    from rollnip.ehl import DEFAULT_COVER_ENDS

    fem = MODELS["fem"]
    assert (fem.default_extent, fem.default_cover_ends) == (DEFAULT_EXTENT, DEFAULT_COVER_ENDS)
    assert (DEFAULT_EXTENT, DEFAULT_COVER_ENDS) == (0.45, "free")  # docs/ehl.md, "Cover ends"
    case = rollnip.Case(model="fem", numerics={"mesh": "coarse"})
    assert case.to_dict()["numerics"] == {"cover_ends": "free", "mesh": "coarse"}  # resolved
    clamped = rollnip.Case(model="fem", numerics={"cover_ends": "clamped"})
    assert clamped.to_dict()["numerics"] == {"cover_ends": "clamped"}
    # the lubrication model's own defaults, none of the 2D model's
    lub = case.replace(model="lubrication", numerics={}).to_dict()["numerics"]
    assert lub["n_cells"] == 400 and lub["outlet"] == "submerged" and "cover_ends" not in lub


def test_a_trace_gives_the_same_state_bit_for_bit_when_run_again():
    """The default solver is reproducible (PARDISO on two threads, MKL_CBWR strict): the
    same trace twice, the same state to the last bit (the surface flux's round-off
    varied 1e-15 .. 1.1e-12 of q* between runs before)."""
    a, b = (trace_nip([4e-3, 2e-3, 0.0, -1e-3, -2e-3], ES, **BASE).results[-1]
            for _ in range(2))
    np.testing.assert_array_equal(a.state, b.state)
    assert a.surface_flux == b.surface_flux
