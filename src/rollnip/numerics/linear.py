r"""Checked sparse direct solves: one factorisation and refinement path for every FEM model.

``LinearSolver(backend, permutation=...)`` is the one interface: ``factor(A)``
returns a :class:`Factor`, and calling the factor solves ``A x = b`` and checks
the residual after *every* solve::

    solver = LinearSolver("superlu", permutation=perm, tol=1e-8)
    f = solver.factor(A)      # ordering (cached per sparsity pattern) + LU
    x = f(b)                  # back-solve, ||A x - b|| <= tol ||b|| or refine, else RuntimeError
    x = solver(A, b)          # the same in one call: what rollnip.numerics.newton takes

* **Backends** (:data:`SOLVERS`, :func:`factorizer`): ``"superlu"`` (scipy's
  SuperLU, NATURAL column order: the FEM models number their unknowns along
  the strip, so the natural order is a narrow band), ``"banded"`` (LAPACK
  ``gbtrf``), ``"superlu-colamd"`` (SuperLU's fill-reducing order) and
  ``"pardiso"`` (MKL through the optional ``pypardiso``).
* **Ordering**: with ``permutation`` (new position ``k`` holds unknown
  ``permutation[k]``) the matrix is factorised as ``A[perm][:, perm]``. For a
  matrix with the same sparsity pattern as the previous one (a Newton
  iteration of the same problem) this is one gather of the data array through
  an index built once per pattern: refactoring with the same pattern costs the
  LU only.
* **Bordered systems**: with a permutation of size ``n``, a matrix of size
  ``n + k`` (``1 <= k <= MAX_BORDER``: the pseudo-arclength row and column of a
  continuation, the load equation of a prescribed load, or both) is solved by
  block elimination with the factors of its leading ``n x n`` block, so the
  dense border never enters the band.
* **Check**: after each solve ``r = b - A x``; while ``||r|| > tol ||b||`` up
  to ``refine`` steps of iterative refinement ``x += solve(r)`` with the same
  factors; if the residual is still too large, :class:`RuntimeError`, which
  :func:`rollnip.numerics.newton` reports as a failed linear solve (a
  non-finite residual fails the check too). Dense matrices go to LAPACK
  unchecked.

``timings`` (a dict, optional) accumulates ``"factor"`` (ordering, LU, border
elimination), ``"backsolve"`` (the first solve) and ``"check"`` (residual
checks and refinement) in seconds. Norms avoid BLAS (:func:`vector_norm`).

Example (a 1D Laplacian, any order of the unknowns):

>>> import numpy as np, scipy.sparse as sp
>>> A = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(5, 5), format="csr")
>>> solver = LinearSolver("superlu", permutation=np.arange(5)[::-1])
>>> x = solver.factor(A)(np.ones(5))
>>> bool(np.allclose(A @ x, 1.0))
True

Measured numbers (backends, orderings, refinement never needed on the FEM
matrices): ``docs/fem.md``, ``docs/ehl.md``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .._errors import InputError

__all__ = ["MAX_BORDER", "SOLVERS", "Factor", "LinearSolver", "factorizer",
           "make_linear_solver", "vector_norm"]

#: backend names of :func:`factorizer`
SOLVERS = ("superlu", "banded", "superlu-colamd", "pardiso")
#: most extra rows/columns a bordered system may have (block elimination)
MAX_BORDER = 4

RawSolve = Callable[[np.ndarray], np.ndarray]


def vector_norm(a: np.ndarray) -> float:
    """Euclidean norm without BLAS.

    ``np.linalg.norm`` calls OpenBLAS, whose threads wake up against XLA's
    spinning worker threads once JAX has run (a 38k vector: milliseconds instead
    of 0.1 ms; docs/fem.md).

    >>> vector_norm(np.array([3.0, 4.0]))
    5.0
    """
    a = np.asarray(a, dtype=float)
    return float(np.sqrt(np.sum(a * a)))


def _superlu(ordering: str) -> Callable[[Any], RawSolve]:
    def factor(a: Any) -> RawSolve:
        lu = spla.splu(sp.csc_matrix(a), permc_spec=ordering,
                       options={"SymmetricMode": False})
        return lu.solve
    return factor


def _banded(a: Any) -> RawSolve:
    coo = sp.coo_matrix(a)
    kl = int(max(0, np.max(coo.row - coo.col)))
    ku = int(max(0, np.max(coo.col - coo.row)))
    n = a.shape[0]
    # gbtrf storage: kl extra rows for the fill of partial pivoting
    ab = np.zeros((2 * kl + ku + 1, n))
    ab[kl + ku + coo.row - coo.col, coo.col] = coo.data
    lub, piv, info = sla.lapack.dgbtrf(ab, kl, ku, overwrite_ab=True)
    if info != 0:
        raise RuntimeError(f"banded LU failed (dgbtrf info = {info})")

    def solve(b: np.ndarray) -> np.ndarray:
        x, info2 = sla.lapack.dgbtrs(lub, kl, ku, b, piv)
        if info2 != 0:
            raise RuntimeError(f"banded solve failed (dgbtrs info = {info2})")
        return np.asarray(x)
    return solve


def _pardiso(a: Any) -> RawSolve:
    try:
        import pypardiso
    except ImportError as exc:  # pragma: no cover - optional backend
        raise InputError("solver", "'pardiso' needs the optional package pypardiso "
                                   "(pip install pypardiso)") from exc
    solver = pypardiso.PyPardisoSolver()
    a = sp.csr_matrix(a)
    solver.factorize(a)

    def solve(b: np.ndarray) -> np.ndarray:
        return np.asarray(solver.solve(a, b))
    return solve


def factorizer(name: str) -> Callable[[Any], RawSolve]:
    """The bare backend ``factor(A) -> solve(b)`` of ``name`` (see :data:`SOLVERS`; unchecked).

    Raises :class:`InputError` naming ``solver`` for an unknown name.
    """
    if name == "superlu":
        return _superlu("NATURAL")
    if name == "superlu-colamd":
        return _superlu("COLAMD")
    if name == "banded":
        return _banded
    if name == "pardiso":
        return _pardiso
    raise InputError("solver", f"unknown linear solver {name!r}; choose one of {SOLVERS}")


class Factor:
    """A factorised matrix ``A``: ``factor(b)`` solves ``A x = b`` with the residual checked.

    Made by :meth:`LinearSolver.factor`; ``matrix`` is ``A`` (CSR, the caller's
    numbering), ``solve_raw(b)`` the unchecked solve with the factors.
    """

    def __init__(self, matrix: sp.csr_matrix, solve_raw: RawSolve, *, tol: float, refine: int,
                 timings: dict[str, float], name: str) -> None:
        self.matrix = matrix
        self.solve_raw = solve_raw
        self.tol = tol
        self.refine = refine
        self.timings = timings
        self.name = name

    def __call__(self, b: np.ndarray) -> np.ndarray:
        """``x`` with ``||A x - b|| <= tol ||b||`` (refined if needed), else RuntimeError."""
        b = np.asarray(b, dtype=float)
        t0 = time.perf_counter()
        x = self.solve_raw(b)
        t1 = time.perf_counter()
        a = self.matrix
        bnorm = vector_norm(b) or 1.0
        res = b - a @ x
        rel = vector_norm(res) / bnorm
        k = 0
        while not rel <= self.tol and k < self.refine:
            x = x + self.solve_raw(res)
            res = b - a @ x
            rel = vector_norm(res) / bnorm
            k += 1
        t2 = time.perf_counter()
        acc = self.timings
        acc["backsolve"] = acc.get("backsolve", 0.0) + t1 - t0
        acc["check"] = acc.get("check", 0.0) + t2 - t1
        if not rel <= self.tol:
            raise RuntimeError(f"{self.name}: relative residual {rel:.2e} after {k} refinement "
                               f"steps exceeds {self.tol:.0e}")
        return x


class LinearSolver:
    """Checked direct solver: :meth:`factor` ``(A) -> Factor``, or ``solver(A, b) -> x``.

    Parameters
    ----------
    backend:
        One of :data:`SOLVERS` (``"superlu"``: SuperLU with NATURAL order).
    permutation:
        Optional order of the unknowns for the factorisation (``A[p][:, p]``;
        e.g. the coupled nip's station order, a band). Its size ``n`` also
        enables bordered matrices of size ``n + k`` (block elimination).
    tol, refine:
        Relative residual required after every solve and the most refinement
        steps tried to reach it.
    timings:
        Dict that accumulates ``"factor"``, ``"backsolve"``, ``"check"`` seconds.

    Calling the solver is what :func:`rollnip.numerics.newton` and
    :func:`rollnip.numerics.continuation` take as ``linear_solver``.
    """

    def __init__(self, backend: str = "superlu", *, permutation: np.ndarray | None = None,
                 tol: float = 1e-9, refine: int = 3,
                 timings: dict[str, float] | None = None) -> None:
        self.backend = backend
        self._factor = factorizer(backend)
        self.permutation = (None if permutation is None
                            else np.asarray(permutation, dtype=np.int64))
        if self.permutation is not None and not np.array_equal(
                np.sort(self.permutation), np.arange(self.permutation.size)):
            raise InputError("permutation", "must be a permutation of 0..n-1")
        self.tol = float(tol)
        self.refine = int(refine)
        self.timings = timings if timings is not None else {}
        for k in ("factor", "backsolve", "check"):
            self.timings.setdefault(k, 0.0)
        self._pattern: tuple[Any, ...] | None = None  # gather index of the last pattern

    @property
    def size(self) -> int | None:
        """Size of the system the permutation orders (None: any size, no borders)."""
        return None if self.permutation is None else int(self.permutation.size)

    def __call__(self, a: Any, b: np.ndarray) -> np.ndarray:
        if not sp.issparse(a):
            return np.asarray(np.linalg.solve(np.asarray(a), b))
        return self.factor(a)(b)

    # ----------------------------------------------------------------- factorisation
    def factor(self, a: Any) -> Factor:
        """Factorise ``a`` (sparse; ``n`` or, with a permutation, ``n + k`` unknowns)."""
        t0 = time.perf_counter()
        a = sp.csr_matrix(a)
        n = self.size
        m = a.shape[0]
        if n is None or m == n:
            raw = self._ordered_solve(a)
        elif n < m <= n + MAX_BORDER:
            raw = self._bordered_solve(a, n)
        else:
            raise ValueError(f"matrix of size {m} for a solver ordering {n} unknowns "
                             f"(at most {MAX_BORDER} border rows)")
        self.timings["factor"] = self.timings.get("factor", 0.0) + time.perf_counter() - t0
        return Factor(a, raw, tol=self.tol, refine=self.refine, timings=self.timings,
                      name=f"{self.backend} linear solve")

    def ordered(self, a: Any) -> sp.csc_matrix:
        """``a[p][:, p]`` as CSC (``a`` itself, as CSC, without a permutation).

        For a canonical CSR matrix with the pattern of the previous call this is
        one gather of its data array (the index is built once per pattern).
        """
        p = self.permutation
        if p is None:
            return sp.csc_matrix(a)
        a = sp.csr_matrix(a)
        if not a.has_canonical_format:
            return a[p][:, p].tocsc()
        cached = self._pattern
        if cached is None or not (
                a.shape == cached[0] and a.nnz == cached[1]
                and (a.indices is cached[2] or (np.array_equal(a.indptr, cached[3])
                                                and np.array_equal(a.indices, cached[2])))):
            marker = sp.csr_matrix((np.arange(1.0, a.nnz + 1.0), a.indices, a.indptr),
                                   shape=a.shape)
            b = marker[p][:, p].tocsc()
            b.sort_indices()
            cached = (a.shape, a.nnz, a.indices, a.indptr, b.data.astype(np.int64) - 1,
                      b.indices, b.indptr)
            self._pattern = cached
        idx, indices, indptr = cached[4:]
        return sp.csc_matrix((a.data[idx], indices, indptr), shape=a.shape)

    def _ordered_solve(self, a: sp.csr_matrix) -> RawSolve:
        p = self.permutation
        lu = self._factor(self.ordered(a))
        if p is None:
            return lu

        def solve(b: np.ndarray) -> np.ndarray:
            x = np.empty_like(b)
            x[p] = lu(b[p])
            return x
        return solve

    def _bordered_solve(self, a: sp.csr_matrix, n: int) -> RawSolve:
        """``[[J, C], [R, D]]`` by block elimination with the factors of ``J`` (n x n).

        ``Z = J^-1 C``, ``S = D - R Z`` (k x k): ``x2 = S^-1 (b2 - R J^-1 b1)``,
        ``x1 = J^-1 b1 - Z x2``. Factorising the whole matrix instead puts the dense
        border rows in the band, and partial pivoting on them destroys it (measured:
        docs/ehl.md).
        """
        sj = self._ordered_solve(a[:n, :n])
        c = a[:n, n:].toarray()
        r = a[n:, :n].toarray()
        d = a[n:, n:].toarray()
        z = np.column_stack([sj(c[:, i]) for i in range(c.shape[1])])
        # plain reductions, not BLAS (see vector_norm): the border is a few dense vectors
        schur = d - np.einsum("in,nj->ij", r, z)
        schur_inv = 1.0 / schur if schur.shape == (1, 1) else np.linalg.inv(schur)

        def solve(b: np.ndarray) -> np.ndarray:
            x1 = sj(b[:n])
            x2 = np.einsum("ij,j->i", schur_inv, b[n:] - np.einsum("in,n->i", r, x1))
            return np.concatenate([x1 - np.einsum("nj,j->n", z, x2), x2])
        return solve


def make_linear_solver(name: str = "superlu", *, tol: float = 1e-9, refine: int = 3,
                       timings: dict[str, float] | None = None) -> LinearSolver:
    """A checked direct solver ``solve(A, b)`` of backend ``name`` (no ordering).

    The same as ``LinearSolver(name, tol=tol, refine=refine, timings=timings)``; kept
    for :func:`rollnip.fem.solve_flow` and scripts.
    """
    return LinearSolver(name, tol=tol, refine=refine, timings=timings)
