"""The one linear-solver path (rollnip.numerics.linear): factor, check, order, border."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from rollnip import InputError
from rollnip.numerics.linear import MAX_BORDER, SOLVERS, Factor, LinearSolver, make_linear_solver

RNG = np.random.default_rng(8)


def _band_matrix(n: int = 60, seed: int = 0) -> sp.csr_matrix:
    """A non-symmetric banded matrix with a few zero diagonal entries (like the pressures)."""
    rng = np.random.default_rng(seed)
    a = sp.diags([rng.uniform(-1, 1, n - k) for k in (2, 1)] + [rng.uniform(2, 3, n)]
                 + [rng.uniform(-1, 1, n - k) for k in (1, 3)], [-2, -1, 0, 1, 3],
                 format="lil")
    for i in range(5, n, 11):  # zero pivots inside the band: partial pivoting copes
        a[i, i] = 0.0
        a[i, i - 1] = 2.5
    return sp.csr_matrix(a)


@pytest.mark.parametrize("backend", [s for s in SOLVERS if s != "pardiso"])
def test_every_backend_solves_and_checks_the_residual(backend: str) -> None:
    a = _band_matrix()
    b = RNG.standard_normal(a.shape[0])
    timings: dict[str, float] = {}
    solver = make_linear_solver(backend, timings=timings)
    f = solver.factor(a)
    assert isinstance(f, Factor)
    x = f(b)
    assert np.linalg.norm(a @ x - b) <= 1e-12 * np.linalg.norm(b)
    x2 = f(2 * b)  # the same factors, checked again
    assert np.allclose(x2, 2 * x, rtol=1e-12)
    np.testing.assert_allclose(solver(a, b), x, rtol=1e-12)
    assert set(timings) == {"factor", "backsolve", "check"}
    assert all(v >= 0 for v in timings.values())


def test_refinement_repairs_a_loose_factorisation_and_an_unrepairable_one_raises() -> None:
    a = _band_matrix()
    b = RNG.standard_normal(a.shape[0])
    exact = LinearSolver().factor(a)
    # a solve with 1e-6 relative errors: refinement with the same factors converges
    loose = Factor(a, lambda r: exact.solve_raw(r) * (1 + 1e-6 * RNG.standard_normal(r.size)),
                   tol=1e-12, refine=3, timings={}, name="loose")
    assert np.linalg.norm(a @ loose(b) - b) <= 1e-12 * np.linalg.norm(b)
    # a wrong "factorisation" fails the check after its refinement steps
    wrong = Factor(a, lambda r: 0.5 * exact.solve_raw(r), tol=1e-12, refine=2, timings={},
                   name="wrong")
    with pytest.raises(RuntimeError, match="relative residual"):
        wrong(b)
    with pytest.raises(RuntimeError):  # a singular matrix never passes the check
        LinearSolver().factor(sp.csr_matrix(np.diag([1.0, 0.0, 1.0])))(np.ones(3))


def test_a_permutation_is_applied_by_one_gather_cached_per_pattern() -> None:
    a = _band_matrix()
    p = RNG.permutation(a.shape[0])
    solver = LinearSolver(permutation=p)
    ordered = solver.ordered(a)
    ref = a[p][:, p].tocsc()
    assert abs(ordered - ref).max() == 0.0 and ordered.nnz == ref.nnz
    index = solver._pattern
    same_pattern = sp.csr_matrix((2.0 * a.data, a.indices.copy(), a.indptr.copy()), shape=a.shape)
    assert abs(solver.ordered(same_pattern) - 2.0 * ref).max() == 0.0
    assert solver._pattern is index  # not rebuilt for the same pattern
    other = _band_matrix(seed=1) + sp.eye(a.shape[0], k=5, format="csr")
    assert abs(solver.ordered(other) - other[p][:, p]).max() == 0.0
    assert solver._pattern is not index
    b = RNG.standard_normal(a.shape[0])
    x = solver.factor(a)(b)
    assert np.linalg.norm(a @ x - b) <= 1e-12 * np.linalg.norm(b)
    with pytest.raises(InputError):
        LinearSolver(permutation=np.array([0, 0, 1]))


@pytest.mark.parametrize("k", [1, 2, MAX_BORDER])
def test_bordered_systems_are_solved_by_block_elimination(k: int) -> None:
    a = _band_matrix()
    n = a.shape[0]
    c = sp.csr_matrix(RNG.standard_normal((n, k)))
    r = sp.csr_matrix(RNG.standard_normal((k, n)))
    d = sp.csr_matrix(RNG.standard_normal((k, k)) + 5 * np.eye(k))
    big = sp.bmat([[a, c], [r, d]], format="csr")
    b = RNG.standard_normal(n + k)
    solver = LinearSolver(permutation=RNG.permutation(n), tol=1e-10)
    x = solver(big, b)
    np.testing.assert_allclose(x, np.linalg.solve(big.toarray(), b), rtol=1e-9, atol=1e-12)
    with pytest.raises(ValueError, match="border"):
        solver(sp.block_diag([a, sp.eye(MAX_BORDER + 1)], format="csr"),
               np.ones(n + MAX_BORDER + 1))


def test_dense_matrices_and_unknown_backends() -> None:
    m = np.array([[2.0, 1.0], [1.0, 3.0]])
    np.testing.assert_allclose(LinearSolver()(m, np.array([1.0, 2.0])),
                               np.linalg.solve(m, [1.0, 2.0]))
    with pytest.raises(InputError) as info:
        LinearSolver("mumps")
    assert info.value.parameter == "solver"
