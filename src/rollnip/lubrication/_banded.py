"""Newton's linear solves for the local covers (rigid, spring, sls, thin-layer).

The unknowns are ``y = [p_1 .. p_{N-1}, q, z_0 .. z_N]``, the rows the N flux rows
(one per cell) and the cover's own rows (one per node). Ordered node by node, the
Jacobian is banded but for the q column: q enters every flux row. The same linear
system with one flux q_i per cell and the N - 1 rows q_i - q_{i+1} = 0 added is banded
throughout (3N unknowns for sls, kl = 4, ku = 2), and LAPACK's banded LU with partial
pivoting (``gbsv``) solves it in 0.09-0.19 ms against 0.3-0.46 ms for SuperLU (COLAMD) on
the 801 unknowns (sls, 400 cells); the solutions agree with SuperLU's to 5e-15 relative
along the benchmark's 33-point trace (measured; ``tests/test_lubrication.py`` checks every
local cover to 1e-12). Any other matrix (the bordered systems of the continuation and of
a prescribed load) goes to SuperLU.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.linalg import lapack

from ..numerics.newton import default_linear_solver


class _Band:
    """Where the entries of one sparsity pattern go in the band of the expanded system."""

    def __init__(self, jac: sp.csc_matrix, n: int, nz: int) -> None:
        size = jac.shape[0]
        m = size + n - 1                      # + q_1 .. q_{N-1}
        # node-by-node order: z_j -> 3j, p_j -> 3j + 1, q_i (cell i) -> 3i + 2; rows:
        # cover row j -> 3j, flux row i -> 3i + 1, q_i - q_{i+1} = 0 -> 3i + 2
        ukey = np.concatenate([3 * np.arange(1, n) + 1, [2], 3 * np.arange(nz),
                               3 * np.arange(1, n) + 2])
        rkey = np.concatenate([3 * np.arange(n) + 1, 3 * np.arange(nz),
                               3 * np.arange(n - 1) + 2])
        col_at = np.argsort(np.argsort(ukey, kind="stable"), kind="stable")
        row_at = np.argsort(np.argsort(rkey, kind="stable"), kind="stable")
        rows = jac.indices
        cols = np.repeat(np.arange(size), np.diff(jac.indptr))
        q = n - 1
        self.valid = bool(np.all(rows[cols == q] < n))  # q only in the flux rows
        q_cell = np.concatenate([[q], size + np.arange(n - 1)])  # q_i's column, i = 0..N-1
        cols = np.where(cols == q, q_cell[np.minimum(rows, n - 1)], cols)
        r, c = row_at[rows], col_at[cols]
        ci = np.arange(n - 1)
        rc = row_at[size + ci]
        c_left, c_right = col_at[q_cell[ci]], col_at[q_cell[ci + 1]]
        all_r, all_c = np.concatenate([r, rc, rc]), np.concatenate([c, c_left, c_right])
        self.kl, self.ku = int((all_r - all_c).max()), int((all_c - all_r).max())
        shape = (2 * self.kl + self.ku + 1, m)  # gbsv's storage, kl extra rows for pivoting
        self.template = np.zeros(shape, order="F")
        flat = self.template.ravel(order="F")
        flat[self._flat(rc, c_left, shape)] = 1.0
        flat[self._flat(rc, c_right, shape)] = -1.0
        self.entries = self._flat(r, c, shape)
        self.size, self.m = size, m
        self.row_at, self.col_at = row_at[:size], col_at[:size]
        self.q, self.q_at = q, col_at[q_cell]

    def _flat(self, r: np.ndarray, c: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
        return np.ravel_multi_index((self.kl + self.ku + r - c, c), shape, order="F")

    def solve(self, data: np.ndarray, rhs: np.ndarray) -> np.ndarray | None:
        ab = self.template.copy(order="F")
        ab.ravel(order="F")[self.entries] = data
        b = np.zeros(self.m)
        b[self.row_at] = rhs
        _, _, x, info = lapack.dgbsv(self.kl, self.ku, ab, b, overwrite_ab=True,
                                     overwrite_b=True)
        if info != 0:
            return None
        out = x[self.col_at]
        out[self.q] = x[self.q_at].mean()  # the q_i, equal to round-off
        return out


class BandedSolver:
    """``solver(jac, rhs)`` for Newton and the continuation on one local-cover problem
    (``n`` cells, ``nz`` internal unknowns): the banded solve above for its Jacobian
    (recognised by its sparsity pattern; one :class:`_Band` per pattern), SuperLU
    (:func:`rollnip.numerics.default_linear_solver`) for any other matrix or where the
    banded LU finds an exactly singular pivot."""

    def __init__(self, n: int, nz: int) -> None:
        self.n, self.nz = n, nz
        self._bands: dict[tuple[bytes, bytes], _Band] = {}

    def band(self, jac: Any) -> _Band | None:
        if not (sp.issparse(jac) and jac.format == "csc"
                and jac.shape == (self.n + self.nz, self.n + self.nz)):
            return None
        key = (jac.indptr.tobytes(), jac.indices.tobytes())
        hit = self._bands.get(key)
        if hit is None:
            if len(self._bands) > 8:
                self._bands.clear()
            hit = self._bands[key] = _Band(jac, self.n, self.nz)
        return hit if hit.valid else None

    def __call__(self, jac: Any, rhs: np.ndarray) -> np.ndarray:
        band = self.band(jac)
        x = band.solve(jac.data, rhs) if band is not None else None
        return x if x is not None else default_linear_solver(jac, rhs)
