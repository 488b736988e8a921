"""The shared Newton core on small problems with known roots."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from rollnip import InputError, NewtonOptions, convergence_orders, newton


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
