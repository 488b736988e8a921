"""Sparse direct solvers for the FEM Newton steps, each checked after the solve.

Backends (``make_linear_solver(name)``):

* ``"superlu"`` (default, ships with scipy): ``scipy.sparse.linalg.splu`` with
  ``permc_spec="NATURAL"``. The gap mesh numbers its unknowns along the strip
  (:mod:`._navier_stokes`), so the natural order is already a narrow band and
  any fill-reducing reordering (COLAMD, MMD) only widens it; partial
  pivoting copes with the zero pressure diagonal inside the band.
* ``"banded"``: LAPACK ``gbsv`` (``scipy.linalg.solve_banded``) on the band.
* ``"superlu-colamd"``: SuperLU with its default COLAMD ordering (reference).
* ``"pardiso"``: Intel MKL PARDISO via ``pypardiso`` (optional; pip-installable).

Every solve is followed by a residual check ``||A x - b|| <= tol ||b||``;
if it fails, up to ``refine`` steps of iterative refinement with the same
factors, then :class:`RuntimeError` (which :func:`rollnip.numerics.newton`
reports as a failed linear solve). Measured numbers: ``docs/fem.md``.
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

LinearSolver = Callable[[Any, np.ndarray], np.ndarray]
Factorization = Callable[[np.ndarray], np.ndarray]

SOLVERS = ("superlu", "banded", "superlu-colamd", "pardiso")


def vector_norm(a: np.ndarray) -> float:
    """Euclidean norm without BLAS.

    ``np.linalg.norm`` calls OpenBLAS, whose threads wake up against XLA's
    spinning worker threads once JAX has run: measured 4-8 ms for a 38k vector
    right after a Jacobian (50 us with OPENBLAS_NUM_THREADS=1); this plain
    reduction takes 0.1 ms.
    """
    a = np.asarray(a, dtype=float)
    return float(np.sqrt(np.sum(a * a)))


def _superlu(ordering: str) -> Callable[[sp.spmatrix], Factorization]:
    def factor(a: sp.spmatrix) -> Factorization:
        lu = spla.splu(sp.csc_matrix(a), permc_spec=ordering,
                       options={"SymmetricMode": False})
        return lu.solve
    return factor


def _banded(a: sp.spmatrix) -> Factorization:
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


def _pardiso(a: sp.spmatrix) -> Factorization:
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


def factorizer(name: str) -> Callable[[sp.spmatrix], Factorization]:
    """``factor(A) -> solve(b)`` of backend ``name`` (see :data:`SOLVERS`)."""
    if name == "superlu":
        return _superlu("NATURAL")
    if name == "superlu-colamd":
        return _superlu("COLAMD")
    if name == "banded":
        return _banded
    if name == "pardiso":
        return _pardiso
    raise InputError("solver", f"unknown linear solver {name!r}; choose one of {SOLVERS}")


def make_linear_solver(name: str = "superlu", *, tol: float = 1e-9, refine: int = 3,
                       timings: dict[str, float] | None = None) -> LinearSolver:
    """A checked direct solver ``solve(A, b)`` for :func:`rollnip.numerics.newton`.

    ``timings`` (if given) accumulates ``"factor"``, ``"backsolve"`` and ``"check"`` seconds.
    """
    factor = factorizer(name)
    acc = timings if timings is not None else {}
    for k in ("factor", "backsolve", "check"):
        acc.setdefault(k, 0.0)

    def solve(a: Any, b: np.ndarray) -> np.ndarray:
        if not sp.issparse(a):
            return np.linalg.solve(np.asarray(a), b)
        a = sp.csr_matrix(a)
        t0 = time.perf_counter()
        f = factor(a)
        t1 = time.perf_counter()
        x = f(b)
        t2 = time.perf_counter()
        bnorm = vector_norm(b) or 1.0
        res = b - a @ x
        rel = vector_norm(res) / bnorm
        k = 0
        while not rel <= tol and k < refine:
            x = x + f(res)
            res = b - a @ x
            rel = vector_norm(res) / bnorm
            k += 1
        t3 = time.perf_counter()
        acc["factor"] += t1 - t0
        acc["backsolve"] += t2 - t1
        acc["check"] += t3 - t2
        if not rel <= tol:
            raise RuntimeError(f"{name}: relative residual {rel:.2e} after {k} refinement "
                               f"steps exceeds {tol:.0e}")
        return x
    return solve
