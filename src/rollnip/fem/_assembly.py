"""Generic vectorized finite-element assembly with JAX element kernels.

Data flow of one Newton step (any model: liquid, cover, coupled)::

    u (global)  --gather u[dofs] in jit-->  u_e (ne, nd)
    element_residual(u_e, data_e, params) --vmap--> r_e (ne, nr)
    jacfwd(element_residual)               --vmap--> K_e (ne, nr, nd)
    r = bincount(row_dofs, r_e)             K = CSR(data = bincount(positions, K_e))

* :class:`ElementKernel` wraps a user element residual
  ``fn(u_e, data_e, params) -> r_e`` (plain ``jax.numpy`` on one element;
  ``data_e`` a dict of named per-element arrays such as nodal coordinates,
  ``params`` a pytree shared by all elements; a model usually derives ``fn`` and
  its Jacobian from a pointwise weak form, :mod:`._forms`). It jit-compiles the
  vmapped residual, the exact element Jacobian by ``jacfwd`` (or the model's own)
  and derivatives with respect to any named data entry (shape derivatives). Mesh
  and index arrays are jit *arguments*, never
  closed-over constants (baked-in constants make XLA compile for tens of
  seconds); batches are padded to bucket sizes (:func:`padded_size`, at most
  25% extra) so one compile serves meshes of nearby sizes, and compiled
  kernels are reused across processes from the persistent cache.
* :class:`ScatterMap` is built once per sparsity pattern: COO entries of all
  element matrices -> CSR positions via ``np.unique``; each assembly is then
  one ``np.bincount`` into the CSR data array. Entries whose row or column dof
  is negative are dropped (Dirichlet rows, dofs owned elsewhere); extra COO
  entries (e.g. identity rows of Dirichlet dofs) are part of the pattern.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import scipy.sparse as sp

from ..numerics import threads
from . import _jax  # noqa: F401
from ._compiled import cached_jit

Array = Any


@dataclass(frozen=True)
class ScatterMap:
    """Precomputed map from element-matrix entries to CSR data positions."""

    shape: tuple[int, int]
    indptr: np.ndarray
    indices: np.ndarray
    positions: np.ndarray  # (ne*nr*nc + n_extra,), nnz for dropped entries
    n_element_entries: int

    @property
    def nnz(self) -> int:
        return int(self.indices.size)

    def assemble(self, element_matrices: Array | Sequence[Array],
                 extra_values: Array | None = None) -> sp.csr_matrix:
        """CSR matrix from element matrices ``(ne, nr, nc)`` (+ the extra COO values).

        ``element_matrices`` may be a sequence of blocks (e.g. volume and edge
        elements, in the order of the rows given to :func:`build_scatter`); they
        are scattered block by block, without concatenating them first.
        """
        blocks = ([element_matrices] if not isinstance(element_matrices, list | tuple)
                  else list(element_matrices))
        parts = [np.asarray(b, dtype=float).reshape(-1) for b in blocks]
        if extra_values is not None:
            parts.append(np.asarray(extra_values, dtype=float).reshape(-1))
        if sum(p.size for p in parts[: len(blocks)]) != self.n_element_entries:
            raise ValueError(f"expected {self.n_element_entries} element entries")
        if sum(p.size for p in parts) != self.positions.size:
            raise ValueError("extra values do not match the extra entries of the scatter map")
        sizes = [p.size for p in parts]
        k = int(np.argmax(sizes))
        if sum(sizes) - sizes[k] > 0.05 * sizes[k]:
            # several large blocks (a coupled matrix): one bincount over all of them
            data = np.bincount(self.positions, weights=np.concatenate(parts),
                               minlength=self.nnz + 1)
        else:
            # the largest block by bincount, the few small ones added in place
            offsets = np.concatenate([[0], np.cumsum(sizes)])
            data = np.bincount(self.positions[offsets[k]:offsets[k + 1]], weights=parts[k],
                               minlength=self.nnz + 1)
            for i, p in enumerate(parts):
                if i != k and p.size:
                    np.add.at(data, self.positions[offsets[i]:offsets[i + 1]], p)
        return sp.csr_matrix((data[: self.nnz], self.indices, self.indptr), shape=self.shape)


def build_scatter(row_dofs: np.ndarray, col_dofs: np.ndarray, shape: tuple[int, int],
                  extra_rows: np.ndarray | None = None,
                  extra_cols: np.ndarray | None = None) -> ScatterMap:
    """Scatter map for element matrices with rows ``row_dofs (ne, nr)``, cols ``col_dofs (ne, nc)``.

    Negative dofs are dropped. ``extra_rows/extra_cols`` add COO entries after
    the element entries (their values are passed to :meth:`ScatterMap.assemble`).
    Two 1D linear elements on nodes 0-1-2, the first node prescribed (row -1)
    with an identity entry:

    >>> rows = np.array([[-1, 1], [1, 2]]); cols = np.array([[0, 1], [1, 2]])
    >>> m = build_scatter(rows, cols, (3, 3), np.array([0]), np.array([0]))
    >>> k = np.array([[1.0, -1.0], [-1.0, 1.0]])
    >>> m.assemble(np.stack([k, k]), np.array([1.0])).toarray().tolist()
    [[1.0, 0.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]]
    """
    row_dofs = np.asarray(row_dofs, dtype=np.int64)
    col_dofs = np.asarray(col_dofs, dtype=np.int64)
    ne, nr = row_dofs.shape
    nc = col_dofs.shape[1]
    r = np.broadcast_to(row_dofs[:, :, None], (ne, nr, nc)).reshape(-1)
    c = np.broadcast_to(col_dofs[:, None, :], (ne, nr, nc)).reshape(-1)
    if extra_rows is not None:
        r = np.concatenate([r, np.asarray(extra_rows, dtype=np.int64)])
        c = np.concatenate([c, np.asarray(extra_cols, dtype=np.int64)])
    keep = (r >= 0) & (c >= 0)
    key = r[keep] * np.int64(shape[1]) + c[keep]
    ukey, inverse = np.unique(key, return_inverse=True)
    urow = ukey // shape[1]
    indices = (ukey % shape[1]).astype(np.int32 if shape[1] < 2**31 else np.int64)
    indptr = np.zeros(shape[0] + 1, dtype=indices.dtype)
    np.cumsum(np.bincount(urow, minlength=shape[0]), out=indptr[1:])
    positions = np.full(r.size, ukey.size, dtype=np.int64)
    positions[keep] = inverse.reshape(-1)
    return ScatterMap((int(shape[0]), int(shape[1])), indptr, indices, positions, ne * nr * nc)


def assemble_vector(element_vectors: Array, row_dofs: np.ndarray, n: int) -> np.ndarray:
    """Global vector ``(n,)`` from element vectors ``(ne, nr)``; negative dofs are dropped.

    >>> assemble_vector(np.ones((2, 2)), np.array([[-1, 1], [1, 2]]), 3).tolist()
    [0.0, 2.0, 1.0]
    """
    vals = np.asarray(element_vectors, dtype=float).reshape(-1)
    rows = np.asarray(row_dofs).reshape(-1)
    keep = rows >= 0
    return np.bincount(rows[keep], weights=vals[keep], minlength=n)


ElementResidual = Callable[..., Array]


#: element chunk of the compiled kernels (see ElementKernel._gathered)
CHUNK = 128
#: element batches at least this large run as two halves on two threads when a solve
#: has two (:meth:`ElementKernel._over_batch`)
SPLIT_MIN = 512


def padded_size(n: int) -> int:
    """Smallest ``m 2^k >= n`` with ``m`` in 4..7 (at least 16), then a multiple of CHUNK.

    Element batches are padded to these sizes (with copies of the first element,
    results discarded), so meshes of nearby sizes share one compiled kernel;
    above 512 elements the padding is at most 25%.
    """
    if n <= 16:
        return 16
    k = max(int(n).bit_length() - 3, 0)
    m = int(-(-n // 2**k) * 2**k)
    return m if m <= CHUNK else int(-(-m // CHUNK) * CHUNK)


class ElementKernel:
    """Jit-compiled, element-batched residual and exact Jacobians of an element residual.

    ``fn(u_e, data_e, params) -> r_e`` on one element: ``u_e (nd,)`` the element
    unknowns, ``data_e`` a dict of named per-element arrays (batched over elements:
    nodal coordinates ``"x"``, body forces, history data, ...), ``params`` a pytree
    shared by every element. The global methods gather ``u_e = u[dofs]`` inside the
    compiled function (``dofs (ne, nd)``, all >= 0) and take ``data`` as a dict of
    arrays ``(ne, ...)``. ``value_and_jacobian(u_e, data_e, params) -> (r_e, K_e)``
    optionally replaces the ``jacfwd`` Jacobian (e.g. one derived from a pointwise
    integrand, :class:`rollnip.fem._forms.WeakForm`, or hand-written); it must be
    checked against :meth:`residual_and_jacobian_ad`, which stays available.

    >>> import jax.numpy as jnp
    >>> k = ElementKernel(lambda ue, d, prm: d["w"] * ue ** 2)
    >>> r, K = k.residual_and_jacobian(np.array([1.0, 2.0]), np.array([[0, 1]]),
    ...                                {"w": np.array([[3.0, 3.0]])})
    >>> r.tolist(), K.tolist()
    ([[3.0, 12.0]], [[[6.0, 0.0], [0.0, 12.0]]])
    """

    def __init__(self, fn: ElementResidual,
                 value_and_jacobian: Callable[..., tuple[Array, Array]] | None = None) -> None:
        self.fn = fn
        axes = (0, 0, None)

        def value_and_jac(ue: Any, data: Any, params: Any) -> tuple[Array, Array]:
            jac, val = jax.jacfwd(lambda u: (fn(u, data, params),) * 2, has_aux=True)(ue)
            return val, jac

        self._res = jax.vmap(fn, in_axes=axes)
        self._vj_ad = jax.vmap(value_and_jac, in_axes=axes)
        self._vj = (self._vj_ad if value_and_jacobian is None
                    else jax.vmap(value_and_jacobian, in_axes=axes))
        # the compiled kernels are named by (kind, fn, value_and_jacobian, CHUNK) and this
        # module's source (the gathering and the vmaps): that decides their code
        # (rollnip.fem._compiled)
        self._identity = (fn, value_and_jacobian, CHUNK, sys.modules[__name__])
        self._jit_vj_ad = self._compile("vj_ad", self._vj_ad)
        self._dres: dict[tuple[str, str], Callable[..., Any]] = {}
        self._jit_res = self._compile("res", self._res)
        self._jit_vj = (self._jit_vj_ad if value_and_jacobian is None
                        else self._compile("vj", self._vj))

    def _compile(self, kind: str, f: Callable[..., Any]) -> Callable[..., Any]:
        """The gathered ``f`` compiled, its executables kept across processes."""
        out: Callable[..., Any] = cached_jit(self._gathered(f),
                                             identity=(kind, self._identity))
        return out

    @staticmethod
    def _gathered(f: Callable[..., Any]) -> Callable[..., Any]:
        """``u, dofs, data, params -> f(u[dofs], data, params)`` in chunks of CHUNK elements.

        Batches larger than 2 CHUNK run as ``lax.map`` over chunks of a vmapped
        kernel (the intermediates of a chunk stay in cache); up to 2 CHUNK, one
        vmap (measurements in docs/fem.md and docs/cover.md).
        """
        def g(u: Array, dofs: Array, data: Any, params: Any) -> Any:
            ne = dofs.shape[0]
            if ne <= 2 * CHUNK or ne % CHUNK:
                return f(u[dofs], data, params)
            n = ne // CHUNK

            def split(a: Array) -> Array:
                return a.reshape((n, CHUNK) + a.shape[1:])
            out = jax.lax.map(lambda a: f(u[a[0]], a[1], params),
                              (split(dofs), jax.tree_util.tree_map(split, data)))
            return jax.tree_util.tree_map(lambda o: o.reshape((ne,) + o.shape[2:]), out)
        return g

    @staticmethod
    def _padded(dofs: Array, data: dict[str, Array]) -> tuple[int, Array, dict[str, Array]]:
        """Pad the element batch to a bucket size (one compile serves many meshes)."""
        ne = int(np.shape(dofs)[0])
        nb = padded_size(ne)
        if nb == ne:
            return ne, dofs, data
        pad = nb - ne
        dofs = np.concatenate([np.asarray(dofs), np.zeros((pad,) + np.shape(dofs)[1:],
                                                          dtype=np.asarray(dofs).dtype)])
        data = {k: np.concatenate([np.asarray(d), np.repeat(np.asarray(d)[:1], pad, axis=0)])
                for k, d in data.items()}
        return ne, dofs, data

    def _over_batch(self, f: Callable[..., Any], u: Array, dofs: Array,
                    data: dict[str, Array], params: Any) -> Any:
        """``f(u, dofs, data, params)`` over the element batch, as numpy arrays.

        The batch is padded to a bucket size (:meth:`_padded`); with two threads free
        (:func:`rollnip.numerics.threads.available`: not inside another part's
        ``on_two_threads``) a batch of at least :data:`SPLIT_MIN` elements runs as two
        halves at once, the second on the helper thread (the compiled kernel releases
        the GIL); else whole.
        """
        def run(lo: int, hi: int) -> Any:
            part = {k: v[lo:hi] for k, v in data.items()}
            ne, d, p = self._padded(np.asarray(dofs)[lo:hi], part)
            return jax.tree_util.tree_map(lambda o: np.asarray(o)[:ne], f(u, d, p, params))

        ne = int(np.shape(dofs)[0])
        if ne < SPLIT_MIN or threads.available() < 2:  # (not two halves in turn)
            return run(0, ne)
        half = ne // 2
        first, second = threads.on_two_threads(lambda: run(0, half), lambda: run(half, ne))
        return jax.tree_util.tree_map(lambda a, b: np.concatenate([a, b]), first, second)

    def residual(self, u: Array, dofs: Array, data: dict[str, Array],
                 params: Any = None) -> np.ndarray:
        """Element residuals ``(ne, nr)`` at global ``u``."""
        out: np.ndarray = self._over_batch(self._jit_res, np.asarray(u, dtype=float), dofs,
                                           data, params)
        return out

    def residual_and_jacobian(self, u: Array, dofs: Array, data: dict[str, Array],
                              params: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Element residuals ``(ne, nr)`` and exact Jacobians ``(ne, nr, nd)``."""
        r, k = self._over_batch(self._jit_vj, np.asarray(u, dtype=float), dofs, data, params)
        return r, k

    def residual_and_jacobian_ad(self, u: Array, dofs: Array, data: dict[str, Array],
                                 params: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """As :meth:`residual_and_jacobian` but always by ``jacfwd`` (checks the others)."""
        r, k = self._over_batch(self._jit_vj_ad, jnp.asarray(u), dofs, data, params)
        return r, k

    def data_directional(self, name: str, tangents: Array, u: Array, dofs: Array,
                         data: dict[str, Array], params: Any = None) -> np.ndarray:
        """Derivatives ``(ne, nr, nt)`` of the element residuals along ``nt`` directions of
        the data entry ``name`` per element: ``tangents (ne, nt, *data_e[name].shape)``.

        One forward-mode pass per direction (``jax.jvp``, vmapped): with the few
        directions a mesh map really has (e.g. 6 per liquid element: its 3 spine
        columns x 2 components) this costs a third of the full :meth:`data_jacobian`
        over 18 nodal coordinates.
        """
        f = self._dres.get(("jvp", name))
        if f is None:
            fn = self.fn

            def one(ue: Array, both: Any, prm: Any) -> Array:
                tang, d = both

                def g(value: Array) -> Array:
                    return fn(ue, {**d, name: value}, prm)
                return jax.vmap(lambda t: jax.jvp(g, (d[name],), (t,))[1], out_axes=-1)(tang)
            f = self._compile(f"jvp:{name}", jax.vmap(one, in_axes=(0, 0, None)))
            self._dres[("jvp", name)] = f
        def with_tangents(u: Array, dofs: Array, both: dict[str, Array], params: Any) -> Any:
            rest = dict(both)
            return f(u, dofs, (rest.pop("__tangents__"), rest), params)
        out: np.ndarray = self._over_batch(with_tangents, jnp.asarray(u), dofs,
                                           {**data, "__tangents__": tangents}, params)
        return out

    def data_jacobian(self, name: str, u: Array, dofs: Array, data: dict[str, Array],
                      params: Any = None) -> np.ndarray:
        """Jacobians ``(ne, nr, *data_e[name].shape)`` w.r.t. the data entry ``name``.

        E.g. ``name="x"`` (nodal coordinates) gives the shape derivatives ``d r_e / d x_e``.
        """
        f = self._dres.get(("jac", name))
        if f is None:
            fn = self.fn

            def one(ue: Array, d: Any, prm: Any) -> Array:
                return jax.jacfwd(lambda value: fn(ue, {**d, name: value}, prm))(d[name])
            f = self._compile(f"jac:{name}", jax.vmap(one, in_axes=(0, 0, None)))
            self._dres[("jac", name)] = f
        out: np.ndarray = self._over_batch(f, jnp.asarray(u), dofs, data, params)
        return out
