r"""Checked sparse direct solves: one factorisation and refinement path for every FEM model.

``LinearSolver(backend, permutation=...)`` is the one interface: ``factor(A)``
returns a :class:`Factor`, and calling the factor solves ``A x = b`` and checks
the residual after *every* solve::

    solver = LinearSolver("superlu", permutation=perm, tol=1e-8)
    f = solver.factor(A)      # ordering (cached per sparsity pattern) + LU
    x = f(b)                  # back-solve, ||A x - b|| <= tol ||b|| or refine, else RuntimeError
    x = solver(A, b)          # the same in one call: what rollnip.numerics.newton takes

* **Backends** (:data:`SOLVERS`, :func:`factorizer`): ``"pardiso"`` (MKL PARDISO
  through its own binding, the optional ``mkl`` wheel; its analysis is done once per
  sparsity pattern, then numerical factorisations only; it orders the matrix itself),
  ``"superlu"`` (scipy's SuperLU, NATURAL column order: the FEM models number their
  unknowns along the strip, so the natural order is a narrow band), ``"banded"``
  (LAPACK ``gbtrf``/``gbtrs`` with scipy's OpenBLAS held at one thread,
  :func:`one_blas_thread`) and ``"superlu-colamd"`` (SuperLU's fill-reducing order).
  :func:`default_solver` is PARDISO where MKL is installed, else SuperLU NATURAL, by
  measurement (``benchmarks/bench_strip_solver.py``, FEM Jacobians of 38k-600k
  unknowns, 2 shared cores, PARDISO on two threads): PARDISO's numerical
  refactorisation 0.35-0.44x SuperLU's time, its back-solves about half; the band LU
  0.6-0.8x and a station-block LU on dense LAPACK blocks 0.8-0.9x, with equal or
  slower back-solves (docs/fem.md).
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
  factors. A PARDISO factor that still misses ``tol`` is replaced by SuperLU's
  (partial pivoting; PARDISO pivots statically, with perturbations), and that
  solver keeps SuperLU from then on (``timings["fallbacks"]`` counts these); if the
  residual is still too large, :class:`RuntimeError`, which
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

import contextlib
import ctypes
import ctypes.util
import glob
import os
import re
import sys
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .._errors import InputError
from . import threads as _threads

__all__ = ["MAX_BORDER", "SOLVERS", "Factor", "LinearSolver", "default_solver", "factorizer",
           "make_linear_solver", "one_blas_thread", "pardiso_available", "vector_norm"]

#: backend names of :func:`factorizer`
SOLVERS = ("superlu", "banded", "superlu-colamd", "pardiso")
#: backends that choose their own fill-reducing order (a permutation only enables borders)
SELF_ORDERING = ("pardiso",)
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


_OPENBLAS: list[Any] = []  # [(get, set) or None], found once


def _openblas_threads() -> Any:
    """``(get, set)`` thread-count functions of scipy's bundled OpenBLAS, or None."""
    if not _OPENBLAS:
        found = None
        try:
            with open("/proc/self/maps") as fh:
                paths = set(re.findall(r"(/\S*openblas\S*\.so\S*)", fh.read()))
            # scipy's own copy first (numpy's has only the ILP64 ``...64_`` symbols)
            for path in sorted(paths, key=lambda p: ("scipy.libs" not in p, p)):
                lib = ctypes.CDLL(path)
                for prefix in ("scipy_openblas", "openblas"):
                    get = getattr(lib, f"{prefix}_get_num_threads", None)
                    put = getattr(lib, f"{prefix}_set_num_threads", None)
                    if get is not None and put is not None:
                        found = (get, put)
                        break
                if found is not None:
                    break
        except OSError:  # not Linux, or no such library: leave the threads alone
            found = None
        _OPENBLAS.append(found)
    return _OPENBLAS[0]


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """scipy's OpenBLAS (the one ``scipy.linalg.lapack`` calls) at one thread inside the block.

    The band LU's BLAS calls are small; with two threads on two shared cores (other
    processes, XLA's worker threads) OpenBLAS's threads wait on each other: measured
    on the FEM Jacobians (``benchmarks/bench_strip_solver.py``) ``dgbtrf`` took 3.7-28.5 s
    at 147k unknowns, 8 elements across, instead of 0.50-0.72 s on one thread, and
    15.7-30 s instead of 2.4-4.6 s at 144k, 16 across. A no-op where the library is not
    found.
    """
    lib = _openblas_threads()
    if lib is None:
        yield
        return
    get, put = lib
    old = int(get())
    if old != 1:
        put(1)
    try:
        yield
    finally:
        if old != 1:
            put(old)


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
    with one_blas_thread():
        lub, piv, info = sla.lapack.dgbtrf(ab, kl, ku, overwrite_ab=True)
    if info != 0:
        raise RuntimeError(f"banded LU failed (dgbtrf info = {info})")

    def solve(b: np.ndarray) -> np.ndarray:
        with one_blas_thread():
            x, info2 = sla.lapack.dgbtrs(lub, kl, ku, b, piv)
        if info2 != 0:
            raise RuntimeError(f"banded solve failed (dgbtrs info = {info2})")
        return np.asarray(x)
    return solve


_MKL: list[Any] = []  # [the MKL runtime library (ctypes) or None], loaded once


def _mkl_runtime() -> Any:
    """MKL's single runtime library (``mkl_rt``, from the ``mkl`` wheel), or None.

    Looked for in this environment's library folder (where the wheel puts it), then on
    the system's library path. Loading it takes about a millisecond (no import of
    ``pypardiso``, whose recursive search of the environment took 0.2-0.8 s).
    """
    if not _MKL:
        # MKL's OpenMP threads spin 200 ms after each call by default, taking the core
        # that JAX's kernels and the other solve thread want; 5 ms (Fig. 5 curve: 2.4-3.2
        # s against 2.6-3.4 s, and no core lost between solves). A user's value stays.
        os.environ.setdefault("KMP_BLOCKTIME", "5")
        # the same answer on every run: two MKL threads otherwise sum in the order they
        # finish (the coupled base case's surface flux / q* varied 1e-15 .. 1.1e-12 from
        # run to run; the same 2.6e-13 every time with this; Fig. 5 curve 3.2-3.7 s
        # against 2.9-3.2 s)
        os.environ.setdefault("MKL_CBWR", "AUTO,STRICT")
        lib = None
        candidates = sorted(glob.glob(os.path.join(sys.prefix, "lib", "libmkl_rt.so*"))
                            + glob.glob(os.path.join(sys.prefix, "Library", "bin",
                                                     "mkl_rt*.dll")), key=len)
        for path in candidates:
            try:
                lib = ctypes.CDLL(path)
                break
            except OSError:
                continue
        if lib is None:
            found = ctypes.util.find_library("mkl_rt")
            if found is not None:
                with contextlib.suppress(OSError):
                    lib = ctypes.CDLL(found)
        if lib is not None and not hasattr(lib, "pardiso"):
            lib = None
        _MKL.append(lib)
    return _MKL[0]


def pardiso_available() -> bool:
    """Whether MKL PARDISO can be loaded (the optional ``mkl`` wheel, extra ``pardiso``)."""
    return _mkl_runtime() is not None


def default_solver() -> str:
    """The default backend: ``"pardiso"`` where MKL is installed, else ``"superlu"``.

    Chosen by measurement (``benchmarks/bench_strip_solver.py``, ``bench_ehl.py``,
    docs/fem.md): PARDISO's numerical factorisation with its analysis reused takes
    0.35-0.44x SuperLU NATURAL's time on the rigid-nip Jacobians (38k-600k unknowns) and
    0.27-0.29x on the coupled nip's (8k), on two threads; its back-solves about half.
    """
    return "pardiso" if pardiso_available() else "superlu"


#: PARDISO's control parameters (MKL's ``iparm``, zero-based indices) that differ from 0:
#: user values (0), nested-dissection order from METIS (1), PARDISO's own iterative
#: refinement only after perturbed pivots (7; :class:`Factor` checks every solve), pivot
#: perturbation 1e-13 (9), scaling and weighted matching for the saddle-point rows with
#: zero diagonals (10, 12), report the fill (17), zero-based indices (34)
PARDISO_IPARM = {0: 1, 1: 2, 7: 0, 9: 13, 10: 1, 12: 1, 17: -1, 34: 1}
#: from this many unknowns PARDISO's improved two-level factorisation (iparm[23] = 10);
#: below, the classic one. Medians on two threads, two-level / classic: rigid-nip
#: Jacobians 1.09x at 9.6k unknowns, 0.87x at 19k, 0.75x at 38k, 0.92x at 154k; the
#: coupled nip's 8k 1.8x. With the minimum-degree order it gave garbage (which the check
#: catches); after its internal error -15 (documented by MKL for this setting with
#: weighted matching; a thick cover's Jacobian raised it) a solver keeps the classic one
TWO_LEVEL_MIN = 16_000


class PardisoError(RuntimeError):
    """A PARDISO phase that returned an error code (MKL's ``error`` argument)."""

    def __init__(self, phase: int, code: int) -> None:
        super().__init__(f"PARDISO phase {phase} failed (error {code})")
        self.phase = phase
        self.code = code


class _Pardiso:
    """MKL PARDISO (optional ``mkl``) with its analysis reused per sparsity pattern.

    The analysis (phase 11: scaling and weighted matching from the matrix's values,
    fill-reducing order, symbolic factorisation) runs once for a pattern; each matrix of
    that pattern is then only factorised numerically (phase 22) into one of
    :attr:`SLOTS` factor slots sharing the analysis (PARDISO's ``maxfct`` / ``mnum``),
    and solved by phase 33, on :func:`rollnip.numerics.threads.count` MKL threads.

    The analysis belongs to its thread count: a numerical factorisation on fewer MKL
    threads than the analysis ran on returns wrong factors or crashes the process (MKL
    2026.2, measured: a strip Laplacian analysed on two threads and factorised on one
    solved with residual 1.9), so a factorisation under another
    :func:`rollnip.numerics.threads.limited` count analyses again; solves run on at
    most the analysis' count.

    The scaling and matching belong to the values the analysis saw: a numerical
    factorisation that perturbs more pivots than the first one after the analysis did
    (the values have moved too far from them) analyses again with the current matrix and
    refactorises (some matrices need a perturbed pivot even on their own analysis: the
    coupled nip's base case, one). A solve whose slot has since been refilled (more than
    :attr:`SLOTS` factorisations alive) raises :class:`RuntimeError` instead of using the
    wrong factors. Measured on the FEM Jacobians (``benchmarks/bench_strip_solver.py``,
    docs/fem.md).
    """

    SLOTS = 4

    def __init__(self) -> None:
        self._pt = np.zeros(64, dtype=np.int64)  # PARDISO's internal handle
        self._iparm = np.zeros(64, dtype=np.int32)
        self._key: Any = None  # the analysed pattern (see _analyse)
        self._generation = [0] * self.SLOTS
        self._next = 0
        self.analyses = 0  # phase-11 calls (tests, benchmarks)
        self.two_level = True  # the two-level factorisation from TWO_LEVEL_MIN, until -15
        self.perturbed = 0  # pivots perturbed in the last numerical factorisation
        self._baseline = 0  # ... in the first one after the analysis
        self._threads = 0  # MKL threads of the analysis (see the class docstring)

    def _call(self, phase: int, mnum: int, a: sp.csr_matrix, b: np.ndarray) -> np.ndarray:
        lib = _mkl_runtime()
        threads = min(self._threads, _threads.count()) if phase == 33 else self._threads
        x = np.zeros_like(b)
        err = ctypes.c_int32(0)
        i32 = ctypes.POINTER(ctypes.c_int32)
        f64 = ctypes.POINTER(ctypes.c_double)
        indptr, indices = self._key[1], self._key[2]
        n = a.shape[0]
        set_local = getattr(lib, "MKL_Set_Num_Threads_Local", None)
        old = set_local(threads) if set_local is not None else None
        try:
            lib.pardiso(self._pt.ctypes.data_as(ctypes.c_void_p),
                        ctypes.byref(ctypes.c_int32(self.SLOTS)),
                        ctypes.byref(ctypes.c_int32(mnum)),
                        ctypes.byref(ctypes.c_int32(11)),  # real non-symmetric
                        ctypes.byref(ctypes.c_int32(phase)),
                        ctypes.byref(ctypes.c_int32(n)),
                        a.data.ctypes.data_as(f64), indptr.ctypes.data_as(i32),
                        indices.ctypes.data_as(i32), ctypes.c_void_p(None),
                        ctypes.byref(ctypes.c_int32(1)), self._iparm.ctypes.data_as(i32),
                        ctypes.byref(ctypes.c_int32(0)), b.ctypes.data_as(f64),
                        x.ctypes.data_as(f64), ctypes.byref(err))
        finally:
            if set_local is not None:
                set_local(old)
        if err.value != 0:
            raise PardisoError(phase, err.value)
        return x

    def _release(self) -> None:
        if self._key is not None and _mkl_runtime() is not None:
            with contextlib.suppress(Exception):
                shape = self._key[0]
                empty = sp.csr_matrix(shape)
                self._call(-1, 1, empty, np.zeros(shape[0]))
        self._key = None

    def __del__(self) -> None:
        self._release()

    def _analyse(self, m: sp.csr_matrix) -> None:
        self._release()
        self._pt[:] = 0
        self._iparm[:] = 0
        for k, v in PARDISO_IPARM.items():
            self._iparm[k] = v
        self._iparm[23] = 10 if self.two_level and m.shape[0] >= TWO_LEVEL_MIN else 0
        # the pattern (zero-based, 32-bit) and the caller's index array, to know it again
        self._key = (m.shape, m.indptr.astype(np.int32), m.indices.astype(np.int32),
                     m.indices)
        self._generation = [g + 1 for g in self._generation]  # old factors are stale
        self._threads = _threads.count()
        self._call(11, 1, m, np.zeros(m.shape[0]))
        self.analyses += 1

    def _factorise(self, m: sp.csr_matrix, slot: int) -> None:
        try:
            self._call(22, slot + 1, m, np.zeros(m.shape[0]))
        except PardisoError as exc:
            # -15: the improved two-level factorisation's internal error with weighted
            # matching (MKL's documentation); this solver keeps the classic one
            if exc.code != -15 or not self._iparm[23]:
                raise
            self.two_level = False
            self._analyse(m)
            self._call(22, slot + 1, m, np.zeros(m.shape[0]))
        self.perturbed = int(self._iparm[13])

    def __call__(self, a: Any) -> RawSolve:
        if _mkl_runtime() is None:
            raise InputError("solver", "'pardiso' needs MKL: pip install 'rollnip[pardiso]' "
                                       "(or pip install mkl)")
        m = sp.csr_matrix(a, dtype=float)
        if not m.has_sorted_indices:
            m = m.copy()
            m.sort_indices()
        key = self._key
        fresh = key is None or self._threads != _threads.count() or not (
            m.shape == key[0] and (m.indices is key[3] or (
                np.array_equal(m.indptr, key[1]) and np.array_equal(m.indices, key[2]))))
        if fresh:
            if m.shape[0] != m.shape[1] or not np.all(np.diff(m.indptr)):
                raise RuntimeError("PARDISO needs a square matrix without empty rows")
            self._analyse(m)
        slot = self._next
        self._next = (slot + 1) % self.SLOTS
        self._generation[slot] += 1
        self._factorise(m, slot)
        if fresh:
            self._baseline = self.perturbed
        elif self.perturbed > self._baseline:
            # more perturbed pivots than on the analysed values: the scaling and matching
            # were made for other values, analyse these (older factors become stale)
            self._analyse(m)
            self._factorise(m, slot)
            self._baseline = self.perturbed
        generation = self._generation[slot]

        def solve(b: np.ndarray) -> np.ndarray:
            if self._generation[slot] != generation:
                raise RuntimeError(f"PARDISO factors overwritten (more than {self.SLOTS} "
                                   "factorisations alive)")
            return self._call(33, slot + 1, m, np.ascontiguousarray(b, dtype=float))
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
        return _Pardiso()
    raise InputError("solver", f"unknown linear solver {name!r}; choose one of {SOLVERS}")


class _MissedTolerance(RuntimeError):
    """A checked solve whose residual stayed above the tolerance."""


class Factor:
    """A factorised matrix ``A``: ``factor(b)`` solves ``A x = b`` with the residual checked.

    Made by :meth:`LinearSolver.factor`; ``matrix`` is ``A`` (CSR, the caller's
    numbering), ``solve_raw(b)`` the unchecked solve with the factors.
    """

    def __init__(self, matrix: sp.csr_matrix, solve_raw: RawSolve, *, tol: float, refine: int,
                 timings: dict[str, float], name: str,
                 fallback: Callable[[], tuple[RawSolve, str]] | None = None) -> None:
        self.matrix = matrix
        self.solve_raw = solve_raw
        self.tol = tol
        self.refine = refine
        self.timings = timings
        self.name = name
        self.fallback = fallback

    def __call__(self, b: np.ndarray) -> np.ndarray:
        """``x`` with ``||A x - b|| <= tol ||b||`` (refined if needed), else RuntimeError.

        A factor with a ``fallback`` (PARDISO's) whose refined solve misses ``tol``
        refactorises the matrix with the fallback (SuperLU, partial pivoting) and solves
        again; it keeps the fallback's factors.
        """
        b = np.asarray(b, dtype=float)
        try:
            return self._solve(b)
        except _MissedTolerance:
            if self.fallback is None:
                raise
            t0 = time.perf_counter()
            self.solve_raw, self.name = self.fallback()
            self.fallback = None
            acc = self.timings
            acc["factor"] = acc.get("factor", 0.0) + time.perf_counter() - t0
            acc["fallbacks"] = acc.get("fallbacks", 0.0) + 1
            return self._solve(b)

    def _solve(self, b: np.ndarray) -> np.ndarray:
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
            raise _MissedTolerance(f"{self.name}: relative residual {rel:.2e} after {k} "
                                   f"refinement steps exceeds {self.tol:.0e}")
        return x


class LinearSolver:
    """Checked direct solver: :meth:`factor` ``(A) -> Factor``, or ``solver(A, b) -> x``.

    Parameters
    ----------
    backend:
        One of :data:`SOLVERS`; None: :func:`default_solver` (PARDISO where MKL is
        installed, else SuperLU with NATURAL order).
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

    def __init__(self, backend: str | None = None, *, permutation: np.ndarray | None = None,
                 tol: float = 1e-9, refine: int = 3,
                 timings: dict[str, float] | None = None) -> None:
        self.backend = default_solver() if backend is None else backend
        backend = self.backend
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
        raw = self._raw_solve(a)
        self.timings["factor"] = self.timings.get("factor", 0.0) + time.perf_counter() - t0
        fallback = None
        if self.backend in SELF_ORDERING:
            def fallback() -> tuple[RawSolve, str]:
                # this solver keeps SuperLU from now on: its matrices are PARDISO's hard ones
                self.backend = "superlu"
                self._factor = factorizer("superlu")
                return self._raw_solve(a), "superlu linear solve (after pardiso's)"
        return Factor(a, raw, tol=self.tol, refine=self.refine, timings=self.timings,
                      name=f"{self.backend} linear solve", fallback=fallback)

    def _raw_solve(self, a: sp.csr_matrix) -> RawSolve:
        """The unchecked solve with ``a``'s factors: ordered, or bordered (``n + k``)."""
        n = self.size
        m = a.shape[0]
        if n is None or m == n:
            return self._ordered_solve(a)
        if n < m <= n + MAX_BORDER:
            return self._bordered_solve(a, n)
        raise ValueError(f"matrix of size {m} for a solver ordering {n} unknowns "
                         f"(at most {MAX_BORDER} border rows)")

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
        if self.backend in SELF_ORDERING:
            return self._factor(a)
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


def make_linear_solver(name: str | None = None, *, tol: float = 1e-9, refine: int = 3,
                       timings: dict[str, float] | None = None) -> LinearSolver:
    """A checked direct solver ``solve(A, b)`` of backend ``name`` (no ordering).

    The same as ``LinearSolver(name, tol=tol, refine=refine, timings=timings)``; kept
    for :func:`rollnip.fem.solve_flow` and scripts.
    """
    return LinearSolver(name, tol=tol, refine=refine, timings=timings)
