"""Continuation on plain callables: landing on targets, through folds, cut-back, load."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import scipy.sparse as sp

from rollnip import (
    ContinuationOptions,
    ConvergenceError,
    NewtonOptions,
    NipParameters,
    continuation,
    solve_for_load,
    solve_lubrication,
    trace_lubrication,
)


def _cubic():
    # lam = y^3 - y: an S-shaped branch with folds at y = -+1/sqrt(3)
    F = lambda y, lam: np.array([y[0] ** 3 - y[0] - lam])  # noqa: E731
    J = lambda y, lam: sp.csr_matrix([[3 * y[0] ** 2 - 1]])  # noqa: E731
    F_lam = lambda y, lam: np.array([-1.0])  # noqa: E731
    return F, J, F_lam


def test_continuation_passes_both_folds_of_an_s_curve():
    F, J, F_lam = _cubic()
    y0 = np.array([-2.0])
    targets = [-3.0, 0.0, 0.3, 2.0, 6.0]
    res = continuation(F, J, F_lam, y0, -6.0, targets)
    assert res.completed, res.message
    assert [p.lam for p in res.points] == targets
    assert len(res.folds) == 2
    # the points at lam = 2 and 6 are on the upper branch, y > 1/sqrt(3)
    assert res.points[-1].y[0] == pytest.approx(2.0, abs=1e-10)
    assert res.points[-2].y[0] > 1 / np.sqrt(3)
    for p in res.points:
        assert abs(F(p.y, p.lam)[0]) < 1e-10


def test_rescaled_state_follows_a_branch_that_grows_by_orders_of_magnitude():
    # y = exp(5 lam) (1, 2): the state grows 2e4x from lam = 0 to 2 (like the nip's
    # pressures at interference). Measured from the start's scale, the arclength steps
    # shrink with |dy/dlam|; measured from the current state they do not.
    a = np.array([1.0, 2.0])
    F = lambda y, lam: y - np.exp(5 * lam) * a  # noqa: E731
    J = lambda y, lam: sp.identity(2, format="csr")  # noqa: E731
    F_lam = lambda y, lam: -5 * np.exp(5 * lam) * a  # noqa: E731
    targets = [1.0, 2.0]
    runs = {}
    for rescale in (False, True):
        opts = ContinuationOptions(max_step=0.25, max_steps=500, rescale_state=rescale)
        runs[rescale] = res = continuation(F, J, F_lam, a.copy(), 0.0, targets, opts)
        assert not res.folds
        for p in res.points:
            assert np.allclose(p.y, np.exp(5 * p.lam) * a, rtol=1e-10)
    assert runs[True].completed and runs[True].steps < 50, runs[True].steps
    # fixed scale: 500 steps end short of lam = 2 (steps of ~1e-4 in lam there)
    assert not runs[False].completed and runs[False].last_converged < 2.0


def test_continuation_stops_cleanly_where_no_solution_exists():
    # y^2 = lam has no real solution for lam < 0; the branch folds back at lam = 0
    F = lambda y, lam: np.array([y[0] ** 2 - lam])  # noqa: E731
    J = lambda y, lam: sp.csr_matrix([[2 * y[0]]])  # noqa: E731
    F_lam = lambda y, lam: np.array([-1.0])  # noqa: E731
    opts = ContinuationOptions(max_steps=200)
    res = continuation(F, J, F_lam, np.array([1.0]), 1.0, [0.5, -0.5], opts)
    assert not res.completed
    assert [p.lam for p in res.points] == [0.5]
    assert res.folds  # it found the fold and turned
    assert "before reaching -0.5" in res.message


def test_continuation_in_h0_matches_independent_solves():
    base = NipParameters(h0=4e-3, es=1e-4, ratio=0.3, de=1e-2)
    values = [4e-3, 1e-3, -1e-3, -4e-3]
    branch = trace_lubrication(base, "sls", "h0", values)
    assert branch.completed
    for res in branch.results:
        direct = solve_lubrication(res.params, "sls")
        assert res.q_star == pytest.approx(direct.q_star, rel=1e-9)


@pytest.mark.parametrize("parameter, values", [("es", [1e-5, 1e-4]), ("de", [1e-3, 1e-1]),
                                               ("ratio", [0.1, 0.5])])
def test_continuation_in_other_groups_matches_independent_solves(parameter, values):
    base = NipParameters(h0=-2e-3, es=3e-5, ratio=0.3, de=1e-2)
    branch = trace_lubrication(base, "sls", parameter, values)
    assert branch.completed
    for res, v in zip(branch.results, values, strict=True):
        assert getattr(res.params, parameter) == pytest.approx(v)
        assert res.q_star == pytest.approx(solve_lubrication(res.params, "sls").q_star, rel=1e-8)


@pytest.mark.parametrize("cover", ["spring", "sls"])
def test_prescribed_load_finds_the_gap_that_carries_it(cover):
    base = NipParameters(h0=-2e-3, es=1e-4, ratio=0.3, de=1e-2)
    res = solve_for_load(base, cover, 100.0)
    assert res.load == pytest.approx(100.0, rel=1e-9)
    direct = solve_lubrication(res.params, cover)
    assert direct.load == pytest.approx(100.0, rel=1e-7)
    assert direct.q_star == pytest.approx(res.q_star, rel=1e-8)
    # a larger load needs the rolls pressed harder together
    assert res.params.h0 < solve_for_load(base, cover, 40.0).params.h0


def test_a_load_the_cover_cannot_take_is_reported_with_the_last_converged_load():
    base = NipParameters(h0=-2e-3, es=1e-4, ratio=0.3, de=1e-2)
    with pytest.raises(ConvergenceError, match="load: .*cannot take this load") as info:
        solve_for_load(base, "sls", 1e4)
    assert info.value.last_converged is not None and info.value.last_converged > 67


# ---------------------------------------------------------------- factorisation reuse
def _bratu(n: int = 120):
    """-u'' = lam exp(u), u(0) = u(1) = 0 (fold at lam = 3.5138): sparse, counted J."""
    h = 1.0 / (n + 1)
    lap = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(n, n), format="csr") / h**2
    calls = {"J": 0}
    F = lambda y, lam: lap @ y - lam * np.exp(y)  # noqa: E731
    F_lam = lambda y, lam: -np.exp(y)  # noqa: E731

    def J(y, lam):
        calls["J"] += 1
        return sp.csr_matrix(lap - sp.diags(lam * np.exp(y)))
    return F, J, F_lam, np.zeros(n), calls


def _chord(**kw):
    return ContinuationOptions(newton=NewtonOptions(chord=True, **kw))


def test_a_quadratic_branch_is_predicted_exactly_after_two_natural_steps():
    """y(lam) = a + b lam + c lam^2: the quadratic predictor through the last three
    points is the branch itself, so from the third natural step on the corrector starts
    on the solution (0 iterations); the linear predictor is off by c dlam^2 there."""
    a, b, c = np.array([1.0, -2.0]), np.array([1.0, 0.5]), np.array([0.8, -0.6])
    F = lambda y, lam: y - (a + b * lam + c * lam**2)  # noqa: E731
    J = lambda y, lam: sp.identity(2, format="csr")  # noqa: E731
    F_lam = lambda y, lam: -(b + 2 * c * lam)  # noqa: E731
    targets = [0.1 * k for k in range(1, 9)]
    res = continuation(F, J, F_lam, a.copy(), 0.0, targets,
                       ContinuationOptions(max_step=0.25), y_scale=1.0)
    assert res.completed and [p.lam for p in res.points] == targets
    iterations = [p.newton.iterations for p in res.points]
    assert iterations[:2] == [1, 1] and iterations[2:] == [0] * 6, iterations
    for p in res.points:
        np.testing.assert_allclose(p.y, a + b * p.lam + c * p.lam**2, rtol=0, atol=1e-12)


def test_the_curvature_term_is_left_out_where_the_points_do_not_resolve_the_bend():
    from rollnip.numerics.continuation import _curvature_term

    # y = lam^2 through lam = 0, 1, 2, predicted at 3: the term is d2 (3 - 2)(3 - 1) = 2
    pts = [(0.0, np.array([0.0])), (1.0, np.array([1.0])), (2.0, np.array([4.0]))]
    assert _curvature_term(pts, 3.0, np.array([4.01]))[0] == pytest.approx(2.0)
    assert _curvature_term(pts, 3.0, np.array([4.0]))[0] == 0.0  # not below half the step
    assert _curvature_term(pts[1:], 3.0, np.array([4.01]))[0] == 0.0  # two points
    assert _curvature_term(pts, 1.5, np.array([4.01]))[0] == 0.0  # not beyond the last
    back = [pts[0], pts[2], pts[1]]  # lam turns back: a fold between the points
    assert _curvature_term(back, 0.5, np.array([4.01]))[0] == 0.0


def test_chord_correctors_land_on_the_same_points_with_fewer_jacobians():
    from rollnip.numerics.linear import LinearSolver

    targets = [0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.3, 3.5]
    runs = {}
    for chord in (False, True):
        F, J, F_lam, y0, calls = _bratu()
        opts = _chord() if chord else ContinuationOptions()
        res = continuation(F, J, F_lam, y0, 0.0, targets, opts, y_scale=1.0,
                           linear_solver=LinearSolver("superlu"))
        assert res.completed, res.message
        assert [p.lam for p in res.points] == targets
        for p in res.points:
            assert np.linalg.norm(F(p.y, p.lam)) < 1e-8
        runs[chord] = (res, calls["J"])
    (full, n_full), (chord, n_chord) = runs[False], runs[True]
    assert n_chord < n_full
    for a, b in zip(full.points, chord.points, strict=True):
        np.testing.assert_allclose(b.y, a.y, rtol=1e-10, atol=1e-12)
    assert sum(p.newton.chord_steps for p in chord.points) > 0
    assert all(p.newton.chord_steps == 0 for p in full.points)


def test_the_tangent_factorisation_serves_the_first_corrector():
    F, J, F_lam, y0, calls = _bratu()
    seen = []
    opts = replace(_chord(), initial_step=0.1)
    res = continuation(F, J, F_lam, y0, 0.0, [0.05, 1.0], opts, y_scale=1.0,
                       on_point=lambda p: seen.append(calls["J"]))
    assert res.completed
    first = res.points[0].newton
    # one natural step: J evaluated once, for the tangent, and the corrector converged
    # on chord steps with its factorisation
    assert first.factorizations == 0 and first.chord_steps > 0 and seen[0] == 1
    F2, J2, F_lam2, _, _ = _bratu()
    ref = continuation(F2, J2, F_lam2, y0, 0.0, [0.05, 1.0], replace(opts, newton=NewtonOptions()),
                       y_scale=1.0)
    for a, b in zip(ref.points, res.points, strict=True):
        np.testing.assert_allclose(b.y, a.y, rtol=1e-10, atol=1e-12)


def test_chord_continuation_passes_both_folds_of_an_s_curve():
    F, J, F_lam = _cubic()
    targets = [-3.0, 0.0, 0.3, 2.0, 6.0]
    full = continuation(F, J, F_lam, np.array([-2.0]), -6.0, targets)
    res = continuation(F, J, F_lam, np.array([-2.0]), -6.0, targets, _chord(chord_rate=0.1))
    assert res.completed, res.message
    assert len(res.folds) == 2
    for a, b in zip(full.points, res.points, strict=True):
        assert b.y[0] == pytest.approx(a.y[0], abs=1e-10)


def test_a_start_point_that_is_a_target_keeps_the_newton_solve_that_found_it():
    """The first point of a branch that starts at its first target reports the start
    solve's iterations, not the zero iterations of re-checking it."""
    from rollnip.numerics.newton import newton

    def F(y, lam):
        return np.array([y[0] ** 3 + y[0] - lam])

    def J(y, lam):
        return np.array([[3.0 * y[0] ** 2 + 1.0]])

    def F_lam(y, lam):
        return np.array([-1.0])

    start = newton(lambda y: F(y, 3.0), lambda y: J(y, 3.0), np.array([0.0]))
    assert start.converged and start.iterations > 2
    res = continuation(F, J, F_lam, start.x, 3.0, [3.0, 4.0], start_newton=start)
    assert res.completed
    first, second = res.points
    assert first.newton.iterations == start.iterations
    assert first.newton.residual_norms == start.residual_norms
    np.testing.assert_array_equal(first.y, start.x)
    assert second.newton.iterations >= 1
    # without it, the check's own (zero-iteration) solve
    plain = continuation(F, J, F_lam, start.x, 3.0, [3.0, 4.0])
    assert plain.points[0].newton.iterations == 0
