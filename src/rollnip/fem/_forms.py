r"""Weak forms stated at one quadrature point, and the element kernels derived from them.

A weak form is written once, as an *integrand*: at one quadrature point it receives
the fields' values and gradients (:class:`Fields`) and the point (:class:`Point`:
position, outward unit normal on a boundary, the form's named data there), and returns,
for every test field, the term tested by the test function's value and the term tested
by its gradient (``f0`` and ``f1``)::

    r_(field, a) = sum_q dx_q [ f0(z_q) . N_a(x_q) + f1(z_q) : grad N_a(x_q) ]

``dx_q`` is the quadrature weight times the Jacobian determinant (volume) or times the
arc length per reference length (boundary). The values and gradients of an element's
unknowns ``u_e`` at point ``q`` are ``z_q = B_q u_e`` (:meth:`WeakForm.point_matrix`:
the basis values and physical gradients, field by field), and ``f`` is laid out like
``z``, so the element residual is

    r = sum_q dx_q B_q^T f(z_q)

and its exact Jacobian follows from the same integrand, differentiated at each point
(``D_q = df/dz``, forward-mode AD on a vector of a few entries)::

    K = sum_q dx_q B_q^T D_q B_q .

So a model states its physics in the integrand and nothing else; the element residual,
the fused residual-and-Jacobian and (through the element map inside the residual) the
shape derivatives all come from it. ``jacfwd`` of :meth:`WeakForm.residual` stays the
reference the derived Jacobian is tested against.

Elements are the isoparametric Q2 quadrilaterals of :mod:`._element`; the bases a
field can use are ``"q2"`` (the 9 nodal functions) and ``"p1"`` (the discontinuous
``{1, s, t}`` pressure basis in physical coordinates). A :class:`Quadrature` is built
from an element's nodes by :func:`volume_quadrature` (3x3 Gauss points) or
:func:`edge_quadrature` (3 Gauss points on the edge ``xi = side``).

Example: the Laplacian ``-div grad u = 1`` as a scalar Q2 form, on the unit square
(one element); the derived Jacobian equals ``jacfwd`` of the residual:

>>> import jax, jax.numpy as jnp, numpy as np
>>> from rollnip.fem._element import NODE_COORDS
>>> def poisson(u, point, params):
...     return {"u": (-1.0, u.grad["u"])}
>>> form = WeakForm((Field("u", (), "q2"),), poisson, volume_quadrature)
>>> data = {"x": jnp.asarray(0.5 + 0.5 * NODE_COORDS)}
>>> r, k = form.residual_and_jacobian(jnp.zeros(9), data, None)
>>> round(float(-r.sum()), 14)  # the load: int 1 dx over the square
1.0
>>> k_ad = jax.jacfwd(form.residual)(jnp.zeros(9), data, None)
>>> bool(np.allclose(k, k_ad, rtol=0, atol=1e-14))
True
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from . import _jax  # noqa: F401
from ._element import (
    Q2,
    centre_frame,
    gauss_legendre,
    map_to_physical,
    pressure_basis_physical,
    shape_q2,
    shape_q2_grad,
)

Array = Any

__all__ = ["BASES", "Field", "Fields", "Point", "Quadrature", "WeakForm", "edge_quadrature",
           "volume_quadrature"]

#: bases a field can use: name -> number of functions per element
BASES = {"q2": 9, "p1": 3}


@dataclass(frozen=True)
class Field:
    """One unknown field of a form: its name, the shape of its value at a point
    (``()`` scalar, ``(2,)`` vector), its basis (:data:`BASES`) and whether the
    integrand reads its gradient (and may test with it)."""

    name: str
    shape: tuple[int, ...]
    basis: str
    gradient: bool = True

    def __post_init__(self) -> None:
        if self.basis not in BASES:
            raise ValueError(f"field {self.name!r}: basis must be one of {sorted(BASES)}")
        if self.shape not in ((), (2,)):
            raise ValueError(f"field {self.name!r}: shape must be () or (2,)")

    @property
    def size(self) -> int:
        """Components of the value at a point."""
        return int(np.prod(self.shape, dtype=int))

    @property
    def n_point(self) -> int:
        """Entries of ``z`` at a point: the value, and the gradient if read."""
        return self.size * (3 if self.gradient else 1)

    @property
    def n_element(self) -> int:
        """Unknowns of the field on one element (node-major, components inner)."""
        return BASES[self.basis] * self.size


class Fields(NamedTuple):
    """The fields at one quadrature point: ``value[name]`` (the field's shape) and
    ``grad[name]`` (shape + ``(2,)``, ``grad[i, j] = d u_i / d x_j``)."""

    value: Mapping[str, Array]
    grad: Mapping[str, Array]


class Point(NamedTuple):
    """One quadrature point: position ``x (2,)``, outward unit ``normal (2,)`` (zero
    inside a volume) and the form's named data at the point."""

    x: Array
    normal: Array
    data: Mapping[str, Array]


class Quadrature(NamedTuple):
    """The quadrature points of one element: positions ``x (nq, 2)``, weights ``dx (nq,)``
    (Gauss weight times the Jacobian determinant, or times ``ds/dxi`` on an edge),
    ``normal (nq, 2)`` and ``bases[name] = (values (nq, n), gradients (nq, n, 2))``."""

    x: Array
    dx: Array
    normal: Array
    bases: Mapping[str, tuple[Array, Array]]


def _bases(xe: Array, xq: Array, grad: Array, shape: Array) -> dict[str, tuple[Array, Array]]:
    """Q2 values and physical gradients, and the physical P1-disc basis with its
    (constant) gradient ``d[1, s, t]/dx = [0; J_c^-1]``."""
    psi = pressure_basis_physical(xq, xe, jnp)
    _, inv = centre_frame(xe, jnp)
    dpsi = jnp.broadcast_to(jnp.concatenate([jnp.zeros((1, 2), inv.dtype), inv], axis=0),
                            (xq.shape[0], 3, 2))
    return {"q2": (jnp.asarray(shape), grad), "p1": (psi, dpsi)}


def volume_quadrature(data: Mapping[str, Array]) -> Quadrature:
    """The 3x3 Gauss points of the element with nodes ``data["x"] (9, 2)``."""
    xe = data["x"]
    xq, _, det, grad = map_to_physical(xe, Q2.shape, Q2.dshape, jnp)
    return Quadrature(xq, Q2.weights * det, jnp.zeros_like(xq), _bases(xe, xq, grad, Q2.shape))


def _edge_tables() -> dict[str, np.ndarray]:
    s, w = gauss_legendre(3)
    out = {}
    for key, side in (("in", -1.0), ("out", 1.0)):
        pts = np.column_stack([np.full(3, side), s])
        out[key + "_shape"], out[key + "_dshape"] = shape_q2(pts), shape_q2_grad(pts)
    out["weights"] = w
    return out


_EDGE_TABLES = _edge_tables()


def edge_quadrature(data: Mapping[str, Array]) -> Quadrature:
    """The 3 Gauss points on the edge ``xi = data["side"]`` (-1: the inlet end of the
    element, +1: the outlet end) of the element with nodes ``data["x"] (9, 2)``; the
    normal points out of the element (towards ``-x`` at ``side = -1``)."""
    xe, side = data["x"], data["side"]
    t = _EDGE_TABLES
    shape = jnp.where(side > 0, t["out_shape"], t["in_shape"])
    dshape = jnp.where(side > 0, t["out_dshape"], t["in_dshape"])
    xq, jac, _, grad = map_to_physical(xe, shape, dshape, jnp)
    tangent = jac[:, :, 1]  # dx/deta along the edge
    ds = jnp.sqrt(tangent[:, 0] ** 2 + tangent[:, 1] ** 2)
    normal = side * jnp.stack([tangent[:, 1], -tangent[:, 0]], axis=-1) / ds[:, None]
    return Quadrature(xq, t["weights"] * ds, normal, _bases(xe, xq, grad, shape))


Integrand = Callable[[Fields, Point, Any], Mapping[str, tuple[Any, Any]]]


class WeakForm:
    """A weak form on one element: residual and exact Jacobian from a pointwise integrand.

    ``fields``: the unknown (and, Galerkin, test) fields in the order of the element's
    unknown vector. ``integrand(fields, point, params) -> {name: (f0, f1)}`` the terms
    tested by each test field's value (the field's shape) and gradient (shape + ``(2,)``);
    a missing name or ``None`` is zero. ``quadrature(data) -> Quadrature`` builds the
    points from the element's named data (``data["x"]`` its nodes). Per-point data of
    the integrand are the entries of ``data`` named in ``point_data`` (arrays ``(nq,
    ...)``); ``params`` is shared by every element.

    Field by field, ``z`` at a point is ``S_q u_e`` with the *scalar* table
    ``S_q = [N; dN/dx; dN/dy] (3, n)`` (only ``N`` without a gradient) applied to the
    field's nodal values ``(n, components)``, so ``B_q = S_q (x) I`` is never formed:
    ``K_AB[a i, b k] = sum_q dx_q S_A[s, a] D_AB[s i, t k] S_B[t, b]``.
    """

    def __init__(self, fields: tuple[Field, ...], integrand: Integrand,
                 quadrature: Callable[[Mapping[str, Array]], Quadrature],
                 point_data: tuple[str, ...] = ()) -> None:
        self.fields = tuple(fields)
        self.integrand = integrand
        self.quadrature = quadrature
        self.point_data = tuple(point_data)
        self.n_element = sum(f.n_element for f in self.fields)
        self._offsets = np.cumsum([0] + [f.n_element for f in self.fields])

    def tables(self, quad: Quadrature) -> tuple[Array, ...]:
        """Per field ``S (nq, 1 or 3, n)``: the basis values, then (if read) the gradients."""
        out = []
        for f in self.fields:
            n_val, d_val = quad.bases[f.basis]  # (nq, n), (nq, n, 2)
            out.append(jnp.concatenate([n_val[:, None, :], jnp.swapaxes(d_val, 1, 2)], axis=1)
                       if f.gradient else n_val[:, None, :])
        return tuple(out)

    def point_matrix(self, quad: Quadrature) -> Array:
        """``B (nq, n_point, n_element)`` with ``z_q = B_q u_e`` (values, then gradients,
        field by field): the dense form of :meth:`tables`, for checks."""
        blocks = []
        for f, S in zip(self.fields, self.tables(quad), strict=True):
            c = f.size
            blocks.append(jnp.einsum("qsa,ik->qsiak", S, jnp.eye(c)).reshape(
                S.shape[0], S.shape[1] * c, S.shape[2] * c))
        nq = blocks[0].shape[0]
        out = jnp.zeros((nq, sum(b.shape[1] for b in blocks), self.n_element))
        r = 0
        for k, b in enumerate(blocks):
            out = out.at[:, r:r + b.shape[1], self._offsets[k]:self._offsets[k + 1]].set(b)
            r += b.shape[1]
        return out

    def _split(self, ue: Array) -> list[Array]:
        """The element unknowns as ``(n, components)`` per field."""
        return [ue[self._offsets[k]:self._offsets[k + 1]].reshape(-1, f.size)
                for k, f in enumerate(self.fields)]

    def _pointwise(self, params: Any) -> Callable[[tuple[Array, ...], Point], tuple[Array, ...]]:
        """``(z_f (1 or 3, c) per field), point -> (f_f (1 or 3, c) per field)``."""
        names = {f.name for f in self.fields}

        def pointwise(z: tuple[Array, ...], point: Point) -> tuple[Array, ...]:
            value = {f.name: zf[0].reshape(f.shape) for f, zf in zip(self.fields, z, strict=True)}
            grad = {f.name: zf[1:].T.reshape(f.shape + (2,))
                    for f, zf in zip(self.fields, z, strict=True) if f.gradient}
            terms = self.integrand(Fields(value, grad), point, params)
            unknown = set(terms) - names
            if unknown:
                raise ValueError(f"the integrand tests unknown fields {sorted(unknown)}")
            out = []
            for f, zf in zip(self.fields, z, strict=True):
                f0, f1 = terms.get(f.name, (None, None))
                if f1 is not None and not f.gradient:
                    raise ValueError(f"field {f.name!r} is tested by its gradient but "
                                     "declared with gradient=False")
                rows = [jnp.zeros(f.size, zf.dtype) if f0 is None
                        else jnp.broadcast_to(jnp.asarray(f0, zf.dtype), f.shape).reshape(-1)]
                if f.gradient:
                    rows += list(jnp.zeros((2, f.size), zf.dtype) if f1 is None
                                 else jnp.broadcast_to(jnp.asarray(f1, zf.dtype),
                                                       f.shape + (2,)).reshape(f.size, 2).T)
                out.append(jnp.stack(rows))
            return tuple(out)
        return pointwise

    def _at_points(self, ue: Array, data: Mapping[str, Array]
                   ) -> tuple[Quadrature, tuple[Array, ...], tuple[Array, ...], Point]:
        quad = self.quadrature(data)
        S = self.tables(quad)
        z = tuple(jnp.einsum("qsa,ac->qsc", Sf, uf)
                  for Sf, uf in zip(S, self._split(ue), strict=True))
        return quad, S, z, Point(quad.x, quad.normal, {k: data[k] for k in self.point_data})

    def residual(self, ue: Array, data: Mapping[str, Array], params: Any) -> Array:
        """Element residual ``(n_element,)``: ``sum_q dx_q B_q^T f(B_q u_e)``."""
        quad, S, z, points = self._at_points(ue, data)
        f = jax.vmap(self._pointwise(params))(z, points)
        return jnp.concatenate([jnp.einsum("q,qsa,qsc->ac", quad.dx, Sf, ff).reshape(-1)
                                for Sf, ff in zip(S, f, strict=True)])

    def residual_and_jacobian(self, ue: Array, data: Mapping[str, Array], params: Any
                              ) -> tuple[Array, Array]:
        """Element residual and its exact Jacobian ``(n_element, n_element)``, derived
        from the integrand: ``K = sum_q dx_q B_q^T (df/dz)_q B_q``."""
        quad, S, z, points = self._at_points(ue, data)
        pointwise = self._pointwise(params)

        def value_and_derivative(zq: tuple[Array, ...], point: Point
                                 ) -> tuple[tuple[Array, ...], Any]:
            d, f = jax.jacfwd(lambda zz: (pointwise(zz, point),) * 2, has_aux=True)(zq)
            return f, d
        f, D = jax.vmap(value_and_derivative)(z, points)
        wS = [quad.dx[:, None, None] * Sf for Sf in S]
        r = jnp.concatenate([jnp.einsum("qsa,qsc->ac", w, ff).reshape(-1)
                             for w, ff in zip(wS, f, strict=True)])
        rows = []
        for A, (wA, fa) in enumerate(zip(wS, self.fields, strict=True)):
            blocks = []
            for B, (SB, fb) in enumerate(zip(S, self.fields, strict=True)):
                DB = jnp.einsum("qsitk,qtb->qsibk", D[A][B], SB)  # (q, s, i, b, k)
                blocks.append(jnp.einsum("qsa,qsibk->aibk", wA, DB).reshape(
                    fa.n_element, fb.n_element))
            rows.append(jnp.concatenate(blocks, axis=1))
        return r, jnp.concatenate(rows, axis=0)
