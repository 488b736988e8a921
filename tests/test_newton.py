"""The shared Newton core on small problems with known roots."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from rollnip import InputError, NewtonOptions, convergence_orders, newton
from rollnip.numerics import default_linear_solver


def F(x):
    return np.array([x[0] ** 2 + x[1] ** 2 - 4.0, np.exp(x[0]) + x[1] - 1.0])


def J(x):
    return sp.csr_matrix([[2 * x[0], 2 * x[1]], [np.exp(x[0]), 1.0]])


def test_newton_converges_quadratically_to_the_root():
    res = newton(F, J, np.array([1.0, -1.5]))
    assert res.converged
    assert np.abs(F(res.x)).max() < 1e-12
    orders = convergence_orders(res.residual_norms)
    assert orders.max() > 1.9


def test_the_result_names_the_backend_that_solved_the_last_step():
    """A checked solver's backend (SuperLU once a PARDISO solve missed its tolerance: a
    stand-in for PARDISO whose solves are off by 10%, no MKL needed); "" for a plain
    callable."""
    from solver_helpers import pardiso_off_by_ten_percent

    from rollnip.numerics.linear import LinearSolver

    x0 = np.array([1.0, -1.5])
    assert newton(F, J, x0).linear_solver == ""
    assert newton(F, J, x0, linear_solver=LinearSolver("superlu")).linear_solver == "superlu"
    off = pardiso_off_by_ten_percent()
    res = newton(F, J, x0, linear_solver=off)
    assert res.converged and res.linear_solver == "superlu" and off.timings["fallbacks"] == 1


def test_combined_residual_and_jacobian_gives_the_same_iterates_with_fewer_jacobian_calls():
    calls = {"jac": 0}

    def jac(x):
        calls["jac"] += 1
        return J(x)

    a = newton(F, jac, np.array([1.0, -1.5]))
    n_separate = calls["jac"]
    calls["jac"] = 0
    b = newton(F, jac, np.array([1.0, -1.5]), residual_and_jacobian=lambda x: (F(x), J(x)))
    assert calls["jac"] == 0 and n_separate == a.iterations
    np.testing.assert_array_equal(a.x, b.x)
    assert a.residual_norms == b.residual_norms


def test_inadmissible_steps_are_halved_and_the_state_stays_admissible():
    # root of x^2 = 1 from x = 0.1; the first full step jumps to x = 5.05 (> 3, rejected)
    seen = []

    def admissible(x):
        seen.append(float(x[0]))
        return bool(x[0] < 3.0)

    res = newton(lambda x: x**2 - 1.0, lambda x: np.diag(2 * x), np.array([0.1]),
                 admissible=admissible)
    assert res.converged and res.x[0] == pytest.approx(1.0)
    assert res.damping[0] < 1.0
    assert seen[1] > 3.0  # the rejected trial


def test_non_convergence_is_reported_not_raised():
    res = newton(lambda x: x**2 + 1.0, lambda x: np.diag(2 * x), np.array([0.5]),
                 NewtonOptions(max_iterations=5))
    assert not res.converged
    assert res.message


def test_singular_jacobian_is_reported():
    res = newton(lambda x: x**2, lambda x: np.zeros((1, 1)), np.array([1.0]))
    assert not res.converged
    assert "linear solve" in res.message or "singular" in res.message


def test_newton_options_are_validated():
    with pytest.raises(InputError, match="max_iterations"):
        NewtonOptions(max_iterations=0)
    with pytest.raises(InputError, match="atol"):
        NewtonOptions(atol=-1.0)


# ---------------------------------------------------------------- chord (modified Newton)
def _bratu(n: int = 200, lam: float = 3.0):
    """-u'' = lam exp(u) on (0, 1), u(0) = u(1) = 0, finite differences: a sparse system."""
    h = 1.0 / (n + 1)
    lap = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(n, n), format="csr") / h**2

    def F(u):
        return lap @ u - lam * np.exp(u)

    def J(u):
        return sp.csr_matrix(lap - sp.diags(lam * np.exp(u)))
    return F, J, np.zeros(n)


def test_full_newton_is_unchanged_and_quadratic_with_one_factorisation_per_step():
    F_, J_, u0 = _bratu()
    res = newton(F_, J_, u0)
    assert res.converged and res.chord_steps == 0
    assert res.factorizations == res.iterations
    assert convergence_orders(res.residual_norms).max() > 1.9
    # chord steps never kept (rate too strict): the same iterates as full Newton
    strict = newton(F_, J_, u0, NewtonOptions(chord=True, chord_rate=1e-300))
    assert strict.chord_steps == 0 and strict.factorizations == strict.iterations
    np.testing.assert_allclose(strict.residual_norms, res.residual_norms, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(strict.x, res.x, rtol=1e-12)


@pytest.mark.parametrize("rate", [0.1, 0.25, 0.5])
def test_chord_steps_reach_the_same_root_with_fewer_factorisations(rate):
    from rollnip.numerics.linear import LinearSolver

    F_, J_, u0 = _bratu()
    full = newton(F_, J_, u0, linear_solver=LinearSolver("superlu"))
    solver = LinearSolver("superlu")
    res = newton(F_, J_, u0, NewtonOptions(chord=True, chord_rate=rate), linear_solver=solver)
    assert res.converged, res.message
    assert res.chord_steps > 0 and res.factorizations < full.factorizations
    assert res.iterations == res.factorizations + res.chord_steps
    assert np.linalg.norm(F_(res.x)) <= 1e-10 + 1e-12 * full.residual_norms[0]
    np.testing.assert_allclose(res.x, full.x, rtol=1e-10, atol=1e-12)
    # every chord step cut the residual (else it would have been discarded)
    r = np.asarray(res.residual_norms)
    assert np.all(r[1:] < r[:-1])


def test_the_residual_check_runs_after_every_chord_solve(monkeypatch):
    from rollnip.numerics import linear

    calls = []
    original = linear.Factor.__call__

    def counted(self, b):
        calls.append(self.matrix.shape)
        return original(self, b)

    monkeypatch.setattr(linear.Factor, "__call__", counted)
    F_, J_, u0 = _bratu()
    res = newton(F_, J_, u0, NewtonOptions(chord=True),
                 linear_solver=linear.LinearSolver("superlu"))
    assert res.converged and res.chord_steps > 0
    assert len(calls) == res.iterations  # one checked solve per step, chord or not


def test_a_chord_step_that_does_not_lower_the_residual_is_replaced_by_a_newton_step():
    from rollnip.numerics.newton import FactorReuse, factorize

    F_, J_, u0 = _bratu()
    # a factorisation of -J: its step goes uphill, raising the residual
    wrong = -J_(u0)
    reuse = FactorReuse(factorize(default_linear_solver, wrong), u0.size)
    res = newton(F_, J_, u0, NewtonOptions(chord=True), reuse=reuse)
    assert res.converged
    ref = newton(F_, J_, u0)
    np.testing.assert_allclose(res.x, ref.x, rtol=1e-10, atol=1e-12)
    assert res.factorizations >= 1
    assert reuse.solve is not None and reuse.size == u0.size  # the fresh one is kept
    # a factorisation of another size is never used
    other = FactorReuse(factorize(default_linear_solver, sp.identity(3, format="csr")), 3)
    res2 = newton(F_, J_, u0, NewtonOptions(chord=True), reuse=other)
    assert res2.converged and res2.iterations == res2.factorizations + res2.chord_steps
    assert other.size == u0.size


def test_reuse_hands_the_factorisation_to_the_next_solve():
    from rollnip.numerics.newton import FactorReuse

    F_, J_, u0 = _bratu()
    reuse = FactorReuse()
    opts = NewtonOptions(chord=True, chord_rate=0.3, chord_max=20)
    first = newton(F_, J_, u0, opts, reuse=reuse)
    # a nearby problem (lam 3.0 -> 3.01) from the last root: chord steps all the way
    F2, J2, _ = _bratu(lam=3.01)
    second = newton(F2, J2, first.x, opts, reuse=reuse)
    cold = newton(F2, J2, first.x, opts)
    assert second.converged and cold.converged
    assert second.factorizations == 0 < cold.factorizations
    np.testing.assert_allclose(second.x, cold.x, rtol=1e-10, atol=1e-12)
    # without chord the holder is ignored
    off = newton(F2, J2, first.x, reuse=reuse)
    assert off.chord_steps == 0


@pytest.mark.parametrize("kind", ["dense", "sparse", "callable"])
def test_chord_steps_with_any_linear_solver(kind):
    F_, J_, u0 = _bratu(n=40)
    jac = (lambda u: J_(u).toarray()) if kind == "dense" else J_
    solver = (lambda a, b: default_linear_solver(a, b)) if kind == "callable" \
        else default_linear_solver
    res = newton(F_, jac, u0, NewtonOptions(chord=True), linear_solver=solver)
    ref = newton(F_, J_, u0)
    assert res.converged and res.chord_steps > 0
    np.testing.assert_allclose(res.x, ref.x, rtol=1e-10, atol=1e-12)


def test_chord_with_residual_and_jacobian_and_damped_starts():
    # x^2 = 1 from x = 0.1 (the first full step is rejected by admissible): damped steps
    # never lead to chord steps, the converged root is the same
    res = newton(lambda x: x**2 - 1.0, lambda x: np.diag(2 * x), np.array([0.1]),
                 NewtonOptions(chord=True), admissible=lambda x: bool(x[0] < 3.0),
                 residual_and_jacobian=lambda x: (x**2 - 1.0, np.diag(2 * x)))
    assert res.converged and res.x[0] == pytest.approx(1.0, abs=1e-10)
    assert res.damping[0] < 1.0


def test_chord_options_are_validated():
    with pytest.raises(InputError, match="chord_rate"):
        NewtonOptions(chord=True, chord_rate=1.0)
    with pytest.raises(InputError, match="chord_max"):
        NewtonOptions(chord_max=0)


def test_a_chord_step_at_round_off_converges_without_another_factorisation():
    """A linear system whose residual has a noise floor that rises with each evaluation
    (round-off that the steps cannot beat: 3e-14 times a fixed vector after the first
    step, 5e-14 after the next), the target below it: the first step solves
    the system, the chord step after it is at round-off (below ``step_tol``) and ends the
    iteration, as a full step there would. Without that rule the chord step, which
    cannot lower such a residual, was replaced by a second factorisation."""
    rng = np.random.default_rng(0)
    a = sp.csr_matrix(np.eye(40) * 4.0 + rng.standard_normal((40, 40)))
    b = rng.standard_normal(40)
    noise = rng.standard_normal(40)
    calls = [0]

    def f(x):
        calls[0] += 1
        return a @ x - b + 1e-14 * calls[0] ** 2 * noise

    res = newton(f, lambda x: a, np.zeros(40), NewtonOptions(atol=0.0, rtol=0.0, chord=True))
    assert res.converged and res.message == "converged (step below tolerance)"
    assert (res.factorizations, res.chord_steps) == (1, 1)
    np.testing.assert_allclose(a @ res.x, b, atol=1e-10)


def test_held_unknowns_have_identity_columns_and_chord_steps_converge():
    """``holding``: the held unknowns' rows become ``y - values`` and their columns the
    identity's (their state-dependent entries would turn round-off in a held unknown
    into steps of the others); Newton with chord steps on it reaches the root of the
    free unknowns' equations at the held values."""
    from rollnip.numerics.newton import holding

    def both(y):
        a, c = y
        r = np.array([a**2 * (1.0 + c**2) - 4.0, c - a])
        jac = sp.csr_matrix([[2.0 * a * (1.0 + c**2), 2.0 * a**2 * c], [-1.0, 1.0]])
        return r, jac

    held, held_r = holding(both, np.array([1]), np.array([3.0]),
                           residual=lambda y: both(y)[0])
    y0 = np.array([1.0, 3.0])
    r, jac = held(y0)
    np.testing.assert_array_equal(jac.toarray()[:, 1], [0.0, 1.0])
    np.testing.assert_array_equal(held_r(y0), r)
    res = newton(held_r, lambda y: held(y)[1], y0, NewtonOptions(chord=True))
    assert res.converged and res.chord_steps >= 1
    np.testing.assert_allclose(res.x, [2.0 / np.sqrt(10.0), 3.0], rtol=1e-12)


def test_stall_gives_up_damped_steps_that_creep_towards_a_barrier():
    # F = x + 1 with its root beyond the admissible set x > -0.01: every step from x = 1
    # is damped to the barrier and the residual creeps from 1 towards 0.99
    args = (lambda x: x + 1.0, lambda x: np.array([[1.0]]), np.array([1.0]))
    patient = newton(*args, NewtonOptions(min_damping=2.0**-40),
                     admissible=lambda x: x[0] > -0.01)
    quick = newton(*args, NewtonOptions(min_damping=2.0**-40, stall=3),
                   admissible=lambda x: x[0] > -0.01)
    assert not patient.converged and patient.iterations == 14
    assert not quick.converged and quick.iterations == 4 and quick.message.startswith("stalled")
    # full steps reset the count: arctan from x = 3 (one damped step, then quadratic)
    a = newton(np.arctan, lambda x: np.array([[1.0 / (1.0 + x[0] ** 2)]]), np.array([3.0]),
               NewtonOptions(stall=3))
    assert a.converged and a.iterations == 4
    with pytest.raises(InputError, match="stall"):
        NewtonOptions(stall=-1)
