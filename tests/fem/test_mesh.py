"""The graded spine mesh of the gap."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rollnip import InputError, RollnipError
from rollnip.fem import GapMesh, check_mesh_quality, nip_mesh, nip_stations, spine_positions


def test_stations_are_graded_towards_the_nip_symmetric_and_hit_the_ends():
    x = nip_stations(40, 0.25, np.sqrt(2e-3))
    assert x[0] == -0.25 and x[-1] == 0.25
    assert np.all(np.diff(x) > 0)
    assert np.allclose(x, -x[::-1], atol=1e-15)
    assert 0.0 in x
    dx = np.diff(x[::2])
    assert dx[19] == pytest.approx(dx.min()) and dx[19] < dx[0] / 4  # fine at the nip
    u = nip_stations(4, (0.1, 0.3), None)
    assert np.allclose(np.diff(u), 0.05)


def test_rigid_mesh_spans_the_exact_circle_gap_with_fixed_elements_across():
    h0 = 1e-4
    m = nip_mesh(h0, 0.3, 30, 3)
    x = m.top[:, 0]
    exact = 2 * h0 + 2 * (1 - np.sqrt(1 - x**2))
    assert np.allclose(m.gap(), exact, rtol=1e-12)
    assert m.gap().min() == pytest.approx(2 * h0, rel=1e-12)
    assert m.elements.shape == (90, 9)
    assert m.nodes.shape == (61 * 7, 2)
    # every column has n_y elements across; top row touches roll A
    assert np.allclose(m.nodes[m.roll_a_nodes], m.top)
    assert np.allclose(m.nodes[m.roll_b_nodes], m.bottom)


def test_interior_nodes_are_a_differentiable_function_of_roll_b_nodes():
    m = nip_mesh(1e-3, 0.2, 6, 2)
    f = jax.jacfwd(lambda b: m.nodes_for(b, jnp))
    d = np.asarray(f(jnp.asarray(m.bottom)))  # (n_nodes, 2, ncol, 2)
    nn = m.n_nodes
    col = np.arange(nn) // m.n_rows
    row = np.arange(nn) % m.n_rows
    expected = np.zeros_like(d)
    expected[np.arange(nn), :, col, :] = (1 - m.s[row])[:, None, None] * np.eye(2)
    assert np.allclose(d, expected)
    assert np.allclose(np.asarray(spine_positions(jnp.asarray(m.bottom), jnp.asarray(m.top),
                                                  jnp.asarray(m.s), jnp)), m.nodes)


def test_inverted_mesh_gives_a_clear_input_error_not_nans():
    m = nip_mesh(1e-3, 0.2, 10, 2)
    b = m.bottom.copy()
    b[10, 1] = m.top[10, 1] + 1e-3  # roll B pushed through roll A at the nip
    with pytest.raises(InputError, match="inverted or degenerate"):
        GapMesh(m.n_x, m.n_y, b, m.top, m.s)
    with pytest.raises(RollnipError):
        check_mesh_quality(m.nodes_for(b), m.elements)
    with pytest.raises(InputError, match="h0"):
        nip_mesh(-1e-3, 0.2, 10, 2)
    with pytest.raises(InputError, match="extent"):
        nip_mesh(1e-3, 1.2, 10, 2)


def test_determinant_check_equals_the_full_isoparametric_map():
    """The admissibility check's determinant-only products give the determinants of the
    full map (inverse and gradients included) at its 13 points, inverted elements too."""
    from rollnip.fem._element import map_to_physical, shape_q2, shape_q2_grad
    from rollnip.fem._mesh import _CHECK_PTS, element_determinants

    rng = np.random.default_rng(3)
    ref = np.array([[i, j] for j in range(3) for i in range(3)], dtype=float)
    x = ref[None] * rng.uniform(0.2, 3.0, (50, 1, 2)) + rng.normal(0.0, 0.3, (50, 9, 2))
    full = np.asarray(map_to_physical(x, shape_q2(_CHECK_PTS), shape_q2_grad(_CHECK_PTS))[2])
    assert (full < 0).any() and (full > 0).any()
    np.testing.assert_allclose(element_determinants(x), full, rtol=1e-12, atol=1e-12)
