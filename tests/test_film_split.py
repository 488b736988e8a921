"""The lubrication models' film-splitting outlet (rollnip.lubrication._outlet): Reynolds'
separation condition p = dp/dx = 0 at an unknown meniscus, films on both rolls.

Exact solution checked: rigid rolls, where the separation point and the flux follow from
one quadrature (q = U h(x_m), int_{-X}^{x_m} (U/h^2 - q/h^3) dx = 0), and the classical
q = 1.2257 (2 H0) U of forward roll coating as the inlet recedes.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from fd_helpers import central_difference_jacobian
from scipy.integrate import IntegrationWarning, quad
from scipy.optimize import brentq

import rollnip
from rollnip import InputError, NipParameters
from rollnip.lubrication import (
    LubricationOptions,
    LubricationProblem,
    films,
    solve_lubrication,
    solve_state,
    trace_lubrication,
)

SPLIT = LubricationOptions(outlet="film-split")


def _separation_quadrature(h0: float, extent: float, speed_ratio: float = 1.0
                           ) -> tuple[float, float]:
    """(q, x_m) of rigid rolls with the parabolic gap h = 2 H0 + x^2, by quadrature."""
    u = 0.5 * (1.0 + speed_ratio)

    def h(x: float) -> float:
        return 2.0 * h0 + x * x

    def pressure_at_separation(x_m: float) -> float:
        q = u * h(x_m)
        return quad(lambda x: u / h(x) ** 2 - q / h(x) ** 3, -extent, x_m,
                    epsabs=0.0, epsrel=1e-13, limit=200)[0]

    with warnings.catch_warnings():  # quad's round-off note at 1e-13
        warnings.simplefilter("ignore", IntegrationWarning)
        x_m = brentq(pressure_at_separation, 1e-3 * math.sqrt(h0), 3.0 * math.sqrt(h0),
                     xtol=1e-16)
    return u * h(x_m), x_m


def _rigid(h0: float, n_cells: int = 400, speed_ratio: float = 1.0, extent: float = 0.25):
    opts = LubricationOptions(n_cells=n_cells, outlet="film-split", gap_shape="parabola")
    prm = NipParameters(h0=h0, es=0.0, extent=extent, speed_ratio=speed_ratio)
    prob = LubricationProblem("rigid", extent, opts, scale_h0=h0)
    res = solve_state(prob, prm, prob.rigid_state(prm))
    assert res.converged
    return prob, prm, res, prob.result(res.x, prm, res)


@pytest.mark.parametrize("speed_ratio", [1.0, 0.5, 2.0])
def test_rigid_rolls_match_the_separation_quadrature(speed_ratio):
    q, x_m = _separation_quadrature(1e-3, 0.25, speed_ratio)
    _, _, _, r = _rigid(1e-3, speed_ratio=speed_ratio)
    assert 2.0 * r.q_star == pytest.approx(q, rel=1e-12)  # measured 3e-16
    assert r.x_meniscus == pytest.approx(x_m, rel=1e-10)


def test_rigid_rolls_give_the_classical_forward_roll_coating_flux():
    # q / (2 H0 U) = 1.2257 and x_m = 0.4751 sqrt(2 H0 R) as the inlet recedes
    _, _, _, r = _rigid(1e-5, extent=0.25)
    assert 2.0 * r.q_star / 2e-5 == pytest.approx(1.225748, abs=2e-5)
    assert r.x_meniscus / math.sqrt(2e-5) == pytest.approx(0.475130, abs=2e-5)
    # against the submerged nip (4/3 far from the ends): the meniscus meters less
    sub = solve_lubrication(NipParameters(h0=1e-5, es=0.0), "rigid",
                            LubricationOptions(gap_shape="parabola"))
    assert 2.0 * sub.q_star / 2e-5 == pytest.approx(4.0 / 3.0, rel=1e-3)


def test_the_equations_are_continuous_as_the_meniscus_crosses_a_node():
    prob, prm, res, _ = _rigid(1e-3, n_cells=40)
    y = res.x.copy()
    x = prob.x
    k = int(np.searchsorted(x, y[-1]))
    for node in (x[k - 1], x[k]):
        below, above = y.copy(), y.copy()
        below[-1], above[-1] = node * (1 - 1e-13), node * (1 + 1e-13)
        jump = np.abs(prob.residual(above, prm) - prob.residual(below, prm)).max()
        assert jump < 1e-9 * np.abs(prob.residual(y + 1e-3 * np.abs(y), prm)).max()


@pytest.mark.parametrize("cover, h0, es, ca, speed_ratio", [
    ("rigid", 1e-3, 0.0, math.inf, 1.0), ("spring", 1e-3, 1e-6, math.inf, 1.0),
    ("sls", -2e-3, 1e-6, math.inf, 1.0), ("spring", -2e-3, 1e-5, math.inf, 1.0),
    # the meniscus at finite Ca (Ruschak's, with the Landau-Levich films)
    ("rigid", 1e-3, 0.0, 0.2, 1.5), ("spring", 1e-3, 1e-6, 0.2, 1.5),
    ("sls", -2e-3, 1e-6, 0.2, 1.5)])
def test_jacobian_matches_central_differences(cover, h0, es, ca, speed_ratio):
    opts = LubricationOptions(n_cells=60, outlet="film-split")
    prm = NipParameters(h0=h0, es=es, ca=ca, speed_ratio=speed_ratio)
    r = solve_lubrication(prm, cover, opts)
    prob = LubricationProblem.for_nip(prm, cover, opts)
    y = r.state * (1.0 + 1e-3 * np.sin(np.arange(r.state.size)))  # off the solution
    J = prob.jacobian(y, prm).toarray()
    Jfd = central_difference_jacobian(lambda v: prob.residual(v, prm), y, rel_step=1e-7)
    assert np.abs(J - Jfd).max() < 1e-6 * np.abs(J).max()
    eps = 1e-9
    dfd = (prob.residual(y, prm.replace(h0=h0 + eps))
           - prob.residual(y, prm.replace(h0=h0 - eps))) / (2 * eps)
    dh0 = prob.d_residual_d_h0(y, prm)
    assert np.abs(dh0 - dfd).max() < 1e-6 * np.abs(dfd).max()


def test_newton_converges_quadratically():
    _, _, res, _ = _rigid(1e-3)
    r = np.asarray(res.residual_norms)
    assert res.iterations <= 5
    assert r[-1] < 1e-12 * r[0]
    # each error at least squares the last once in the quadratic range
    rate = np.log(r[2:] / r[0]) / np.log(r[1:-1] / r[0])
    assert np.all(rate[r[1:-1] < 1e-2 * r[0]] > 1.8), r


def test_mass_balance_and_the_film_split():
    for s in (0.5, 1.0, 2.0):
        _, _, _, r = _rigid(1e-3, speed_ratio=s)
        assert s * r.film_a + r.film_b == pytest.approx(2.0 * r.q_star, rel=1e-14)
        assert r.film_a / r.film_b == pytest.approx(s**0.65, rel=1e-14)
    _, _, _, r = _rigid(1e-3, speed_ratio=1.0)
    assert r.film_a == r.film_b
    assert films(1.0, 1.0) == (0.5, 0.5)


def test_deformable_covers_converge_at_second_order_in_the_grid():
    prm = NipParameters(h0=1e-3, es=1e-6)
    q = [solve_lubrication(prm, "spring", LubricationOptions(n_cells=n, outlet="film-split"))
         .q_star for n in (100, 200, 400, 800)]
    d = np.abs(np.diff(q))
    orders = np.log2(d[:-1] / d[1:])
    assert np.all((orders > 1.7) & (orders < 2.5)), orders


def test_interference_films_hardly_depend_on_the_gap():
    # a soft cover meters the film in the inlet: pressing the rolls together changes
    # the film far less than opening a rigid gap does (Carvalho & Scriven's trend)
    branch = trace_lubrication(NipParameters(h0=1e-3, es=1e-6), "sls", "h0",
                               [0.0, -1e-3, -2e-3], options=SPLIT, raise_on_failure=True)
    film = np.array([r.film_a for r in branch.results])
    h0 = np.array([r.params.h0 for r in branch.results])
    slope = np.diff(film) / np.diff(h0)
    assert np.all(slope > 0)
    assert slope[-1] < 0.3 * 1.2257  # rigid rolls: d(film)/d(H0) = 1.2257
    # and at interference the outlet hardly changes the flux (the inlet meters it)
    sub = solve_lubrication(NipParameters(h0=-2e-3, es=1e-6), "sls")
    assert branch.results[-1].q_star == pytest.approx(sub.q_star, rel=1e-6)


def test_the_case_interface_reports_the_films_in_si():
    case = rollnip.Case.from_si(cover="spring", viscosity=0.1, speed_b=1.0, radius_b=0.1,
                                gap=1e-4, spring_stiffness=1e12, cover_thickness=0.005,
                                numerics={"outlet": "film-split"})
    res = rollnip.solve(case)
    s = res.summary()
    assert s["outlet"] == "film-split" and s["x_meniscus"] > 0
    si = s["si"]
    assert si["film_a"] == pytest.approx(res.extras["film_a"] * 0.1, rel=1e-12)
    assert si["film_a"] + si["film_b"] == pytest.approx(si["flow_rate"] / 1.0, rel=1e-12)
    submerged = rollnip.solve(case.replace(numerics={}))
    assert submerged.summary()["outlet"] == "submerged" and submerged.extras["film_a"] is None


def test_bad_outlets_are_refused_naming_the_parameter():
    with pytest.raises(InputError) as info:
        rollnip.Case(cover="layer", numerics={"outlet": "film-split"})
    assert info.value.parameter == "outlet"
    with pytest.raises(InputError) as info:
        rollnip.Case(numerics={"outlet": "meniscus"})
    assert info.value.parameter == "numerics.outlet"
    with pytest.raises(InputError) as info:
        rollnip.Case(model="fem", numerics={"outlet": "film-split"})
    assert info.value.parameter == "ca"


def test_the_command_line_solves_and_sweeps_the_film_split(tmp_path, capsys):
    import csv
    import json

    from cli_helpers import run

    code, out, err = run(["solve", "--cover", "rigid", "--h0", "1e-3", "--outlet",
                          "film-split", "--speed-ratio", "2", "--json"], capsys)
    assert code == 0, err
    s = json.loads(out)
    assert s["outlet"] == "film-split"
    assert 2.0 * s["film_a"] + s["film_b"] == pytest.approx(2.0 * s["q_star"], rel=1e-14)
    code, out, err = run(["sweep", "--cover", "sls", "--es", "1e-6", "--h0", "1e-3:-2e-3:4",
                          "--outlet", "film-split", "--engine", "serial", "--no-progress",
                          "--out", str(tmp_path / "study")], capsys)
    assert code == 0, err
    rows = list(csv.DictReader((tmp_path / "study" / "sweep.csv").open()))
    assert len(rows) == 4 and all(float(r["film_a"]) > 0 for r in rows)
    assert float(rows[0]["film_a"]) > float(rows[-1]["film_a"])  # thinner as pressed
    code, out, err = run(["solve", "--model", "fem", "--outlet", "film-split"], capsys)
    assert code == 2 and err.count("\n") == 1 and "ca" in err


def test_no_sub_ambient_loop_is_reported_and_a_meniscus_at_the_domain_end_names_extent():
    # Reynolds' condition: p >= 0 up to the meniscus, so p_min = 0 there (the parabola
    # through the nodes around the meniscus dips to -0.05 at S = 2: not reported)
    r = rollnip.solve(rollnip.Case(cover="spring", h0=1e-3, speed_ratio=2.0,
                                   numerics={"outlet": "film-split"}))
    assert (r.extras["p_min"], r.extras["x_p_min"]) == (0.0, r.extras["x_meniscus"])
    sub = rollnip.solve(rollnip.Case(cover="spring", h0=1e-3, speed_ratio=2.0))
    assert sub.extras["p_min"] < 0.0 < sub.extras["x_p_min"]  # the submerged loop
    with pytest.raises(InputError) as info:
        rollnip.solve(rollnip.Case(cover="spring", h0=1e-3, extent=0.1,
                                   numerics={"outlet": "film-split"}))
    assert info.value.parameter == "extent"


# ------------------------------------------------------------- the meniscus at finite Ca
def _meniscus_quadrature(h0: float, ca: float, extent: float = 0.25) -> tuple[float, float]:
    """(q, x_m) of rigid rolls (parabolic gap, S = 1) with Ruschak's meniscus and the
    Landau-Levich films, by quadrature: q = K h(x_m), p(x_m) = -P / h(x_m)."""
    from rollnip.lubrication._outlet import meniscus_model

    k, pp, _, _ = meniscus_model(ca, 1.0)

    def h(x: float) -> float:
        return 2.0 * h0 + x * x

    def residual(x_m: float) -> float:
        q = k * h(x_m)
        p = 12.0 * quad(lambda x: 1.0 / h(x) ** 2 - q / h(x) ** 3, -extent, x_m,
                        epsabs=0.0, epsrel=1e-13, limit=200)[0]
        return p + pp / h(x_m)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IntegrationWarning)
        x_m = brentq(residual, 0.3 * math.sqrt(h0), 8.0 * math.sqrt(h0), xtol=1e-16)
    return k * h(x_m), x_m


@pytest.mark.parametrize("ca", [0.03, 0.3])
def test_a_finite_ca_meniscus_matches_its_quadrature(ca):
    """Rigid rolls with the capillary meniscus: q and x_m as one quadrature gives them;
    the profile is ambient beyond the meniscus and p_min is the meniscus' -P/h_m."""
    opts = LubricationOptions(n_cells=800, outlet="film-split", gap_shape="parabola")
    prm = NipParameters(h0=1e-3, es=0.0, ca=ca)
    r = solve_lubrication(prm, "rigid", opts)
    q, x_m = _meniscus_quadrature(1e-3, ca)
    assert 2.0 * r.q_star == pytest.approx(q, rel=1e-6)
    assert r.x_meniscus == pytest.approx(x_m, rel=1e-5)
    assert np.all(r.p[r.x > r.x_meniscus] == 0.0) and r.p_min < 0.0
    assert r.film_a + r.film_b == pytest.approx(2.0 * r.q_star, rel=1e-13)


def test_a_stiff_spring_at_finite_ca_is_rigid_and_a_soft_cover_is_inlet_metered():
    """Es -> 0: the spring cover's finite-Ca film split tends to the rigid rolls'; the
    cover carries ambient pressure beyond the meniscus; a soft sls cover at an
    interference hardly feels Ca (its inlet meters the film)."""
    split = {"outlet": "film-split"}
    rigid = rollnip.solve(rollnip.Case(cover="rigid", h0=1e-3, ca=0.1, numerics=split))
    stiff = rollnip.solve(rollnip.Case(cover="spring", h0=1e-3, es=1e-12, ca=0.1,
                                       numerics=split))
    assert stiff.q_star == pytest.approx(rigid.q_star, rel=1e-6)
    beyond = stiff.x > stiff.extras["x_meniscus"]
    assert np.all(stiff.p[beyond] == 0.0) and np.all(stiff.deflection[beyond] == 0.0)
    soft = [rollnip.solve(rollnip.Case(cover="sls", h0=-2e-3, es=1e-6, ca=ca,
                                       numerics=split)).q_star for ca in (0.1, 10.0)]
    inf = rollnip.solve(rollnip.Case(cover="sls", h0=-2e-3, es=1e-6, numerics=split)).q_star
    assert soft[0] == pytest.approx(inf, rel=1e-3) and soft[1] == pytest.approx(inf, rel=1e-3)


def test_the_finite_ca_meniscus_approaches_the_2d_free_surface_at_small_ca():
    """The lubrication meniscus against the 2D free surface (rigid rolls, H0/R = 1e-3,
    S = 1): the flux within 0.5% at Ca = 0.03 and 0.1 and 3% at Ca = 1 (measured 0.19%,
    0.05%, 2.1%), the sub-ambient pressure within 5% at Ca <= 0.1."""
    for ca, tol in ((0.03, 5e-3), (0.1, 5e-3), (1.0, 3e-2)):
        lub = rollnip.solve(rollnip.Case(cover="rigid", h0=1e-3, ca=ca, extent=0.45,
                                         numerics={"outlet": "film-split"}))
        fem = rollnip.solve(rollnip.Case(model="fem", cover="rigid", h0=1e-3, ca=ca,
                                         numerics={"outlet": "film-split",
                                                   "mesh": "coarse"}))
        assert lub.q_star == pytest.approx(fem.q_star, rel=tol), ca
        if ca <= 0.1:
            assert lub.extras["p_min"] == pytest.approx(fem.extras["p_min"], rel=5e-2)


def test_a_finite_ca_is_refused_where_the_lubrication_meniscus_does_not_apply():
    for kwargs in ({"cover": "sls", "ca": 0.1},
                   {"cover": "rigid", "h0": 1e-3, "ca": 0.1}):
        with pytest.raises(InputError) as info:
            rollnip.Case(**kwargs)
        assert info.value.parameter == "ca"


def test_a_trace_in_ca_lands_on_the_lone_solves():
    case = rollnip.Case(cover="rigid", h0=1e-3, ca=1.0, numerics={"outlet": "film-split"})
    tr = rollnip.trace(case, "ca", [1.0, 0.1, 0.01])
    assert tr.completed
    for r in tr.results:
        alone = rollnip.solve(case.replace(ca=r.case.ca))
        assert r.q_star == pytest.approx(alone.q_star, rel=1e-10)
    q = [r.q_star for r in tr.results]
    assert q[0] < q[1] < q[2]  # more surface tension, more flux
