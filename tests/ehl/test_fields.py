"""Solid fields of the cover (rollnip.ehl._fields, the cover VTU) and the interpolated extremes."""

from __future__ import annotations

import numpy as np
import pytest

from rollnip import InputError
from rollnip.cover import PronySeries
from rollnip.ehl import _fields as fl
from rollnip.ehl import solve_nip, trace_nip, trace_parameter
from rollnip.fem._element import NODE_COORDS, Q2, lagrange_1d, pressure_basis_physical

ES = 1e-4
#: the coarse mesh on the clamped X = 0.3 sector (the stations the sweep was measured on)
BASE = {"ratio": 0.3, "de": 1e-2, "thickness": 0.05, "mesh": (40, 2, 2), "extent": 0.3,
        "cover_ends": "clamped"}
#: gaps of the sweep (decreasing, from 4e-3); the largest pressure node of that mesh
#: moves to the next element end between -1.70e-3 and -1.75e-3; the last is the base case
SWEEP = (-1.6e-3, -1.65e-3, -1.7e-3, -1.75e-3, -1.8e-3, -1.85e-3, -2e-3)


@pytest.fixture(scope="module")
def sweep():
    """Viscoelastic base case of the paper (coarse) and gaps just above it."""
    return trace_nip([4e-3, *SWEEP], ES, **BASE).results[1:]


@pytest.fixture(scope="module")
def base(sweep):
    r = sweep[-1]
    assert r.h0 == -2e-3 and r.converged
    return r


def _fields(r):
    _, xc = r.problem.split(r.state)
    return fl.cover_fields(r.problem.cover, xc, r.material)


# ----------------------------------------------------------------- pure functions


def test_gauss_extrapolation_is_exact_for_biquadratic_fields():
    rng = np.random.default_rng(0)
    c = rng.standard_normal((3, 3))

    def f(p):
        return sum(c[i, j] * p[:, 0] ** i * p[:, 1] ** j for i in range(3) for j in range(3))
    pts = np.vstack([NODE_COORDS, rng.uniform(-1, 1, (5, 2))])
    vals = fl.from_gauss_points(f(Q2.points)[None, :], pts)
    assert np.allclose(vals[0], f(pts), rtol=0, atol=1e-13)


def test_stress_functions_match_the_constitutive_law_and_cell_data_has_one_field_per_mode():
    from rollnip.cover import christensen_stress

    rng = np.random.default_rng(1)
    F = np.eye(2) + 0.3 * rng.standard_normal((4, 9, 2, 2))
    d = np.linalg.det(F)
    F[..., 0, :] *= np.sign(d)[..., None]
    F /= np.sqrt(np.abs(d))[..., None, None]  # det F = 1
    assert np.allclose(np.linalg.det(F), 1.0)
    pi = rng.standard_normal((4, 9))
    h_loc = 0.1 * rng.standard_normal((4, 9, 2, 3))
    ang = rng.uniform(0, np.pi, (4, 9))
    Q = np.stack([np.stack([np.cos(ang), -np.sin(ang)], -1),
                  np.stack([np.sin(ang), np.cos(ang)], -1)], -2)
    H = fl.local_to_cartesian(h_loc, Q)
    assert np.allclose(H, np.swapaxes(H, -1, -2))
    assert np.allclose(np.swapaxes(Q[:, :, None], -1, -2) @ H @ Q[:, :, None],
                       np.stack([np.stack([h_loc[..., 0], h_loc[..., 1]], -1),
                                 np.stack([h_loc[..., 1], h_loc[..., 2]], -1)], -2))
    beta0, betas = 0.5, np.array([0.3, 0.2])
    sig = fl.cauchy_stress(F, pi, H, beta0, betas)
    ref = np.asarray(christensen_stress(F, pi, H, beta0, betas))
    assert np.allclose(sig[..., :2, :2], ref, atol=1e-12)
    assert np.allclose(sig[..., 2, 2], beta0 - pi, atol=1e-12)  # J = 1
    assert np.all(sig[..., :2, 2] == 0) and np.all(sig[..., 2, :2] == 0)
    w = rng.uniform(0.5, 1.0, (4, 9))
    fields = {"cauchy_stress": sig, "weights": w, "solid_pressure": pi,
              "green_lagrange_strain": fl.plane_strain_3x3(fl.green_lagrange_strain(F)),
              "history": fl.plane_strain_3x3(H)}
    cd = fl.cell_data(fields)
    assert sorted(cd) == ["cauchy_stress", "green_lagrange_strain", "history_mode_0",
                          "history_mode_1", "solid_pressure"]
    assert cd["cauchy_stress"].shape == (4, 9) and cd["solid_pressure"].shape == (4,)
    assert np.allclose(cd["history_mode_1"][2].reshape(3, 3),
                       np.einsum("q,qij->ij", w[2], fields["history"][2, :, 1]) / w[2].sum())


# ----------------------------------------------------------------- solved nips


def test_a_rigid_cover_is_unstrained_and_stress_free():
    r = solve_nip(2e-3, 0.0, cover="rigid", mesh="coarse")
    f = _fields(r)  # the cover unknowns move by the Newton solve's round-off only
    assert np.abs(f["green_lagrange_strain"]).max() < 1e-9  # measured 1.6e-11
    assert np.abs(f["cauchy_stress"]).max() < 1e-9
    assert np.allclose(f["solid_pressure"], r.material.beta0, atol=1e-9)


def test_strain_and_stress_grow_linearly_with_a_small_es():
    a, b = (_fields(solve_nip(2e-3, es, ratio=0.3, de=1e-2, mesh="coarse"))
            for es in (1e-8, 2e-8))
    for name in ("green_lagrange_strain", "cauchy_stress", "history"):
        ea, eb = a[name], b[name]
        assert 1e-6 < np.abs(ea).max() < 1e-4, name
        # measured 3.5e-4..5.3e-4, growing like Es (3.8e-3 at Es = 1e-7: the film changes)
        assert np.abs(eb - 2 * ea).max() < 2e-3 * np.abs(eb).max(), name


def test_cauchy_stress_is_the_cover_solvers_and_symmetric(base):
    f = _fields(base)
    P = base.problem
    _, xc = P.split(base.state)
    cres = P.cover.result(xc, base.newton)
    sig = f["cauchy_stress"]
    scale = np.abs(sig).max()
    assert scale > 1.0  # Es p_max ~ 1.4 (cover stress units)
    assert np.abs(sig[..., :2, :2] - cres.stress).max() < 1e-12 * scale
    assert np.abs(sig - np.swapaxes(sig, -1, -2)).max() < 1e-14 * scale
    u_e = P.cover.displacement(xc)[P.cover.mesh.elements]
    assert np.allclose(fl.deformation_gradient(u_e, P.cover.X), f["F"], rtol=0, atol=1e-13)
    m = base.material
    assert np.allclose(sig[..., 2, 2], m.beta0 / f["J"] - f["solid_pressure"], atol=1e-13)
    # the histories are the cover solver's (local components turned to Cartesian)
    Q = P.cover.Q[:, :, None]
    h = np.swapaxes(Q, -1, -2) @ f["history"][..., :2, :2] @ Q
    assert np.allclose(h[..., 0, 0], cres.history[..., 0], atol=1e-14)
    assert np.allclose(h[..., 0, 1], cres.history[..., 1], atol=1e-14)
    assert np.allclose(h[..., 1, 1], cres.history[..., 2], atol=1e-14)


def test_incompressibility_holds_weakly_and_det_of_2e_plus_i_is_det_f_squared(base):
    f = _fields(base)
    E = f["green_lagrange_strain"]
    C = 2 * E + np.eye(3)
    assert np.allclose(np.linalg.det(C), f["J"] ** 2, rtol=0, atol=1e-13)
    assert np.abs(E).max() > 0.2  # a large deformation (max strain ~0.34)
    # P1 moments of J - 1 vanish (the discrete incompressibility rows)
    P = base.problem
    psi = pressure_basis_physical(f["points"], P.cover.X)  # (ne, 9, 3)
    moments = np.einsum("eq,eq,eqm->em", f["weights"], f["J"] - 1, psi)
    assert np.abs(moments).max() < 1e-9 * f["weights"].sum(axis=1).max()
    assert np.abs(fl.element_mean(f["J"], f["weights"]) - 1).max() < 1e-9
    # pointwise only to the discretisation error (coarse: measured 0.13 in det C)
    assert np.abs(np.linalg.det(C) - 1).max() < 0.2


def test_surface_stress_of_the_cover_carries_es_times_the_liquid_load(base):
    P = base.problem
    f = _fields(base)
    t = fl.cover_surface_traction(P.cover, f)  # P N per reference length
    lam = base.es * base.traction  # the coupled load: Es times the multiplier
    nip = np.abs(lam[:, 1]) > 0.3 * np.abs(lam[:, 1]).max()
    assert nip.sum() > 10
    assert np.abs(t - lam)[nip].max() < 0.02 * np.abs(lam[:, 1]).max()  # measured 0.6%
    # normal Cauchy stress at the surface ~ -Es p (p on roll A, across the film)
    cm = P.cover.mesh
    se = cm.surface_elements
    sig = fl.from_gauss_points(f["cauchy_stress"][se][..., :2, :2], NODE_COORDS[6:9])
    _, xc = P.split(base.state)
    xt = (cm.nodes + P.cover.displacement(xc))[cm.elements[se]][:, 6:9]
    tan = np.einsum("ga,eai->egi", lagrange_1d(np.array([-1.0, 0.0, 1.0]))[1], xt)
    n = np.stack([-tan[..., 1], tan[..., 0]], -1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    snn = np.einsum("egi,egij,egj->eg", n, sig, n)
    idx = 2 * np.arange(cm.n_t)[:, None] + np.arange(3)
    s = np.zeros(2 * cm.n_t + 1)
    np.add.at(s, idx, snn)
    s /= np.bincount(idx.ravel())
    p = base.es * base.pressure
    nip = p > 0.3 * p.max()
    assert np.abs(s + p)[nip].max() < 0.02 * p.max()  # measured 0.5%


def test_cover_vtu_carries_the_solid_fields(base, tmp_path):
    meshio = pytest.importorskip("meshio")
    f_l, f_c = base.write_vtu(str(tmp_path / "nip"))
    cov = meshio.read(f_c)
    P = base.problem
    ne, nn = P.cover.mesh.n_elements, P.cover.mesh.n_nodes
    assert cov.points.shape == (nn, 3)
    assert cov.point_data["displacement"].shape == (nn, 3)
    shapes = {k: v[0].shape for k, v in cov.cell_data.items()}
    assert shapes == {"cauchy_stress": (ne, 9), "green_lagrange_strain": (ne, 9),
                      "history_mode_0": (ne, 9), "solid_pressure": (ne,)}
    ref = fl.cell_data(_fields(base))
    for k, v in ref.items():
        assert np.allclose(cov.cell_data[k][0], v, rtol=1e-12, atol=1e-14), k
    s = cov.cell_data["cauchy_stress"][0].reshape(ne, 3, 3)
    assert np.allclose(s, np.swapaxes(s, -1, -2), atol=1e-14)
    assert np.abs(cov.cell_data["history_mode_0"][0]).max() > 1e-3  # De = 1e-2: relaxing
    liq = meshio.read(f_l)
    assert {"velocity", "pressure"} <= set(liq.point_data)


def test_vtu_of_a_parameter_trace_result_uses_that_results_material(base, tmp_path):
    meshio = pytest.importorskip("meshio")
    r = trace_parameter(base, "de", [1.0]).results[-1]
    assert r.problem is base.problem and r.problem.cover.material != r.material  # restored
    _, f_c = r.write_vtu(str(tmp_path / "de1"))
    h = meshio.read(f_c).cell_data["history_mode_0"][0]
    assert np.allclose(h, fl.cell_data(_fields(r))["history_mode_0"], rtol=1e-12, atol=1e-14)
    _, xc = r.problem.split(r.state)
    wrong = fl.cell_data(fl.cover_fields(r.problem.cover, xc))["history_mode_0"]
    assert np.abs(h - wrong).max() > 1e-2 * np.abs(h).max()
    with pytest.raises(InputError, match="mode"):  # a material of another mode count
        r.problem.cover.quadrature_fields(xc, PronySeries(0.5, (0.25, 0.25), (1.0, 10.0)))


# ----------------------------------------------------------------- extremes between nodes


def _snapped(r):
    return r.x[int(np.argmax(r.pressure))]


def test_x_p_max_lies_between_nodes_and_moves_smoothly_with_h0(sweep):
    h0 = np.array([r.h0 for r in sweep[:-1]])  # uniform steps of 5e-5
    x = np.array([r.x_p_max for r in sweep[:-1]])
    xs = np.array([_snapped(r) for r in sweep[:-1]])
    for r in sweep:
        k = int(np.argmax(r.pressure))
        assert abs(r.x_p_max - r.x[k]) > 1e-3  # measured 3.2e-3..3.8e-3 (node spacing 3.9e-3)
        assert r.x[k - 2] < r.x_p_max < r.x[k + 2]
        assert r.p_max >= r.pressure.max()
    d_snap = np.diff(xs) / np.diff(h0)
    d = np.diff(x) / np.diff(h0)
    spacing = np.diff(sweep[0].x).min()
    assert np.abs(d_snap).max() * 5e-5 > 0.5 * spacing  # the node snapped to jumps
    assert np.abs(d).max() < 5.0  # measured 1.2-1.6 (the jump: 153)
    assert np.abs(np.diff(d)).max() < 0.2  # measured < 0.05


def test_h_min_is_the_minimum_of_the_piecewise_quadratic_film(sweep):
    N = lagrange_1d(np.linspace(-1, 1, 2001))[0]
    for r in sweep:
        assert r.h_min <= r.film.min()
        # the element quadratics through their own three nodes, sampled (in xi)
        e = 2 * np.arange((r.x.size - 1) // 2)[:, None] + np.arange(3)
        xq = np.einsum("ga,ea->eg", N, r.x[e])
        hq = np.einsum("ga,ea->eg", N, r.film[e])
        j = np.unravel_index(np.argmin(hq), hq.shape)
        # the same minimum up to the parabola in x instead of xi (measured 1.6e-3)
        assert abs(r.h_min / hq.min() - 1) < 3e-3
        assert abs(r.x_h_min - xq[j]) < 1e-3  # measured 5e-4 (element length ~0.013)
