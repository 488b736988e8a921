"""The one linear-solver path (rollnip.numerics.linear): factor, check, order, border."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from solver_helpers import pardiso_off_by_ten_percent

from rollnip import InputError
from rollnip.numerics.linear import (
    MAX_BORDER,
    SOLVERS,
    Factor,
    LinearSolver,
    default_solver,
    make_linear_solver,
    pardiso_available,
)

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


# ---------------------------------------------------------------- station-ordered strips
def _block_tridiagonal(n_blocks: int = 30, size: int = 7, seed: int = 3) -> sp.csr_matrix:
    """A random non-symmetric block-tridiagonal matrix (the strip's station blocks) with
    zero diagonal entries (the pressures) and sparse off-diagonal blocks."""
    rng = np.random.default_rng(seed)
    n = n_blocks * size
    a = sp.lil_matrix((n, n))
    for k in range(n_blocks):
        lo = k * size
        d = rng.standard_normal((size, size)) + 4 * np.eye(size)
        d[size - 1, size - 1] = 0.0  # a zero pivot: partial pivoting across the blocks copes
        a[lo:lo + size, lo:lo + size] = d
        if k + 1 < n_blocks:  # coupling through the last few unknowns of the station
            a[lo + size - 3:lo + size, lo + size:lo + 2 * size] = rng.standard_normal((3, size))
            a[lo + size:lo + 2 * size, lo + size - 3:lo + size] = rng.standard_normal((size, 3))
    return sp.csr_matrix(a)


def _nip_jacobian() -> sp.csr_matrix:
    """A real one: the rigid nip's Navier-Stokes Jacobian at Re = 10 (1k unknowns; a wide
    gap, H0/R = 0.05, keeps its condition number at 4e6, so that solutions can agree to
    1e-10)."""
    import rollnip.fem as fem

    mesh = fem.nip_mesh(5e-2, 0.25, 40, 2)
    va, vb = fem.rigid_roll_velocities(mesh, 5e-2)
    prob = fem.NavierStokesProblem(mesh, va, vb, fem.FlowOptions(re=10.0))
    u = prob.initial_state()
    r, jac = prob.residual_and_jacobian(u)
    u = u + LinearSolver("superlu").factor(jac)(-r)
    return sp.csr_matrix(prob.residual_and_jacobian(u)[1])


@pytest.mark.parametrize("backend", [s for s in SOLVERS if s not in ("pardiso", "superlu")])
@pytest.mark.parametrize("matrix", ["block-tridiagonal", "nip"])
def test_every_backend_matches_superlu_on_strip_matrices_and_their_borders(
        backend: str, matrix: str) -> None:
    a = _block_tridiagonal() if matrix == "block-tridiagonal" else _nip_jacobian()
    n = a.shape[0]
    rng = np.random.default_rng(11)
    x_true = rng.standard_normal(n)
    b = a @ x_true
    ref = LinearSolver("superlu").factor(a)(b)
    x = LinearSolver(backend).factor(a)(b)
    # backward stable: residual at round-off; forward error within cond(A) eps (the nip's
    # cond 3.7e6 allows 8e-10: two orderings' answers differ by up to 4e-10 in a component)
    assert np.linalg.norm(a @ x - b) <= 1e-14 * np.linalg.norm(b)
    for y in (x, ref):
        assert np.linalg.norm(y - x_true) <= 1e-9 * np.linalg.norm(x_true)
    # bordered (the arclength row and column, the load equation): block elimination
    for k in (1, 2):
        # border columns in the range of A (like dF/dlam), rows like a unit tangent
        c = a @ rng.standard_normal((n, k))
        r = rng.standard_normal((k, n)) / np.sqrt(n)
        big = sp.bmat([[a, sp.csr_matrix(c)], [sp.csr_matrix(r), sp.csr_matrix(5 * np.eye(k))]],
                      format="csr")
        bb = big @ rng.standard_normal(n + k)
        order = np.arange(n)
        x_ref = LinearSolver("superlu", permutation=order).factor(big)(bb)
        x_k = LinearSolver(backend, permutation=order).factor(big)(bb)
        np.testing.assert_allclose(x_k, x_ref, rtol=1e-9, atol=1e-10 * np.abs(x_ref).max())


def test_one_blas_thread_holds_scipys_openblas_at_one_thread_and_restores_it() -> None:
    from rollnip.numerics import linear

    lib = linear._openblas_threads()
    if lib is None:
        pytest.skip("scipy's OpenBLAS not found in this process")
    get, put = lib
    before = int(get())
    with linear.one_blas_thread():
        assert int(get()) == 1
    assert int(get()) == before
    with pytest.raises(KeyError), linear.one_blas_thread():
        raise KeyError("restored on errors too")
    assert int(get()) == before


needs_mkl = pytest.mark.skipif(not pardiso_available(), reason="MKL (extra pardiso) absent")


@needs_mkl
def test_pardiso_reuses_its_analysis_and_never_solves_with_overwritten_factors() -> None:
    from rollnip.numerics.linear import _Pardiso

    for a in (_block_tridiagonal(), _nip_jacobian()):
        n = a.shape[0]
        rng = np.random.default_rng(2)
        b = a @ rng.standard_normal(n)
        solver = LinearSolver("pardiso")
        x = solver.factor(a)(b)
        # backward error at round-off; the forward error against SuperLU's answer is the
        # matrix's conditioning (1e-8 relative on the nip Jacobian)
        np.testing.assert_allclose(a @ x, b, rtol=0, atol=1e-13 * np.abs(b).max())
        np.testing.assert_allclose(x, LinearSolver("superlu").factor(a)(b), rtol=1e-7,
                                   atol=1e-7 * np.abs(x).max())
        backend = solver._factor
        assert isinstance(backend, _Pardiso)
        key = backend._key
        # the next matrix of the same pattern: numerical factorisation on the same analysis
        a2 = sp.csr_matrix((a.data * (1 + 0.01 * rng.standard_normal(a.nnz)), a.indices,
                            a.indptr), shape=a.shape)
        f2 = solver.factor(a2)
        assert backend._key is key
        np.testing.assert_allclose(a2 @ f2(b), b, rtol=0, atol=1e-9 * np.abs(b).max())
        # bordered, through the factors of the leading block
        big = sp.bmat([[a, sp.csr_matrix(a @ rng.standard_normal((n, 1)))],
                       [sp.csr_matrix(rng.standard_normal((1, n)) / np.sqrt(n)),
                        sp.csr_matrix([[5.0]])]],
                      format="csr")
        bb = big @ rng.standard_normal(n + 1)
        order = np.arange(n)
        np.testing.assert_allclose(LinearSolver("pardiso", permutation=order).factor(big)(bb),
                                   LinearSolver(permutation=order).factor(big)(bb),
                                   rtol=1e-9, atol=1e-10 * np.abs(bb).max())
        # more factorisations alive than slots: the oldest refuses to solve
        alive = [solver.factor(a2) for _ in range(_Pardiso.SLOTS)]
        with pytest.raises(RuntimeError, match="overwritten"):
            f2(b)
        alive[-1](b)
        # another pattern: a new analysis
        solver.factor(a + sp.eye(n, k=n // 2, format="csr"))
        assert backend._key is not key


@needs_mkl
def test_pardiso_analyses_again_when_the_values_leave_its_matching() -> None:
    """The scaling and matching of PARDISO's analysis belong to the values it saw.

    A cyclic matrix analysed with a dominant diagonal, then refactorised with that
    diagonal zero: on the old analysis the factorisation must perturb pivots (shown
    below), so the backend analyses the new values and the solve is exact.
    """
    from rollnip.numerics.linear import _Pardiso

    n = 201
    nxt = (np.arange(n) + 1) % n
    rows = np.concatenate([np.arange(n)] * 3)
    cols = np.concatenate([np.arange(n), nxt, np.roll(np.arange(n), 1)])

    def cyclic(diag: float, off: float) -> sp.csr_matrix:
        vals = np.concatenate([np.full(n, diag), np.full(n, off), np.full(n, 0.5 * off)])
        m = sp.csr_matrix((vals, (rows, cols)), shape=(n, n))
        m.sort_indices()
        return m

    first, second = cyclic(1.0, 1e-3), cyclic(0.0, 1.0)
    b = RNG.standard_normal(n)
    solver = LinearSolver("pardiso")
    np.testing.assert_allclose(first @ solver.factor(first)(b), b, atol=1e-12)
    backend = solver._factor
    assert isinstance(backend, _Pardiso) and backend.analyses == 1
    x = solver.factor(second)(b)
    assert backend.analyses == 2  # the refactorisation perturbed pivots: analysed again
    np.testing.assert_allclose(second @ x, b, atol=1e-12)
    # without the new analysis: perturbed pivots on the first matrix's matching
    stale = _Pardiso()
    stale._analyse(first)
    stale._factorise(second, 0)
    assert stale.perturbed > 0


@needs_mkl
def test_pardiso_analyses_again_for_fewer_threads_than_its_analysis_ran_on() -> None:
    """MKL's numerical factorisation on fewer threads than its analysis returns wrong
    factors (a residual of order 1 on this strip Laplacian, unchecked) or crashes: a
    factorisation inside ``threads.limited(1)`` after an analysis on two threads
    analyses again, and the unchecked solve is exact; back on two threads, again."""
    from rollnip.numerics import threads
    from rollnip.numerics.linear import _Pardiso

    if threads.count() < 2:
        pytest.skip("one core: every PARDISO call runs on one thread")
    n_x, n_y = 800, 10  # 8000 unknowns: below this PARDISO factorised on one thread
    t = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(n_x, n_x))
    s = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(n_y, n_y))
    a = sp.csr_matrix(sp.kronsum(s, t) + sp.diags(np.linspace(0.0, 1.0, n_x * n_y))
                      + sp.diags([0.3], [1], shape=(n_x * n_y, n_x * n_y)))
    a.sort_indices()
    b = RNG.standard_normal(a.shape[0])
    backend = _Pardiso()
    backend(a)
    assert backend.analyses == 1 and backend._threads == 2
    with threads.limited(1):
        x = backend(a)(b)
        assert backend.analyses == 2 and backend._threads == 1
    np.testing.assert_allclose(a @ x, b, rtol=0, atol=1e-12 * np.abs(b).max())
    x = backend(a)(b)
    assert backend.analyses == 3 and backend._threads == 2
    np.testing.assert_allclose(a @ x, b, rtol=0, atol=1e-12 * np.abs(b).max())


def test_the_default_solver_is_pardiso_where_mkl_is_installed() -> None:
    assert default_solver() == ("pardiso" if pardiso_available() else "superlu")
    assert LinearSolver().backend == default_solver()
    assert make_linear_solver().backend == default_solver()


def test_a_pardiso_solve_that_misses_the_tolerance_is_redone_by_superlu() -> None:
    """The fallback path, with a stand-in for a PARDISO factorisation whose solves are off
    by 10% (no MKL needed): SuperLU refactorises, the answer passes the check, and the
    solver keeps SuperLU."""
    a = _band_matrix()
    b = RNG.standard_normal(a.shape[0])
    exact = LinearSolver("superlu").factor(a)(b)
    for order in (None, np.arange(a.shape[0])[::-1]):
        solver = pardiso_off_by_ten_percent(order)
        x = solver.factor(a)(b)
        np.testing.assert_allclose(x, exact, rtol=1e-12, atol=1e-12)
        assert solver.timings["fallbacks"] == 1 and solver.backend == "superlu"
        solver.factor(a)(b)
        assert solver.timings["fallbacks"] == 1  # SuperLU from now on


@needs_mkl
def test_pardiso_leaves_the_two_level_factorisation_after_its_internal_error(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """MKL documents error -15 of the improved two-level factorisation (iparm[23] = 10)
    with weighted matching; seen on a thick cover's Jacobian. Here a stand-in raises it:
    the backend analyses again with the classic factorisation, keeps it, and solves."""
    from rollnip.numerics import linear
    from rollnip.numerics.linear import PardisoError, _Pardiso

    monkeypatch.setattr(linear, "TWO_LEVEL_MIN", 0)  # two-level on this small matrix too
    a = _nip_jacobian()
    b = RNG.standard_normal(a.shape[0])
    backend = _Pardiso()
    real = backend._call

    def failing(phase: int, mnum: int, m: sp.csr_matrix, rhs: np.ndarray) -> np.ndarray:
        if phase == 22 and backend._iparm[23] == 10:
            raise PardisoError(22, -15)
        return real(phase, mnum, m, rhs)

    backend._call = failing  # type: ignore[method-assign]
    x = backend(a)(b)
    assert not backend.two_level and backend._iparm[23] == 0 and backend.analyses == 2
    np.testing.assert_allclose(a @ x, b, rtol=0, atol=1e-12 * np.abs(b).max())
    backend(a)(b)
    assert backend.analyses == 2  # the classic factorisation from then on
