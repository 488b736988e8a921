"""The Q2 / P1-disc reference element."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from rollnip.fem import (
    NODE_COORDS,
    Q2,
    VTK_QUAD9,
    gauss_2d,
    map_to_physical,
    pressure_basis_physical,
    pressure_basis_reference,
    shape_q2,
    shape_q2_grad,
)

RNG = np.random.default_rng(3)


def test_shape_functions_are_kronecker_at_nodes_and_sum_to_one():
    assert np.allclose(shape_q2(NODE_COORDS), np.eye(9), atol=1e-15)
    pts = RNG.uniform(-1, 1, (20, 2))
    assert np.allclose(shape_q2(pts).sum(axis=1), 1.0)
    assert np.allclose(shape_q2_grad(pts).sum(axis=1), 0.0, atol=1e-13)


def test_shape_function_derivatives_match_finite_differences():
    pts = RNG.uniform(-0.9, 0.9, (10, 2))
    d = shape_q2_grad(pts)
    eps = 1e-6
    for k in range(2):
        e = np.zeros(2)
        e[k] = eps
        fd = (shape_q2(pts + e) - shape_q2(pts - e)) / (2 * eps)
        assert np.allclose(d[:, :, k], fd, atol=1e-9)


def test_q2_interpolates_biquadratics_exactly():
    def f(p):
        return 1 + p[:, 0] - 2 * p[:, 1] + p[:, 0] ** 2 * p[:, 1] ** 2 - 3 * p[:, 0] * p[:, 1] ** 2
    pts = RNG.uniform(-1, 1, (15, 2))
    assert np.allclose(shape_q2(pts) @ f(NODE_COORDS), f(pts))


def test_gauss_3x3_integrates_degree_5_exactly():
    pts, w = gauss_2d(3)
    assert w.sum() == pytest.approx(4.0)
    # int x^4 y^2 over [-1,1]^2 = (2/5)(2/3)
    assert np.sum(w * pts[:, 0] ** 4 * pts[:, 1] ** 2) == pytest.approx(4 / 15, rel=1e-14)
    assert np.sum(w * pts[:, 0] ** 5 * pts[:, 1] ** 3) == pytest.approx(0.0, abs=1e-15)


def _distorted_element():
    x = NODE_COORDS * np.array([0.7, 0.02]) + np.array([3.0, 1.0])
    x = x + 0.1 * np.array([[0.3, 0.0]]) * NODE_COORDS[:, 1:2] ** 2  # curved, skewed
    x[:, 1] += 0.004 * NODE_COORDS[:, 0] ** 2
    return x


def test_physical_gradients_differentiate_mapped_fields_exactly():
    xe = _distorted_element()
    xq, jac, det, grad = map_to_physical(xe, Q2.shape, Q2.dshape)
    assert np.all(det > 0)
    # a field linear in physical x, y: its Q2 nodal interpolant is exact (isoparametric)
    a = np.array([2.0, -5.0])
    val = xe @ a
    assert np.allclose(np.einsum("qa,a->q", Q2.shape, val), xq @ a)
    assert np.allclose(np.einsum("qai,a->qi", grad, val), np.broadcast_to(a, (Q2.n_points, 2)))


def test_physical_pressure_basis_spans_physical_p1_and_is_well_scaled():
    xe = _distorted_element()
    xq = map_to_physical(xe, Q2.shape, Q2.dshape)[0]
    psi = pressure_basis_physical(xq, xe)
    # any physical linear function is a combination of psi
    target = 1.0 + 3.0 * xq[:, 0] - 7.0 * xq[:, 1]
    coef, res, *_ = np.linalg.lstsq(psi, target, rcond=None)
    assert np.allclose(psi @ coef, target, atol=1e-10)
    # O(1) entries although the element has aspect ratio ~ 35
    assert np.abs(psi).max() < 2.0
    # jax path agrees
    psi_j = pressure_basis_physical(jnp.asarray(xq), jnp.asarray(xe), jnp)
    assert np.allclose(np.asarray(psi_j), psi)


def test_physical_and_reference_pressure_bases_coincide_on_a_parallelogram():
    xe = NODE_COORDS @ np.array([[2.0, 0.3], [0.5, 1.0]]) + 1.0
    xq = map_to_physical(xe, Q2.shape, Q2.dshape)[0]
    assert np.allclose(pressure_basis_physical(xq, xe), pressure_basis_reference(Q2.points))


def test_vtk_quad9_order_is_counter_clockwise_corners_then_midsides():
    c = NODE_COORDS[VTK_QUAD9]
    corners = c[:4]
    area = 0.5 * np.sum(corners[:, 0] * np.roll(corners[:, 1], -1)
                        - np.roll(corners[:, 0], -1) * corners[:, 1])
    assert area == pytest.approx(4.0)
    assert np.allclose(c[4:8], 0.5 * (corners + np.roll(corners, -1, axis=0)))
    assert np.allclose(c[8], 0.0)
