"""Lubrication models against the exact limits of docs/physics.md, section 2."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fd_helpers import central_difference_jacobian

from rollnip import (
    ConvergenceError,
    LubricationOptions,
    LubricationProblem,
    NipParameters,
    convergence_orders,
    rigid_flow_rate_closed_form,
    rigid_flow_rate_quadrature,
    solve_lubrication,
)
from rollnip.lubrication import rigid_gap

PARABOLA = LubricationOptions(gap_shape="parabola")


@pytest.mark.parametrize("xi, expected_ratio", [(3.0, 1.3163), (5.0, 1.3291), (10.0, 1.3328)])
def test_closed_form_i2_over_i3_matches_the_tabulated_values(xi: float, expected_ratio: float):
    h0 = 1e-3
    assert rigid_flow_rate_closed_form(h0, xi) / h0 == pytest.approx(expected_ratio, abs=5e-5)


@pytest.mark.parametrize("xi", [3.0, 5.0, 10.0])
@pytest.mark.parametrize("speed_ratio", [1.0, 0.5])
def test_rigid_lubrication_flow_rate_matches_closed_form_i2_over_i3(xi: float, speed_ratio: float):
    h0 = 1e-3
    params = NipParameters(h0=h0, es=0.0, speed_ratio=speed_ratio, extent=xi * math.sqrt(2 * h0))
    res = solve_lubrication(params, "rigid", PARABOLA)
    exact = rigid_flow_rate_closed_form(h0, xi, speed_ratio)
    assert res.converged
    assert abs(res.q_star / exact - 1.0) < 1e-3


def test_rigid_lubrication_flow_rate_is_four_thirds():
    h0 = 1e-4  # extent 0.9 R is xi = 64 nip half-widths
    res = solve_lubrication(NipParameters(h0=h0, es=0.0, extent=0.9), "rigid", PARABOLA)
    assert abs(res.q_star / (4.0 / 3.0 * h0) - 1.0) < 1e-3


@pytest.mark.parametrize("h0", [1e-4, 1e-3, 1e-2])
def test_rigid_circle_gap_matches_quadrature_of_h_integrals(h0: float):
    params = NipParameters(h0=h0, es=0.0, extent=0.25)
    res = solve_lubrication(params, "rigid")
    assert abs(res.q_star / rigid_flow_rate_quadrature(params) - 1.0) < 1e-6


def test_circle_and_parabola_gaps_differ_where_x_is_not_small():
    x = np.array([0.0, 0.01, 0.5])
    circle, parabola = rigid_gap(x, 1e-3), rigid_gap(x, 1e-3, shape="parabola")
    assert circle[0] == parabola[0]
    assert abs(circle[1] / parabola[1] - 1) < 1e-4
    assert circle[2] > 1.05 * parabola[2]


@pytest.mark.parametrize("h0", [1e-3, -2e-3])
def test_sls_with_ratio_zero_equals_spring(h0: float):
    params = NipParameters(h0=h0, es=1e-5, ratio=0.0, de=1e-2)
    a, b = solve_lubrication(params, "sls"), solve_lubrication(params, "spring")
    assert a.q_star == pytest.approx(b.q_star, rel=1e-10)
    np.testing.assert_allclose(a.p, b.p, rtol=1e-8, atol=1e-8 * np.abs(b.p).max())


@pytest.mark.parametrize("de", [math.inf, 1e12])
def test_sls_at_infinite_deborah_equals_spring_of_es(de: float):
    params = NipParameters(h0=-2e-3, es=1e-4, ratio=0.3, de=de)
    a = solve_lubrication(params, "sls")
    b = solve_lubrication(params, "spring")
    assert a.q_star == pytest.approx(b.q_star, rel=1e-9)


@pytest.mark.parametrize("de", [1e-12, 1e-9])
def test_sls_at_zero_deborah_equals_spring_of_relaxed_es(de: float):
    params = NipParameters(h0=-2e-3, es=1e-4, ratio=0.3, de=de)
    a = solve_lubrication(params, "sls")
    b = solve_lubrication(params.replace(es=params.es / (1 - params.ratio)), "spring")
    assert a.q_star == pytest.approx(b.q_star, rel=1e-7)


def test_sls_flow_rate_lies_between_its_elastic_limits_and_moves_with_de():
    base = NipParameters(h0=-2e-3, es=1e-4, ratio=0.3)
    stiff = solve_lubrication(base, "spring").q_star
    soft = solve_lubrication(base.replace(es=base.es / 0.7), "spring").q_star
    q = [solve_lubrication(base.replace(de=de), "sls").q_star for de in (1e-3, 1e-2, 1e-1)]
    assert stiff < min(q) and max(q) < soft
    assert q[0] > q[1] > q[2]  # q* falls towards the elastic (De -> inf) value as De grows


def test_thin_layer_with_zero_modulus_group_is_rigid():
    params = NipParameters(h0=1e-3, es=0.0)
    a = solve_lubrication(params, "thin-layer")
    b = solve_lubrication(params, "rigid")
    assert a.q_star == b.q_star


def _fitted_order(cover: str, params: NipParameters, cells: list[int]) -> float:
    q = np.array([solve_lubrication(params, cover, LubricationOptions(n_cells=n)).q_star
                  for n in cells])
    diffs = np.abs(np.diff(q))
    slope = np.polyfit(np.log(cells[1:]), np.log(diffs), 1)[0]
    return -slope


@pytest.mark.parametrize("cover, params", [
    ("spring", NipParameters(h0=1e-3, es=1e-6)),
    ("sls", NipParameters(h0=-2e-3, es=1e-4, ratio=0.3, de=1e-2)),
    ("thin-layer", NipParameters(h0=5e-3, es=1e-6)),
])
def test_flow_rate_grid_convergence_is_second_order(cover: str, params: NipParameters):
    order = _fitted_order(cover, params, [100, 200, 400, 800])
    assert 1.8 < order < 2.5, order


@pytest.mark.parametrize("cover", ["rigid", "spring", "sls", "thin-layer"])
def test_jacobian_matches_finite_differences(cover: str):
    params = NipParameters(h0=2e-3, es=1e-6, ratio=0.3, de=1e-2)
    prob = LubricationProblem(cover, params.extent, LubricationOptions(n_cells=60))
    rng = np.random.default_rng(1)
    y = prob.rigid_state(params)
    y = y * (1 + 0.05 * rng.standard_normal(y.size))
    jac = prob.jacobian(y, params).toarray()
    r0 = prob.residual(y, params)
    assert np.isfinite(r0).all()
    # the best of three steps: the error falls like h^2 until round-off takes over, which
    # for the thin layer's residual (large terms that cancel) is already at h = 1e-6
    # (1.6e-7 there, 5e-10 at 1e-4); the sls's truncation error needs the smallest
    errors = []
    for rel_step in (1e-4, 1e-5, 1e-6):
        fd = central_difference_jacobian(lambda v: prob.residual(v, params), y,
                                         rel_step=rel_step)
        errors.append(np.abs(jac - fd).max() / np.abs(fd).max())
    assert min(errors) < 1e-8, errors
    # and the exact derivative with respect to H0
    dh = 1e-9
    fd_h0 = (prob.residual(y, params.replace(h0=params.h0 + dh))
             - prob.residual(y, params.replace(h0=params.h0 - dh))) / (2 * dh)
    exact = prob.d_residual_d_h0(y, params)
    assert np.abs(exact - fd_h0).max() < 1e-6 * np.abs(fd_h0).max()


@pytest.mark.parametrize("cover", ["rigid", "spring", "sls", "thin-layer"])
def test_fast_jacobian_and_banded_solve_equal_the_reference_paths(cover: str):
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from rollnip.lubrication._banded import BandedSolver
    from rollnip.lubrication._reynolds import reference_paths

    params = NipParameters(h0=2e-3, es=1e-6, ratio=0.3, de=1e-2)
    options = LubricationOptions(n_cells=60)
    prob = LubricationProblem(cover, params.extent, options)
    with reference_paths():
        ref = LubricationProblem(cover, params.extent, options)
    rng = np.random.default_rng(4)
    y = prob.rigid_state(params) * (1 + 0.05 * rng.standard_normal(prob.size))
    jac, jac_ref = prob.jacobian(y, params), ref.jacobian(y, params)
    assert abs(jac - jac_ref).max() <= 1e-15 * abs(jac_ref).max()
    assert np.array_equal(prob.residual(y, params), ref.residual(y, params))
    assert isinstance(prob.linear_solver, BandedSolver) and prob.linear_solver.band(jac)
    b = rng.standard_normal(prob.size)
    x, x_ref = prob.linear_solver(jac, b), ref.linear_solver(jac_ref, b)
    assert np.linalg.norm(x - x_ref) < 1e-12 * np.linalg.norm(x_ref)
    # a bordered system (pseudo-arclength) is not the Jacobian's band: SuperLU
    border = sp.bmat([[jac, sp.csc_matrix(rng.standard_normal((prob.size, 1)))],
                      [sp.csc_matrix(rng.standard_normal((1, prob.size))), None]], format="csc")
    b1 = rng.standard_normal(prob.size + 1)
    assert prob.linear_solver.band(border) is None
    assert np.allclose(prob.linear_solver(border, b1), spla.spsolve(border, b1), rtol=1e-12,
                       atol=0.0)


@pytest.mark.parametrize("cover", ["spring", "sls"])
def test_fast_paths_trace_the_reference_branch_through_an_interference(cover: str):
    from rollnip.lubrication import trace_lubrication
    from rollnip.lubrication._reynolds import reference_paths

    params = NipParameters(h0=2e-3, es=1e-4, ratio=0.3, de=1e-2)
    values = [1e-3, 0.0, -1e-3, -2e-3]
    fast = trace_lubrication(params, cover, "h0", values)
    with reference_paths():
        ref = trace_lubrication(params, cover, "h0", values)
    assert fast.completed and ref.completed
    for a, b in zip(fast.results, ref.results, strict=True):
        assert a.q_star == pytest.approx(b.q_star, rel=1e-12)
        assert a.newton.iterations == b.newton.iterations


@pytest.mark.parametrize("cover", ["spring", "sls"])
def test_newton_converges_quadratically(cover: str):
    params = NipParameters(h0=-2e-3, es=1e-4, ratio=0.3, de=1e-2)
    sol = solve_lubrication(params, cover)
    # restart from a perturbed solution, far enough to see several iterations
    neighbour = solve_lubrication(params.replace(h0=-1.6e-3), cover)
    prob = LubricationProblem(cover, params.extent, scale_h0=params.h0)
    from rollnip.lubrication import solve_state

    res = solve_state(prob, params, neighbour.state)
    assert res.converged
    assert res.x[prob.n - 1] / 2 == pytest.approx(sol.q_star, rel=1e-10)
    orders = convergence_orders(res.residual_norms[:-1] if res.residual_norms[-1] < 1e-13
                                else res.residual_norms)
    assert len(orders) >= 1
    assert orders.max() > 1.8, (orders, res.residual_norms)


def test_result_reports_load_peak_and_minimum_film_consistently():
    res = solve_lubrication(NipParameters(), "sls")
    assert res.p_max >= res.p.max() - 1e-9 * abs(res.p.max())
    assert res.x_p_max == pytest.approx(res.x[np.argmax(res.p)], abs=0.01)
    assert res.h_min <= res.h.min()
    assert res.load == pytest.approx(np.trapezoid(res.p, res.x))
    assert res.load > 0
    s = res.summary()
    for key in ("q_star", "load", "p_max", "x_p_max", "h_min", "h0", "converged",
                "newton_iterations"):
        assert key in s


def test_thin_layer_is_smooth_and_grid_converged_where_the_nip_is_wide():
    params = NipParameters(h0=1.8e-3, es=1e-6)  # nip half-width 1.2 L
    q = []
    for n in (200, 400, 800):
        res = solve_lubrication(params, "thin-layer", LubricationOptions(n_cells=n))
        assert res.resolved
        q.append(res.q_star)
    assert abs(q[2] / q[1] - 1) < 1e-5 and abs(q[1] / q[0] - 1) < 1e-4


@pytest.mark.parametrize("n_cells", [200, 800])
def test_thin_layer_reports_node_to_node_oscillation_instead_of_a_q_star(n_cells):
    # below H0/R ~ 1.2e-3 the deflection oscillates from node to node on every grid
    with pytest.raises(ConvergenceError, match="oscillates from node to node"):
        solve_lubrication(NipParameters(h0=9e-4, es=1e-6), "thin-layer",
                          LubricationOptions(n_cells=n_cells))


def test_the_inlet_pressure_share_measures_what_the_synthetic_inlet_cuts_off(capsys):
    """Result.inlet_pressure_share (p at x = -0.9 X over p_max) tracks the q* error of
    the finite domain about one to one; `rollnip solve` notes it above 1%."""
    from cli_helpers import run

    import rollnip

    case = rollnip.Case(cover="sls", es=1e-4)
    res = {x: rollnip.solve(case.replace(extent=x)) for x in (0.25, 0.4, 0.8)}
    share = {x: r.inlet_pressure_share for x, r in res.items()}
    assert share[0.25] > share[0.4] > share[0.8]
    for x in (0.25, 0.4):
        error = 1.0 - res[x].q_star / res[0.8].q_star  # measured 0.19, 0.048
        assert 0.5 * share[x] < error < 2.0 * share[x], (x, share[x], error)
    code, out, err = run(["solve", "--cover", "sls", "--json"], capsys)
    assert code == 0 and "note: the pressure at x = -0.9 X" in err and "--extent" in err
    code, out, err = run(["solve", "--cover", "rigid", "--h0", "1e-3", "--json"], capsys)
    assert code == 0 and "note" not in err
