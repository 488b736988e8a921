"""Rigid rolls: the 2D Navier-Stokes nip against lubrication theory, outputs.

Its convergence rates (deviation ~H0/R, mesh convergence of q*) are rows of the rate
table in test_manufactured.py.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from rollnip import ConvergenceError, InputError
from rollnip.fem import solve_rigid_fem

EXTENT = 0.25


def q_lubrication(h0: float, extent: float, s: float = 1.0) -> float:
    """q* = ((1+S)/2) int h^-2 / int h^-3 / 2 over the exact circle gap (quadrature)."""
    def h(x):
        return 2 * h0 + 2 * x * x / (1 + np.sqrt(1 - x * x))  # = 2 H0 + 2 (1 - sqrt(1 - x^2))
    kw = {"points": [0.0], "limit": 400, "epsabs": 0.0, "epsrel": 1e-13}
    i2 = quad(lambda x: h(x) ** -2, -extent, extent, **kw)[0]
    i3 = quad(lambda x: h(x) ** -3, -extent, extent, **kw)[0]
    return 0.5 * (1 + s) / 2 * i2 / i3


@pytest.fixture(scope="module")
def default_1e3():
    return solve_rigid_fem(1e-3, EXTENT)


def test_q_star_within_half_percent_of_lubrication_at_h0_1e3(default_1e3):
    r = default_1e3
    assert r.converged
    dev = r.q_star / q_lubrication(1e-3, EXTENT) - 1
    assert abs(dev) < 5e-3
    assert r.newton_iterations <= 2


def test_fluxes_through_all_sections_agree_to_round_off(default_1e3):
    q = default_1e3.q_star_sections
    assert q.size == 161
    assert np.ptp(q) < 1e-10 * abs(q.mean())


def test_symmetric_nip_has_antisymmetric_pressure_and_zero_load(default_1e3):
    r = default_1e3
    p, x = r.p_wall, r.x_wall
    assert np.allclose(x, -x[::-1], atol=1e-14)
    assert np.abs(p + p[::-1]).max() < 1e-6 * r.p_max
    assert abs(r.load) < 1e-8 * r.p_max * EXTENT
    assert r.x_p_max < 0  # the pressure peak sits upstream of the nip
    assert r.h_min == pytest.approx(2e-3, rel=1e-12) and r.x_h_min == 0.0
    # the consistent wall reaction gives the same y-force as int p dx, and the
    # x-force is the viscous drag (order 1 in mu V for the film)
    assert abs(r.force_a[1] - r.load) < 1e-8 * r.p_max * EXTENT


def test_speed_ratio_and_reynolds_number_change_q_star_as_expected():
    base = solve_rigid_fem(1e-3, EXTENT, mesh="coarse")
    slow = solve_rigid_fem(1e-3, EXTENT, speed_ratio=0.5, mesh="coarse")
    # Re = 0: q* is linear in (1 + S) (Stokes is linear in the wall speeds)
    assert slow.q_star / base.q_star == pytest.approx(0.75, rel=1e-9)
    assert slow.q_star / q_lubrication(1e-3, EXTENT, 0.5) - 1 == pytest.approx(
        base.q_star / q_lubrication(1e-3, EXTENT) - 1, abs=2e-4)
    assert solve_rigid_fem(1e-3, EXTENT, re=10.0, mesh="coarse").q_star != base.q_star


def test_summary_has_the_lubrication_json_keys_and_vtu_opens(tmp_path, default_1e3):
    import meshio

    s = default_1e3.summary()
    for key in ("q_star", "load", "p_max", "x_p_max", "h_min", "film_min", "x_h_min", "h0",
                "converged", "newton_iterations", "residual_norm", "n_cells"):
        assert key in s
    # the section-flux spread is relative to q*, as in the coupled model's summary
    sections = default_1e3.q_star_sections
    assert s["q_star_spread"] == pytest.approx(np.ptp(sections) / abs(s["q_star"]), rel=1e-12)
    assert s["q_star_spread"] < 1e-10
    path = tmp_path / "nip.vtu"
    default_1e3.write_vtu(str(path))
    m = meshio.read(path)
    assert m.cells[0].type == "quad9"
    assert m.point_data["velocity"].shape == (default_1e3.problem.mesh.n_nodes, 3)
    assert np.isfinite(m.point_data["pressure"]).all()


def test_bad_inputs_give_rollnip_errors():
    with pytest.raises(InputError, match="h0"):
        solve_rigid_fem(0.0, EXTENT)
    with pytest.raises(InputError, match="mesh"):
        solve_rigid_fem(1e-3, EXTENT, mesh="huge")
    with pytest.raises(InputError, match="re"):
        solve_rigid_fem(1e-3, EXTENT, re=-1.0)
    with pytest.raises(InputError, match="solver"):
        solve_rigid_fem(1e-3, EXTENT, solver="magic", mesh="coarse")
    from rollnip.numerics.newton import NewtonOptions

    with pytest.raises(ConvergenceError):
        solve_rigid_fem(1e-3, EXTENT, re=1e4, mesh="coarse",
                        options=NewtonOptions(max_iterations=1))


def test_roll_b_traction_integrates_to_the_consistent_wall_force(default_1e3):
    r = default_1e3
    prob, u = r.problem, r.state
    x, t, ds = prob.roll_b_traction(u)
    force = np.einsum("eqi,eq->i", t, ds)
    scale = np.einsum("eqi,eq->i", np.abs(t), ds)  # the x-force is a small difference
    reaction = prob.wall_force(u, "b")
    # S = 1: mirror symmetry and no end traction leave no net x-force on either roll
    assert abs(reaction[0]) < 1e-10 * scale[0]
    assert abs(reaction[0] + prob.wall_force(u, "a")[0]) < 1e-10 * scale[0]
    # the pointwise traction (P1-disc pressure trace, corner singularities at the
    # traction-free ends) approximates the consistent reaction to ~1 %
    assert abs(force[0] - reaction[0]) < 2e-2 * scale[0]
    assert abs(force[1] - reaction[1]) < 1e-8 * scale[1]
    # the pressure pushes the cover in: t_y ~ -p on roll B (normal ~ +y)
    k = np.argmax(r.p_wall)
    near = np.argmin(np.abs(x[..., 0] - r.x_p_max))
    assert t.reshape(-1, 2)[near, 1] == pytest.approx(-r.p_wall[k], rel=2e-2)
