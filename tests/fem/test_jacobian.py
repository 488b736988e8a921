"""Exact Jacobians (state and roll B shape) against finite differences; Newton's rate."""

from __future__ import annotations

import numpy as np
import pytest

from rollnip import InputError
from rollnip.fem import (
    FlowOptions,
    NavierStokesProblem,
    nip_mesh,
    rigid_roll_velocities,
    solve_flow,
    solve_rigid_fem,
)
from rollnip.numerics.newton import convergence_orders

RNG = np.random.default_rng(11)
H0 = 1e-2


def _problem(re=25.0):
    mesh = nip_mesh(H0, 0.2, 6, 2)
    va, vb = rigid_roll_velocities(mesh, H0, speed_ratio=0.6)
    return NavierStokesProblem(mesh, va, vb, FlowOptions(re=re))


def _random_state(prob):
    u = prob.initial_state()
    free = ~prob.dofmap.is_prescribed
    u[free] = RNG.standard_normal(int(free.sum()))
    return u


def test_jacobian_matches_central_finite_differences():
    prob = _problem()
    u = _random_state(prob)
    jac = prob.jacobian(u)
    for _ in range(3):
        d = RNG.standard_normal(u.size)
        eps = 1e-6
        fd = (prob.residual(u + eps * d) - prob.residual(u - eps * d)) / (2 * eps)
        jd = jac @ d
        assert np.linalg.norm(jd - fd) <= 1e-7 * np.linalg.norm(jd)


def test_shape_jacobian_wrt_roll_b_nodes_matches_finite_differences():
    prob = _problem()
    u = _random_state(prob)
    b0 = prob.mesh.bottom
    sj = prob.shape_jacobian(u)
    assert sj.shape == (prob.n_dofs, 2 * prob.mesh.n_columns)
    for _ in range(3):
        db = RNG.standard_normal(b0.shape) * np.array([1e-2, 1e-3])  # move x and y
        eps = 1e-5
        fd = (prob.residual(u, b0 + eps * db) - prob.residual(u, b0 - eps * db)) / (2 * eps)
        jd = sj @ db.reshape(-1)
        assert np.linalg.norm(fd) > 0
        assert np.linalg.norm(jd - fd) <= 1e-6 * np.linalg.norm(jd)
    # the moved boundary also moves the interior nodes along the spines
    assert prob.residual(u, b0 + 1e-4).shape == u.shape


def test_shape_jacobian_by_six_spine_directions_equals_the_full_nodal_chain_rule():
    # reference: d r_e / d x_e over all 18 nodal coordinates (jacfwd) times the spine map
    from rollnip.fem import _navier_stokes as ns

    prob = _problem()
    u = _random_state(prob)
    volume, edge = prob._data(None)
    dv = ns._VOLUME.data_jacobian("x", u, prob.dofs, volume, prob._params)
    db = ns._EDGE.data_jacobian("x", u, prob.dofs[prob.edge_elements], edge, prob._params)
    chain = prob.spine_chain()
    full = np.concatenate([dv.reshape(-1, 21, 9, 2), db.reshape(-1, 21, 9, 2)])
    ch = np.concatenate([chain, chain[prob.edge_elements]])
    by_node = np.einsum("erai,eaic->erac", full, ch)  # (e, row, node, component)
    six = prob.shape_element_jacobians(u)  # (e, row, 6): column c of the element, component k
    conn = np.concatenate([prob.mesh.elements, prob.mesh.elements[prob.edge_elements]])
    ref = np.zeros_like(six)
    for c in range(3):
        ref[:, :, 2 * c: 2 * c + 2] = by_node[:, :, c::3, :].sum(axis=2)
    assert np.array_equal(prob.shape_columns[:, 0::2] // 2, conn[:, :3] // prob.mesh.n_rows)
    assert np.abs(six - ref).max() <= 1e-12 * np.abs(ref).max()


def test_newton_converges_quadratically_at_high_reynolds_number():
    r = solve_rigid_fem(H0, 0.25, re=1000.0, speed_ratio=0.5, mesh="coarse")
    norms = np.array(r.newton.residual_norms)
    assert r.converged and r.newton_iterations >= 4
    assert np.all(np.array(r.newton.damping) == 1.0)
    # orders from the iterates well above round-off
    usable = norms[norms > 1e-12 * norms[0]]
    orders = convergence_orders(usable)
    assert orders.size >= 2
    assert orders[-1] > 1.7, orders
    assert norms[-1] < 1e-12 * norms[0]


def test_element_jacobian_derived_from_the_integrand_equals_jacfwd():
    # volume and end-edge kernels: K = sum_q dx B^T (df/dz) B against jacfwd of the residual
    from rollnip.fem import _navier_stokes as ns

    prob = _problem(re=37.0)
    u = _random_state(prob)
    volume, edge = prob._data(None)
    volume = {**volume, "force": RNG.standard_normal(volume["force"].shape)}
    edge = {**edge, "traction": RNG.standard_normal(edge["traction"].shape)}
    params = {**prob._params, "fully_developed": 1.0}
    for kernel, dofs, data in ((ns._VOLUME, prob.dofs, volume),
                               (ns._EDGE, prob.dofs[prob.edge_elements], edge)):
        r1, k1 = kernel.residual_and_jacobian(u, dofs, data, params)
        r2, k2 = kernel.residual_and_jacobian_ad(u, dofs, data, params)
        r0 = kernel.residual(u, dofs, data, params)
        assert np.allclose(r1, r0, rtol=1e-13, atol=1e-12 * np.abs(r0).max())
        assert np.allclose(k1, k2, rtol=1e-12, atol=1e-12 * np.abs(k2).max())
        assert np.abs(k2).max() > 0


def test_free_roll_b_rows_hold_the_weak_form_and_the_reaction():
    # with roll B left free, its rows are the weak-form residual: at the solution of
    # the imposed problem they equal minus the nodal liquid force on roll B
    mesh = nip_mesh(H0, 0.2, 6, 2)
    va, vb = rigid_roll_velocities(mesh, H0)
    imposed = NavierStokesProblem(mesh, va, vb)
    free = NavierStokesProblem(mesh, va, None, impose_roll_b=False)
    r, jac = imposed.residual_and_jacobian(imposed.initial_state())
    import scipy.sparse.linalg as spla

    u = imposed.initial_state() + spla.spsolve(jac.tocsc(), -r)
    rb = free.residual(u)[free.velocity_dofs[mesh.roll_b_nodes]]
    assert np.allclose(-rb.sum(axis=0), imposed.wall_force(u, "b"), rtol=1e-12, atol=1e-12)
    assert np.linalg.norm(np.delete(free.residual(u), free.velocity_dofs[mesh.roll_b_nodes]
                                    .ravel())) < 1e-9
    assert free.dirichlet.size == 2 * mesh.n_columns


def test_moving_roll_b_nodes_drives_the_mesh_and_the_solution():
    # moving roll B's boundary nodes down by 2d is the symmetric nip of H0 + d
    # translated by -d: the discrete solutions must coincide
    from rollnip.fem import rigid_rotation, roll_b_surface
    from rollnip.numerics.newton import newton

    h0, d, length = 1e-3, 2e-4, 0.05
    mesh = nip_mesh(h0, 0.25, 40, 2, nip_length=length)
    bottom = roll_b_surface(mesh.top[:, 0], h0 + 2 * d)
    va = rigid_rotation(mesh.top, (0.0, h0 + 1.0), 1.0)
    vb = rigid_rotation(bottom, (0.0, -h0 - 2 * d - 1.0), -1.0)
    prob = NavierStokesProblem(mesh, va, vb)
    res = newton(lambda u: prob.residual(u, bottom), lambda u: prob.jacobian(u, bottom),
                 prob.initial_state())
    assert res.converged and prob.admissible(bottom)
    res2 = solve_flow(prob, bottom)
    assert res2.converged
    assert np.linalg.norm(res2.x - res.x) <= 1e-10 * np.linalg.norm(res.x)
    with pytest.raises(InputError, match="inverts"):
        solve_flow(prob, mesh.top + np.array([0.0, 1e-3]))
    q_moved = 0.5 * prob.section_fluxes(res.x, bottom)
    ref = solve_rigid_fem(h0 + d, 0.25, mesh=(40, 2), nip_length=length)
    assert np.allclose(q_moved, ref.q_star, rtol=1e-9)
    assert abs(prob.load_a(res.x, bottom) - ref.load) < 1e-8 * ref.p_max
    x_w, p_w = prob.wall_pressure_a(res.x, bottom)
    assert np.allclose(p_w, ref.p_wall, rtol=1e-9, atol=1e-9 * ref.p_max)
    # pushing roll B through roll A is refused by the admissibility check
    assert not prob.admissible(mesh.top + np.array([0.0, 1e-3]))
