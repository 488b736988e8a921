"""Factorisation of the strip matrices against their size, for every linear-solver backend.

The FEM models number their unknowns station by station along the strip, so their
Jacobians are block-tridiagonal (blocks of about one station). For the rigid-nip
Jacobian (2D Navier-Stokes at Re = 10, H0/R = 1e-3, extent 0.25, linearised about
the first Newton iterate from rest, built as ``bench_fem.py`` does)
at about 38k, 154k and 600k unknowns (n_y = 4 elements across; ``--thick`` adds
n_y = 8 and 16 at about 37k and 147k) and for the strip-Laplacian yardstick (5-point,
10 nodes across, numbered station by station: 40k, 160k, 640k unknowns), it times for
each backend the factorisation (best of ``--repeat`` and the range), the
refactorisation of a second matrix with the same pattern (the next Newton iterate),
one back-solve, checks every solution (relative residual, and the distance to SuperLU
NATURAL's solution, which must be <= 1e-10), and prints the ratios to SuperLU NATURAL
(the default without MKL) measured in the same process.

Backends:

* ``superlu``: SuperLU, NATURAL column order (``rollnip.numerics.linear`` default);
  ``superlu (refactor)`` is the same call on the next matrix (scipy exposes no
  ``SamePattern`` reuse: its ``options={"Fact": "SamePattern"}`` crashes the process,
  and NATURAL has no ordering to reuse: the column elimination tree is all that is
  redone).
* ``colamd``: SuperLU with COLAMD; ``colamd (reuse)``: the COLAMD permutation of the
  first matrix applied to the next one, factorised with NATURAL order.
* ``banded``: LAPACK ``dgbtrf`` on the band, BLAS threads as they are (two here);
  ``banded-1t``: the same with scipy's OpenBLAS at one thread, which is what
  ``rollnip.numerics.linear``'s ``"banded"`` backend now does.
* ``blocktri``: the station-block LU written here (:class:`StationBlockLU`): the
  matrix cut into the smallest block-tridiagonal partition (found from the pattern's
  reach: every row and column touches only its own and the neighbouring blocks),
  eliminated block by block with partial pivoting over the two blocks a column
  touches (the pivots of LAPACK's band LU, so its stability), each block in two
  stages (the columns that the next block does not touch, then the coupling ones),
  dense LAPACK ``getrf`` / BLAS ``trsm`` / ``gemm`` on each, one BLAS thread. Its
  analysis (partition, index maps, once per pattern) is timed apart.
* ``pardiso (fresh)`` (pypardiso as it comes: analysis and factorisation at every
  call), ``pardiso`` (``rollnip.numerics.linear``'s backend: the analysis once per
  pattern, then numerical factorisations only, on ``rollnip.numerics.threads.count()``
  MKL threads: two here; the default where MKL is installed), ``umfpack``
  (scikit-umfpack), ``mumps`` (python-mumps): if they import.

``--newton`` measures fewer factorisations instead (``NewtonOptions(chord=True)``,
``rollnip.numerics.newton``): the rigid-nip Newton solve (Re = 10 and 100, 38k and
154k unknowns, ``rollnip.fem.solve_rigid_fem``) and the Fig. 5 curve (31 gaps from
H0/R = 5e-3 to -5e-3, Es = 1e-4, default mesh, ``rollnip.ehl.trace_nip`` with its own
continuation options) with full Newton and with chord steps, runs interleaved:
wall time, factorisations (calls of ``LinearSolver.factor``), Newton iterations and
the largest relative difference of q*.

Usage (each size runs in its own subprocess)::

    python benchmarks/bench_strip_solver.py                 # 38k, 154k, 600k + yardsticks
    python benchmarks/bench_strip_solver.py --quick         # 38k and 40k only
    python benchmarks/bench_strip_solver.py --thick         # add n_y = 8, 16
    python benchmarks/bench_strip_solver.py --repeat 5 --json
    python benchmarks/bench_strip_solver.py --newton [--repeat 2]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import scipy.linalg.blas as blas
import scipy.linalg.lapack as lapack
import scipy.sparse as sp
import scipy.sparse.linalg as spla

#: name -> ("fem", n_x, n_y) or ("laplace", stations, across)
CASES = {
    "fem-38k": ("fem", 800, 4), "fem-154k": ("fem", 3200, 4), "fem-600k": ("fem", 12800, 4),
    "lap-40k": ("laplace", 4000, 10), "lap-160k": ("laplace", 16000, 10),
    "lap-640k": ("laplace", 64000, 10),
    "fem-37k-ny8": ("fem", 400, 8), "fem-36k-ny16": ("fem", 200, 16),
    "fem-147k-ny8": ("fem", 1600, 8), "fem-144k-ny16": ("fem", 800, 16),
}
QUICK = ["fem-38k", "lap-40k"]
DEFAULT = ["fem-38k", "fem-154k", "fem-600k", "lap-40k", "lap-160k", "lap-640k"]
THICK = ["fem-37k-ny8", "fem-36k-ny16", "fem-147k-ny8", "fem-144k-ny16"]
#: COLAMD fills these matrices ~5x more than NATURAL: skip it above this size
COLAMD_MAX = 200_000


# ---------------------------------------------------------------------------- BLAS threads
@contextlib.contextmanager
def blas_threads(n: int) -> Iterator[None]:
    """scipy's OpenBLAS at one thread inside the block (``n == 1``), else as it is."""
    from rollnip.numerics.linear import one_blas_thread

    if n == 1:
        with one_blas_thread():
            yield
    else:
        yield


# ---------------------------------------------------------------------------- station-block LU
def _reach(a: sp.csr_matrix) -> np.ndarray:
    """For each index i: the largest row or column index that rows/columns <= i touch."""
    n = a.shape[0]
    c = a.tocsc()
    hr = np.full(n, -1, dtype=np.int64)
    hc = np.full(n, -1, dtype=np.int64)
    nzr = np.diff(a.indptr) > 0
    nzc = np.diff(c.indptr) > 0
    hr[nzr] = np.maximum.reduceat(a.indices, a.indptr[:-1][nzr])
    hc[nzc] = np.maximum.reduceat(c.indices, c.indptr[:-1][nzc])
    return np.maximum.accumulate(np.maximum(np.maximum(hr, hc), np.arange(n)))


def station_blocks(a: Any, max_first: int | None = None) -> np.ndarray:
    """Block boundaries ``s`` (``s[0] = 0``, ``s[-1] = n``) of a block-tridiagonal partition.

    Given the first block, each next boundary is the smallest one that keeps every
    entry within neighbouring blocks: ``s[k+2] = 1 + reach(s[k+1] - 1)``. The first
    block's size is chosen (1 .. bandwidth + 1) to minimise the sum of ``b^3``.
    """
    a = sp.csr_matrix(a)
    r = _reach(a)
    n = r.size
    bw = int(np.max(r - np.arange(n)))
    best: tuple[float, np.ndarray] | None = None
    for first in range(1, min(bw + 1, n, max_first or n) + 1):
        s = [0, first]
        while s[-1] < n:
            s.append(min(max(s[-1] + 1, int(r[s[-1] - 1]) + 1), n))
        b = np.diff(s).astype(float)
        cost = float(np.sum(b**3) + np.sum(b[:-1] ** 2 * b[1:]))
        if best is None or cost < best[0]:
            best = (cost, np.asarray(s, dtype=np.int64))
    assert best is not None
    return best[1]


def _eliminate(a: np.ndarray, m: int) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray],
                                               np.ndarray, np.ndarray]:
    """Partial LU of the tall block ``a`` (Fortran order, overwritten): pivots among all
    its rows in its first ``m`` columns. Returns the row permutation, ``(L11, L21)``,
    ``U12`` and the Schur block of the rows below the pivots (a view into ``a``)."""
    lu, piv, info = lapack.dgetrf(a[:, :m], overwrite_a=1)
    if info > 0:
        raise np.linalg.LinAlgError("singular matrix (station-block LU)")
    rest = a[:, m:]
    if rest.shape[1]:
        rest = lapack.dlaswp(rest, piv, overwrite_a=1)
        rest[:m] = blas.dtrsm(1.0, lu[:m, :m], rest[:m], lower=1, diag=1)
        if a.shape[0] > m:
            rest[m:] = blas.dgemm(-1.0, lu[m:], rest[:m], beta=1.0, c=rest[m:])
    perm = lapack.dlaswp(np.arange(a.shape[0], dtype=float)[:, None], piv)[:, 0]
    return (perm.astype(np.int64), (np.asfortranarray(lu[:m, :m]), np.ascontiguousarray(lu[m:])),
            rest[:m].copy(order="F"), rest[m:])


class StationBlockLU:
    """Block-tridiagonal LU with partial pivoting on dense LAPACK blocks.

    ``analyse(A)`` (once per pattern) finds the partition and the index maps;
    ``factor(A)`` returns ``solve(b)``. Step ``K`` eliminates block ``K``'s columns
    (the ``E`` columns that block ``K+1``'s rows do not touch first, among the rows
    carried from the last step, then the coupling ``C`` columns among the rest and
    block ``K+1``'s touching rows ``R``): the pivot rows partial pivoting would pick
    on the whole matrix, in dense ``getrf`` / ``trsm`` / ``gemm`` calls.
    """

    def __init__(self) -> None:
        self._key: Any = None

    # ---------------------------------------------------------------- analysis
    def analyse(self, a: Any) -> None:
        a = sp.csr_matrix(a)
        a.sort_indices()
        n = a.shape[0]
        s = station_blocks(a)
        nb = s.size - 1
        b = np.diff(s)
        blk = np.repeat(np.arange(nb), b)
        row = np.repeat(np.arange(n), np.diff(a.indptr))
        col = a.indices.astype(np.int64)
        bi, bj = blk[row], blk[col]
        if np.any(np.abs(bi - bj) > 1):
            raise ValueError("not block-tridiagonal")
        # entries of block row K+1 in block column K: rows R_K, columns C_K
        low = np.flatnonzero(bi == bj + 1)
        lk = bj[low]
        o = np.argsort(lk, kind="stable")
        low, lk = low[o], lk[o]
        lb = np.searchsorted(lk, np.arange(nb + 1))
        # entries of block row K+1 in block column K+2 (for G_K)
        up = np.flatnonzero(bj == bi + 1)
        uk = bi[up] - 1
        o = np.argsort(uk, kind="stable")
        up, uk = up[o], uk[o]
        ub = np.searchsorted(uk, np.arange(-1, nb + 1))
        q = np.empty(n, dtype=np.int64)
        E, C, R, N, G = [], [], [], [], []
        for k in range(nb):
            sel = low[lb[k]:lb[k + 1]]
            rr = np.unique(row[sel])
            is_c = np.zeros(b[k], dtype=bool)
            is_c[col[sel] - s[k]] = True
            cols = np.arange(s[k], s[k + 1])
            E.append(cols[~is_c])
            C.append(cols[is_c])
            q[s[k]:s[k + 1]] = np.concatenate([E[k], C[k]])
            R.append(rr)
            if k + 1 < nb:
                is_r = np.zeros(b[k + 1], dtype=bool)
                is_r[rr - s[k + 1]] = True
                N.append(np.arange(s[k + 1], s[k + 2])[~is_r])
            else:
                N.append(np.empty(0, dtype=np.int64))
        qinv = np.empty(n, dtype=np.int64)
        qinv[q] = np.arange(n)
        lpos = qinv - s[blk]  # position of a column in its block's E-then-C order
        for k in range(nb):
            if k + 2 < nb:
                sel = up[ub[k + 1]:ub[k + 2]]  # rows of block k+1, columns of block k+2
                in_r = np.isin(row[sel], R[k])
                G.append(np.unique(lpos[col[sel][in_r]]))
            else:
                G.append(np.empty(0, dtype=np.int64))
        # one flat value buffer: the first carry, then per block the R rows
        # (|R| x (|C| + b_{k+1} + |G|)) and the other rows of block k+1 (N, b_{k+1} + b_{k+2})
        dest = np.full(row.size, -1, dtype=np.int64)
        b1 = b[1] if nb > 1 else 0
        sh0 = (int(b[0]), int(b[0] + b1))
        m0 = np.flatnonzero(bi == 0)
        cl = np.where(bj[m0] == 0, lpos[col[m0]], b[0] + lpos[col[m0]])
        dest[m0] = (row[m0] - s[0]) + cl * sh0[0]
        off = sh0[0] * sh0[1]
        layout = []
        by_row_block = np.argsort(bi, kind="stable")
        rb = np.searchsorted(bi[by_row_block], np.arange(nb + 1))
        for k in range(nb):
            c, g = C[k].size, G[k].size
            bk1 = int(b[k + 1]) if k + 1 < nb else 0
            bk2 = int(b[k + 2]) if k + 2 < nb else 0
            sh_r = (R[k].size, c + bk1 + g)
            sh_n = (N[k].size, bk1 + bk2)
            off_r = off
            off += sh_r[0] * sh_r[1]
            off_n = off
            off += sh_n[0] * sh_n[1]
            layout.append((off_r, sh_r, off_n, sh_n))
            if k + 1 >= nb:
                continue
            idx = by_row_block[rb[k + 1]:rb[k + 2]]
            lr = row[idx] - s[k + 1]
            rpos = np.full(bk1, -1)
            rpos[R[k] - s[k + 1]] = np.arange(R[k].size)
            npos = np.full(bk1, -1)
            npos[N[k] - s[k + 1]] = np.arange(N[k].size)
            gpos = np.full(max(bk2, 1), -1)
            gpos[G[k]] = np.arange(g)
            lp = lpos[col[idx]]
            bjj = bj[idx]
            e = E[k].size
            in_r = rpos[lr] >= 0
            col_g = c + bk1 + gpos[np.minimum(lp, max(bk2 - 1, 0))]
            col_r = np.where(bjj == k, lp - e, np.where(bjj == k + 1, c + lp, col_g))
            dest[idx[in_r]] = off_r + rpos[lr[in_r]] + col_r[in_r] * sh_r[0]
            col_n = np.where(bjj == k + 1, lp, bk1 + lp)
            nr = ~in_r
            dest[idx[nr]] = off_n + npos[lr[nr]] + col_n[nr] * sh_n[0]
        if np.any(dest < 0):
            raise ValueError("an entry outside the block structure")
        self.s, self.b, self.nb, self.q = s, b, nb, q
        self.E, self.C, self.R, self.N, self.G = E, C, R, N, G
        self.layout, self.size, self.dest = layout, off, dest
        self._key = (a.shape, a.nnz, a.indptr.copy(), a.indices.copy())

    def _same_pattern(self, a: sp.csr_matrix) -> bool:
        key = self._key
        return (key is not None and a.shape == key[0] and a.nnz == key[1]
                and np.array_equal(a.indptr, key[2]) and np.array_equal(a.indices, key[3]))

    # ---------------------------------------------------------------- numeric
    def factor(self, a: Any) -> Callable[[np.ndarray], np.ndarray]:
        a = sp.csr_matrix(a)
        a.sort_indices()
        if not self._same_pattern(a):
            self.analyse(a)
        buf = np.zeros(self.size)
        buf[self.dest] = a.data
        b, nb = self.b, self.nb
        sh0 = (int(b[0]), int(b[0] + (b[1] if nb > 1 else 0)))
        carry = buf[:sh0[0] * sh0[1]].reshape(sh0, order="F")
        steps = []
        for k in range(nb):
            bk = int(b[k])
            e = self.E[k].size
            c = bk - e
            bk1 = int(b[k + 1]) if k + 1 < nb else 0
            bk2 = int(b[k + 2]) if k + 2 < nb else 0
            off_r, sh_r, off_n, sh_n = self.layout[k]
            g = self.G[k].size
            if e:  # stage 1: the E columns, pivots among the carried rows
                p1, l1, u1, low1 = _eliminate(carry, e)
            else:
                u1 = p1 = None
                l1 = None
                low1 = carry
            nr = sh_r[0]
            v = np.zeros((c + nr, c + bk1 + g), order="F")
            v[:c, :c + bk1] = low1
            if nr:
                v[c:] = buf[off_r:off_r + sh_r[0] * sh_r[1]].reshape(sh_r, order="F")
            if c:  # stage 2: the C columns, pivots among the rest and block k+1's rows R
                p2, l2, u2, low2 = _eliminate(v, c)
            else:
                p2 = l2 = u2 = None
                low2 = v
            steps.append((p1, l1, u1, p2, l2, u2))
            if k + 1 < nb:
                nxt = np.zeros((bk1, bk1 + bk2), order="F")
                nxt[:nr, :bk1] = low2[:, :bk1]
                if g:
                    nxt[:nr, bk1 + self.G[k]] = low2[:, bk1:]
                if sh_n[0]:
                    nxt[nr:] = buf[off_n:off_n + sh_n[0] * sh_n[1]].reshape(sh_n, order="F")
                carry = nxt
        return lambda rhs: self._solve(steps, rhs)

    def _solve(self, steps: list, rhs: np.ndarray) -> np.ndarray:
        s, nb = self.s, self.nb
        trsv = blas.dtrsv
        y = np.asarray(rhs, dtype=float)
        cv = y[s[0]:s[1]]
        zs = []
        for k in range(nb):
            p1, l1, _, p2, l2, _ = steps[k]
            if l1 is not None:
                cv = cv[p1]
                e = l1[0].shape[0]
                z1 = trsv(l1[0], cv[:e], lower=1, diag=1)
                c2 = cv[e:] - l1[1] @ z1
            else:
                z1, c2 = None, cv
            v = np.concatenate([c2, y[self.R[k]]])
            if l2 is not None:
                v = v[p2]
                c = l2[0].shape[0]
                z2 = trsv(l2[0], v[:c], lower=1, diag=1)
                rem = v[c:] - l2[1] @ z2
            else:
                z2, rem = None, v
            zs.append((z1, z2))
            cv = np.concatenate([rem, y[self.N[k]]]) if k + 1 < nb else rem
        xq = np.empty_like(y)
        empty = xq[:0]
        for k in range(nb - 1, -1, -1):
            _, l1, u1, _, l2, u2 = steps[k]
            z1, z2 = zs[k]
            xf = xq[s[k + 1]:s[k + 2]] if k + 1 < nb else empty
            xg = xq[s[k + 2] + self.G[k]] if k + 2 < nb else empty
            if l2 is not None:
                rhs2 = z2 - u2 @ np.concatenate([xf, xg]) if u2.shape[1] else z2
                xc = trsv(l2[0], rhs2, lower=0)
            else:
                xc = empty
            if l1 is not None:
                rhs1 = z1 - u1 @ np.concatenate([xc, xf]) if u1.shape[1] else z1
                xe = trsv(l1[0], rhs1, lower=0)
            else:
                xe = empty
            e = 0 if l1 is None else l1[0].shape[0]
            xq[s[k]:s[k] + e] = xe
            xq[s[k] + e:s[k + 1]] = xc
        x = np.empty_like(y)
        x[self.q] = xq
        return x


# ---------------------------------------------------------------------------- matrices
def strip_laplacian(stations: int, across: int) -> sp.csr_matrix:
    """5-point Laplacian (Dirichlet) on a ``stations x across`` grid, numbered station by
    station (the yardstick: machine speed, not FEM structure)."""
    ix = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(stations, stations))
    iy = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(across, across))
    return sp.csr_matrix(sp.kron(ix, sp.identity(across)) + sp.kron(sp.identity(stations), iy))


def fem_jacobians(n_x: int, n_y: int) -> tuple[sp.csr_matrix, sp.csr_matrix, np.ndarray]:
    """Rigid-nip Jacobians at Re = 10 about the first and the second Newton iterates (same
    pattern) and the residual at the first."""
    import rollnip.fem as fem
    from rollnip.numerics.linear import factorizer

    h0 = 1e-3
    mesh = fem.nip_mesh(h0, 0.25, n_x, n_y)
    va, vb = fem.rigid_roll_velocities(mesh, h0)
    prob = fem.NavierStokesProblem(mesh, va, vb, fem.FlowOptions(re=10.0))
    u = prob.initial_state()
    r, jac = prob.residual_and_jacobian(u)
    u = u + factorizer("superlu")(jac)(-r)
    r, jac = prob.residual_and_jacobian(u)
    u2 = u + factorizer("superlu")(jac)(-r)
    _, jac2 = prob.residual_and_jacobian(u2)
    return sp.csr_matrix(jac), sp.csr_matrix(jac2), np.asarray(r, dtype=float)


# ---------------------------------------------------------------------------- backends
def _superlu(order: str) -> Callable[[sp.csc_matrix], Callable]:
    def f(a: sp.csc_matrix) -> Callable:
        return spla.splu(a, permc_spec=order, options={"SymmetricMode": False}).solve
    return f


def _banded(threads: int | None) -> Callable[[sp.csc_matrix], Callable]:
    """LAPACK band LU (as ``rollnip.numerics.linear``'s ``"banded"``), with scipy's
    OpenBLAS at one thread (``threads=1``, what that backend does) or as it is."""

    def f(a: sp.csc_matrix) -> Callable:
        coo = sp.coo_matrix(a)
        kl = int(max(0, np.max(coo.row - coo.col)))
        ku = int(max(0, np.max(coo.col - coo.row)))
        ab = np.zeros((2 * kl + ku + 1, a.shape[0]))
        ab[kl + ku + coo.row - coo.col, coo.col] = coo.data
        with blas_threads(threads or 0):
            lub, piv, info = lapack.dgbtrf(ab, kl, ku, overwrite_ab=True)
        if info != 0:
            raise RuntimeError(f"dgbtrf info = {info}")

        def solve(b: np.ndarray) -> np.ndarray:
            with blas_threads(threads or 0):
                return lapack.dgbtrs(lub, kl, ku, b, piv)[0]
        return solve
    return f


def _pardiso_fresh(pypardiso: Any) -> Callable[[sp.csc_matrix], Callable]:
    """pypardiso as it comes: analysis and factorisation (phase 12) at every call."""

    def factor(a: sp.csc_matrix) -> Callable:
        m = sp.csr_matrix(a)
        ps = pypardiso.PyPardisoSolver()
        ps.factorize(m)
        return lambda b: np.ravel(ps.solve(m, np.asarray(b, dtype=float)))
    return factor


def _optional() -> dict[str, Any]:
    """Optional sparse backends that import here (name -> factor), else the reason."""
    out: dict[str, Any] = {}
    try:
        import pypardiso

        from rollnip.numerics.linear import factorizer
        out["pardiso (fresh)"] = _pardiso_fresh(pypardiso)
        out["pardiso"] = factorizer("pardiso")  # analysis once per pattern
    except ImportError as exc:
        out["pardiso"] = f"not installed ({exc.name})"
    try:
        from scikits import umfpack  # noqa: F401

        def umf(a: sp.csc_matrix) -> Callable:
            return spla.factorized(a)  # uses UMFPACK when scikits.umfpack imports
        out["umfpack"] = umf
    except ImportError:
        out["umfpack"] = "not installable (no wheel for this platform; sdist needs SuiteSparse)"
    try:
        import mumps

        def mum(a: sp.csc_matrix) -> Callable:
            ctx = mumps.Context()
            ctx.set_matrix(a)
            ctx.factor()
            return lambda b: ctx.solve(b)
        out["mumps"] = mum
    except Exception as exc:  # python-mumps 0.0.2 wheel is built against NumPy 1.x
        out["mumps"] = (f"does not import ({type(exc).__name__}; the python-mumps 0.0.2 wheel "
                        "installs but is built against NumPy 1.x)")
    return out


def _timed(f: Callable[[], Any]) -> tuple[float, Any]:
    t0 = time.perf_counter()
    out = f()
    return time.perf_counter() - t0, out


def run_one(case: str, repeat: int) -> dict[str, Any]:
    kind, p1, p2 = CASES[case]
    t0 = time.perf_counter()
    if kind == "fem":
        a1, a2, r = fem_jacobians(p1, p2)
        rhs = -r
    else:
        a1 = strip_laplacian(p1, p2)
        a2 = a1.copy()
        a2.data = a2.data * (1.0 + 0.01 * np.cos(np.arange(a2.nnz)))  # same pattern
        rhs = np.cos(np.arange(a1.shape[0]) * 0.37)
    t_build = time.perf_counter() - t0
    n = a1.shape[0]
    c1, c2 = a1.tocsc(), a2.tocsc()
    coo = a1.tocoo()
    out: dict[str, Any] = {"case": case, "unknowns": n, "nnz": int(a1.nnz),
                           "bandwidth": int(max(np.max(coo.row - coo.col),
                                                np.max(coo.col - coo.row))),
                           "build_s": t_build, "backends": {}, "repeat": repeat}
    rnorm = float(np.linalg.norm(rhs))

    # backends: name -> (factor, (first matrix, next matrix), rounds, extra info)
    backends: dict[str, tuple[Callable, tuple[Any, Any], int, dict[str, Any]]] = {}
    backends["superlu"] = (_superlu("NATURAL"), (c1, c2), repeat, {})
    if n <= COLAMD_MAX:
        backends["colamd"] = (_superlu("COLAMD"), (c1, c2), max(1, repeat // 2), {})
        perm = spla.splu(c1, permc_spec="COLAMD", options={"SymmetricMode": False}).perm_c
        inv = np.argsort(perm)

        def reuse(a: sp.csc_matrix) -> Callable:
            lu = spla.splu(a[:, inv], permc_spec="NATURAL", options={"SymmetricMode": False})

            def solve(b: np.ndarray) -> np.ndarray:
                y = lu.solve(b)
                x = np.empty_like(y)
                x[inv] = y
                return x
            return solve
        backends["colamd (reuse)"] = (reuse, (c1, c2), max(1, repeat // 2), {})
    else:
        out["backends"]["colamd"] = {"error": f"skipped above {COLAMD_MAX} unknowns"}
    backends["banded"] = (_banded(None), (c1, c2), repeat, {})
    backends["banded-1t"] = (_banded(1), (c1, c2), repeat, {})
    blu = StationBlockLU()
    t_an, _ = _timed(lambda: blu.analyse(a1))
    bs = np.diff(blu.s)

    def block_factor(a: sp.csr_matrix) -> Callable:
        with blas_threads(1):
            solve = blu.factor(a)

        def one_thread(b: np.ndarray) -> np.ndarray:
            with blas_threads(1):
                return solve(b)
        return one_thread
    backends["blocktri"] = (block_factor, (a1, a2), repeat,
                            {"analysis_s": t_an, "blocks": int(blu.nb),
                             "block_size": int(np.median(bs)),
                             "E": int(np.median([e.size for e in blu.E])),
                             "R": int(np.median([v.size for v in blu.R])),
                             "G": int(np.median([v.size for v in blu.G]))})
    for name, fac in _optional().items():
        if isinstance(fac, str):
            out["backends"][name] = {"error": fac}
        else:
            # every round for PARDISO: its first call includes the analysis (range max)
            backends[name] = (fac, (c1, c2), repeat if name == "pardiso" else max(1, repeat // 2),
                              {})

    # rounds interleaved over the backends (the machine is shared: the same noise for all)
    times: dict[str, dict[str, list[float]]] = {k: {"f": [], "r": [], "s": []} for k in backends}
    checks: dict[str, tuple[float, np.ndarray]] = {}
    failed: dict[str, str] = {}
    for rnd in range(repeat):
        for name, (fac, mats, rounds, _) in backends.items():
            if rnd >= rounds or name in failed:
                continue
            try:
                tf, solve = _timed(lambda fac=fac, mats=mats: fac(mats[0]))
                ts, x = _timed(lambda solve=solve: solve(rhs))
                del solve
                tr, solve2 = _timed(lambda fac=fac, mats=mats: fac(mats[1]))
                x2 = solve2(rhs)
                del solve2
            except Exception as exc:  # a failing backend is reported, not fatal
                failed[name] = f"{type(exc).__name__}: {exc}"[:90]
                continue
            times[name]["f"].append(tf)
            times[name]["r"].append(tr)
            times[name]["s"].append(ts)
            if rnd == 0:
                rel = float(np.linalg.norm(a1 @ x - rhs) / rnorm)
                rel2 = float(np.linalg.norm(a2 @ x2 - rhs) / rnorm)
                checks[name] = (max(rel, rel2), x)
    x_ref = checks["superlu"][1]
    for name, (_, _, _, extra) in backends.items():
        if name in failed:
            out["backends"][name] = {"error": failed[name]}
            continue
        t = times[name]
        err = float(np.linalg.norm(checks[name][1] - x_ref) / np.linalg.norm(x_ref))
        out["backends"][name] = {"factor_s": min(t["f"]), "factor_max_s": max(t["f"]),
                                 "refactor_s": min(t["r"]), "refactor_max_s": max(t["r"]),
                                 "solve_s": min(t["s"]), "rel_residual": checks[name][0],
                                 "vs_superlu": err, "rounds": len(t["f"]), **extra}
    out["uptime"] = os.getloadavg()
    return out


def _table(rows: list[dict[str, Any]]) -> None:
    names: list[str] = []
    for d in rows:
        names += [k for k in d["backends"] if k not in names]
    print("Factorisation, seconds: best of the rounds [range] (rounds interleaved over the "
          "backends), ratio to SuperLU NATURAL of the same run; refactor = the next Newton "
          "matrix, same pattern; residual = max relative residual; vs SuperLU = relative "
          "distance to its solution")
    for d in rows:
        ref = d["backends"]["superlu"]["factor_s"]
        print(f"\n{d['case']}: {d['unknowns']} unknowns, nnz {d['nnz']}, bandwidth "
              f"{d['bandwidth']}, load {d['uptime'][0]:.1f}")
        print(f"  {'backend':<16} {'factor':>8} {'range':>17} {'ratio':>6} {'refactor':>9}"
              f" {'ratio':>6} {'solve':>8} {'residual':>9} {'vs SuperLU':>10}")
        for name in names:
            v = d["backends"].get(name)
            if v is None:
                continue
            if "error" in v:
                print(f"  {name:<16} {v['error']}")
                continue
            lo, hi = v["factor_s"], v["factor_max_s"]
            print(f"  {name:<16} {lo:8.4f} [{lo:7.4f}-{hi:7.4f}]"
                  f" {v['factor_s'] / ref:6.2f} {v['refactor_s']:9.4f}"
                  f" {v['refactor_s'] / ref:6.2f} {v['solve_s']:8.4f} {v['rel_residual']:9.1e}"
                  f" {v['vs_superlu']:10.1e}")
            if name == "blocktri":
                print(f"  {'':<16} analysis {v['analysis_s']:.2f} s once per pattern; "
                      f"{v['blocks']} blocks of {v['block_size']} (E {v['E']}, R {v['R']},"
                      f" G {v['G']})")
    # growth with the strip's length (x4 unknowns per size) and thickness
    series = [("fem n_y = 4", ["fem-38k", "fem-154k", "fem-600k"]),
              ("laplacian", ["lap-40k", "lap-160k", "lap-640k"]),
              ("fem ~37k, n_y 4/8/16", ["fem-38k", "fem-37k-ny8", "fem-36k-ny16"]),
              ("fem ~150k, n_y 4/8/16", ["fem-154k", "fem-147k-ny8", "fem-144k-ny16"])]
    by = {d["case"]: d for d in rows}
    print("\nGrowth: factor time of each size over the previous one in the series")
    for title, cases in series:
        have = [by[c] for c in cases if c in by]
        if len(have) < 2:
            continue
        cells = []
        for name in names:
            ts = [h["backends"].get(name, {}).get("factor_s") for h in have]
            if all(t is not None for t in ts):
                cells.append(f"{name} " + "/".join(f"{ts[i + 1] / ts[i]:.2f}"
                                                   for i in range(len(ts) - 1)))
        print(f"  {title} ({' -> '.join(str(h['unknowns']) for h in have)}): "
              + "; ".join(cells))


# ---------------------------------------------------------------------------- chord steps
def _count_factors() -> dict[str, int]:
    from rollnip.numerics.linear import LinearSolver

    count = {"n": 0}
    original = LinearSolver.factor

    def counted(self: Any, a: Any) -> Any:
        count["n"] += 1
        return original(self, a)
    LinearSolver.factor = counted  # type: ignore[method-assign]
    return count


def newton_bench(repeat: int) -> None:
    """Full Newton against chord steps: rigid-nip solves and the Fig. 5 continuation."""
    from dataclasses import replace

    from rollnip.ehl import trace_nip
    from rollnip.ehl._solve import DEFAULT_NEWTON
    from rollnip.fem import solve_rigid_fem
    from rollnip.numerics import ContinuationOptions, NewtonOptions

    count = _count_factors()
    variants = [("full Newton", False, 0.25), ("chord 0.25", True, 0.25),
                ("chord 0.1", True, 0.1)]
    print("Rigid nip (H0/R = 1e-3, extent 0.25), one Newton solve from rest: wall s "
          "(best [range]), factorisations, iterations, q*")
    for mesh in ((800, 4), (3200, 4)):
        for re_ in (10.0, 100.0):
            solve_rigid_fem(1e-3, 0.25, re=re_, mesh=mesh)  # compile, warm
            runs: dict[str, list[tuple[float, int, int, float]]] = {}
            for _ in range(repeat):
                for name, chord, rate in variants:
                    opts = NewtonOptions(chord=chord, chord_rate=rate)
                    count["n"] = 0
                    t0 = time.perf_counter()
                    r = solve_rigid_fem(1e-3, 0.25, re=re_, mesh=mesh, options=opts)
                    runs.setdefault(name, []).append((time.perf_counter() - t0, count["n"],
                                                      r.newton.iterations, r.q_star))
            q_ref = runs["full Newton"][0][3]
            for name, v in runs.items():
                ts = [a for a, *_ in v]
                print(f"  {mesh[0]}x{mesh[1]} Re {re_:>5g} {name:<12} {min(ts):6.3f} "
                      f"[{min(ts):.3f}-{max(ts):.3f}] factor {v[0][1]} its {v[0][2]} "
                      f"dq*/q* {abs(v[0][3] - q_ref) / abs(q_ref):.1e}")
    gaps = np.linspace(5e-3, -5e-3, 31)
    trace_nip([4e-3, 3e-3], 1e-4, mesh="default")  # compile, warm
    print("\nFig. 5 curve (31 gaps, Es = 1e-4, default mesh, trace_nip's continuation "
          "options)")
    runs2: dict[str, list[tuple[float, int, int, int, np.ndarray]]] = {}
    for _ in range(repeat):
        for name, chord, rate in variants:
            opts = ContinuationOptions(
                initial_step=0.1, max_step=0.5, min_step=1e-4, easy_iterations=5,
                rescale_state=True,
                newton=replace(DEFAULT_NEWTON, chord=chord, chord_rate=rate))
            count["n"] = 0
            t0 = time.perf_counter()
            tr = trace_nip(gaps, 1e-4, ratio=0.0, mesh="default", options=opts)
            dt = time.perf_counter() - t0
            runs2.setdefault(name, []).append(
                (dt, count["n"], tr.steps, sum(x.newton.iterations for x in tr.results),
                 np.array([x.q_star for x in tr.results])))
    q_ref2 = runs2["full Newton"][0][4]
    for name, v in runs2.items():
        ts = [a for a, *_ in v]
        dq = float(np.max(np.abs(v[0][4] - q_ref2) / np.abs(q_ref2)))
        print(f"  {name:<12} {min(ts):6.2f} s [{min(ts):.2f}-{max(ts):.2f}] factorisations "
              f"{v[0][1]} steps {v[0][2]} iterations at the gaps {v[0][3]} max dq*/q* {dq:.1e}")
    print(f"load average {os.getloadavg()[0]:.1f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="38k FEM and 40k Laplacian only")
    ap.add_argument("--thick", action="store_true", help="add n_y = 8 and 16 strips")
    ap.add_argument("--cases", nargs="*", choices=sorted(CASES), help="these cases only")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", action="store_true", help="print the raw numbers as JSON")
    ap.add_argument("--newton", action="store_true",
                    help="full Newton against chord steps (rigid solves, Fig. 5 curve)")
    ap.add_argument("--one", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.newton:
        newton_bench(args.repeat)
        return
    if args.one:
        print(json.dumps(run_one(args.one, args.repeat)))
        return
    cases = args.cases or (QUICK if args.quick else DEFAULT + (THICK if args.thick else []))
    rows = []
    for case in cases:
        proc = subprocess.run([sys.executable, __file__, "--one", case, "--repeat",
                               str(args.repeat)], capture_output=True, text=True)
        if proc.returncode != 0:
            print(f"{case}: failed ({proc.returncode}): {proc.stderr.strip()[-300:]}")
            continue
        rows.append(json.loads(proc.stdout.strip().splitlines()[-1]))
        if not args.json:
            print(f"{case} done", file=sys.stderr, flush=True)
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    _table(rows)


if __name__ == "__main__":
    main()
