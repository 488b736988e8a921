"""Weak forms from pointwise integrands (rollnip.fem._forms): derived Jacobians, layouts."""

from __future__ import annotations

import numpy as np
import pytest

jax = pytest.importorskip("jax")
import jax.numpy as jnp  # noqa: E402

from rollnip.fem._element import NODE_COORDS  # noqa: E402
from rollnip.fem._forms import (  # noqa: E402
    Field,
    WeakForm,
    edge_quadrature,
    volume_quadrature,
)

RNG = np.random.default_rng(7)


def _element() -> dict[str, jnp.ndarray]:
    """A curved, skewed Q2 element (nodes perturbed off the square)."""
    x = np.column_stack([1.0 + 0.6 * NODE_COORDS[:, 0] + 0.1 * NODE_COORDS[:, 1],
                         0.4 + 0.3 * NODE_COORDS[:, 1]])
    return {"x": jnp.asarray(x + 0.03 * RNG.standard_normal(x.shape))}


def _nonlinear(u, point, params):
    # every kind of coupling: value-value, value-gradient, gradient-gradient, vector-scalar
    v, gv, p, gp = u.value["v"], u.grad["v"], u.value["p"], u.grad["p"]
    f0_v = jnp.sin(v) * p + gv @ v + point.x
    f1_v = (1.0 + v @ v) * gv + p ** 2 * jnp.eye(2) + jnp.outer(v, gp)
    f0_p = jnp.trace(gv) * jnp.cos(p) + params * point.data["c"]
    return {"v": (f0_v, f1_v), "p": (f0_p, gp * p + point.normal)}


FIELDS = (Field("v", (2,), "q2"), Field("p", (), "p1"))


@pytest.mark.parametrize("quadrature", [volume_quadrature, edge_quadrature],
                         ids=["volume", "edge"])
def test_jacobian_derived_from_the_integrand_equals_jacfwd_of_the_residual(quadrature):
    form = WeakForm(FIELDS, _nonlinear, quadrature, point_data=("c",))
    nq = 9 if quadrature is volume_quadrature else 3
    data = {**_element(), "side": jnp.asarray(1.0), "c": jnp.asarray(RNG.standard_normal(nq))}
    ue = jnp.asarray(0.3 * RNG.standard_normal(form.n_element))
    r, k = form.residual_and_jacobian(ue, data, 0.7)
    k_ad = jax.jacfwd(form.residual)(ue, data, 0.7)
    assert form.n_element == 21 and k.shape == (21, 21)
    np.testing.assert_allclose(r, form.residual(ue, data, 0.7), rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(k, k_ad, rtol=1e-12, atol=1e-13 * np.abs(k_ad).max())
    assert np.count_nonzero(np.abs(k_ad) > 1e-8) > 0.5 * k.size


def test_identity_integrand_gives_the_dense_point_matrix_gram_matrix():
    # f = z (each field tested by its own value and gradient): r = (sum_q dx B^T B) u_e,
    # with B_q formed densely, so the layout of z and of the element unknowns agree
    def identity(u, point, params):
        return {k: (u.value[k], u.grad[k]) for k in ("v", "p")}
    form = WeakForm(FIELDS, identity, volume_quadrature)
    data = _element()
    ue = jnp.asarray(RNG.standard_normal(form.n_element))
    quad = form.quadrature(data)
    B = np.asarray(form.point_matrix(quad))
    assert B.shape == (9, 2 * 3 + 1 * 3, 21)
    gram = np.einsum("q,qza,qzb->ab", np.asarray(quad.dx), B, B)
    r, k = form.residual_and_jacobian(ue, data, None)
    np.testing.assert_allclose(k, gram, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(r, gram @ np.asarray(ue), rtol=1e-12, atol=1e-13)
    # the velocity block is the scalar Gram matrix times the 2x2 identity
    np.testing.assert_allclose(k[:18:2, :18:2], k[1:18:2, 1:18:2], atol=1e-15)
    assert np.abs(k[:18:2, 1:18:2]).max() == 0.0


def test_integrand_errors_name_the_field():
    def bad_name(u, point, params):
        return {"w": (0.0, None)}

    def bad_gradient(u, point, params):
        return {"p": (None, jnp.zeros(2))}
    data = _element()
    ue = jnp.zeros(21)
    fields = (Field("v", (2,), "q2"), Field("p", (), "p1", gradient=False))
    with pytest.raises(ValueError, match="unknown fields"):
        WeakForm(fields, bad_name, volume_quadrature).residual(ue, data, None)
    with pytest.raises(ValueError, match="'p' is tested by its gradient"):
        WeakForm(fields, bad_gradient, volume_quadrature).residual(ue, data, None)
    with pytest.raises(ValueError, match="basis"):
        Field("v", (2,), "q3")


def test_edge_quadrature_integrates_the_edge_length_and_the_outward_normal():
    # a straight element [0, 2] x [0, 1]: the edges xi = -1, +1 are x = 0 and x = 2
    x = np.column_stack([1.0 + NODE_COORDS[:, 0], 0.5 + 0.5 * NODE_COORDS[:, 1]])
    for side, normal in ((-1.0, [-1.0, 0.0]), (1.0, [1.0, 0.0])):
        quad = edge_quadrature({"x": jnp.asarray(x), "side": jnp.asarray(side)})
        assert abs(float(quad.dx.sum()) - 1.0) < 1e-14
        np.testing.assert_allclose(quad.normal, np.tile(normal, (3, 1)), atol=1e-15)
        np.testing.assert_allclose(quad.x[:, 0], 1.0 + side, atol=1e-15)
    quad = volume_quadrature({"x": jnp.asarray(x)})
    assert abs(float(quad.dx.sum()) - 2.0) < 1e-14
