"""One description of unknowns (rollnip.fem._dofs.DofMap) for the liquid, cover and nip."""

from __future__ import annotations

import numpy as np
import pytest

from rollnip.fem._dofs import DofMap


def test_build_refuses_a_numbering_that_is_not_a_permutation():
    with pytest.raises(ValueError, match="once each"):
        DofMap.build({"u": np.array([0, 1, 1])}, np.zeros(3))
    with pytest.raises(ValueError, match="station key"):
        DofMap.build({"u": np.arange(3)}, np.zeros(2))
    with pytest.raises(ValueError, match="prescribed"):
        DofMap.build({"u": np.arange(3)}, np.zeros(3), [3])
    with pytest.raises(ValueError, match="twice"):
        DofMap.build({"u": np.arange(3)}, np.zeros(3), [1, 1])


def test_stack_offsets_the_parts_and_orders_them_within_a_station():
    a = DofMap.build({"v": np.array([[0, 1], [2, 3]])}, np.array([0.0, 0.0, 1.0, 1.0]), [1])
    b = DofMap.build({"w": np.array([0, 1])}, np.array([1.0, 0.0]), [0])
    m = DofMap.stack({"a": a, "b": b})
    assert m.n == 6 and sorted(m.fields) == ["a.v", "b.w"]
    assert m.fields["b.w"].tolist() == [4, 5]
    assert m.prescribed.tolist() == [1, 4]
    # station 0: a's 0, 1 then b's 5; station 1: a's 2, 3 then b's 4
    assert m.band_order().tolist() == [0, 1, 5, 2, 3, 4]
    state = np.arange(6.0)
    assert m.field(state, "a.v").tolist() == [[0.0, 1.0], [2.0, 3.0]]
    assert m.element_rows(np.array([[1, 2], [4, 5]])).tolist() == [[-1, 2], [-1, 5]]


@pytest.mark.parametrize("mesh", [(8, 1, 1), (10, 2, 2)])
def test_the_coupled_nip_numbers_every_unknown_once_with_identity_rows_where_prescribed(mesh):
    pytest.importorskip("jax")
    from rollnip.cover import NeoHookean
    from rollnip.ehl._coupled import CoupledNipProblem, nip_mesh_spec

    problem = CoupledNipProblem(nip_mesh_spec(mesh), 0.05, NeoHookean(1.0), 1e-4)
    m = problem.dofmap
    assert m.n == problem.n == problem.n_liquid + problem.n_cover + problem.n_edges
    assert {"liquid.velocity", "liquid.pressure", "cover.u", "cover.pi",
            "interface.flux"} <= set(m.fields)
    assert problem.n_edges == problem.n_columns // 2  # one flux multiplier per cover edge
    n_fixed = problem.liquid.dirichlet.size + problem.cover.dofmap.prescribed.size
    assert m.prescribed.size == n_fixed
    y = problem.initial_state() + 1e-4 * np.random.default_rng(3).standard_normal(m.n)
    r, J = problem.residual_and_jacobian(y, 2e-3)
    # a prescribed row is u - g: a unit entry on its own column; the cover's supports
    # have nothing else, roll A's sliding nodes also depend on the cover surface (g moves)
    J = J.tocsr()
    assert np.all(J[m.prescribed, m.prescribed] == 1.0)
    cover = problem.cover
    supports = J[problem.n_liquid + cover.dofmap.prescribed].tocsr()
    assert np.all(np.diff(supports.indptr) == 1)
    roll_a = J[problem.liquid.dirichlet].tocsr()
    off = roll_a.indices[roll_a.indices != np.repeat(problem.liquid.dirichlet,
                                                       np.diff(roll_a.indptr))]
    surface = problem.n_liquid + cover.surface_u_dofs.reshape(-1)
    assert off.size > 0 and np.isin(off, surface).all()
    fixed = problem.n_liquid + cover.dofmap.prescribed
    np.testing.assert_allclose(r[fixed], y[fixed] - cover.prescribed_values, atol=0)
