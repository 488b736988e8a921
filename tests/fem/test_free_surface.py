"""The 2D film-splitting meniscus between rigid rolls (rollnip.fem._film_split).

Exact properties checked: the capillary load on a circle is the Laplace pressure, the
Jacobian (free-surface shape terms included) equals central differences, Newton
converges quadratically, symmetric rolls give equal films, the discrete mass balance
is exact, the films and the meniscus converge with the mesh; literature: the film
split S^0.65 of Coyle, Macosko & Scriven (1986) within 5% at S = 0.5 and 2; the
lubrication model it refines: Reynolds' separation condition, which the 2D flux
exceeds by a few per cent at large Ca.
"""

from __future__ import annotations

import numpy as np
import pytest
from fd_helpers import central_difference_jacobian

from rollnip.fem._film_split import (
    FilmSplitProblem,
    Meniscus,
    _capillary,
    film_split_mesh,
    reynolds_guess,
    solve_film_split_fem,
)
from rollnip.numerics.newton import NewtonOptions

H0 = 1e-3


@pytest.fixture(scope="module")
def base() -> object:
    """The symmetric base case, Ca = 1, default mesh."""
    return solve_film_split_fem(H0, 1.0)


def _circle_edges(n: int, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """A circle as n Q2 edges: nodes (n, 3, 2) on the circle, counter-clockwise."""
    t = np.linspace(0.0, 2 * np.pi, 2 * n + 1)
    pts = radius * np.column_stack([np.cos(t), np.sin(t)])
    edges = np.stack([pts[2 * k: 2 * k + 3] for k in range(n)])
    return edges, t


def test_capillary_load_on_a_circle_is_the_laplace_pressure():
    """(1/Ca) int t . dw/ds ds on a circle of radius a equals the load of the pressure
    jump 1/(Ca a) (liquid inside): sum_e cap_a = (1/(Ca a)) int N_a n ds, to the
    discretisation error of the circle, which falls at a fitted order of 2 (measured:
    7.7e-3, 1.9e-3, 4.8e-4 of the largest nodal load on 8, 16, 32 edges)."""
    a, inv_ca = 0.3, 2.0
    errors = []
    for n in (8, 16, 32):
        edges, _ = _circle_edges(n, a)
        caps = []
        loads = []
        for xe in edges:
            cap = _capillary(np.ones(3), np.zeros((3, 2)), xe, inv_ca)
            caps.append(np.asarray(cap))
            # the pressure's load: int N_a n ds, n the outward normal (5-point Gauss)
            s, w = np.polynomial.legendre.leggauss(5)
            val = np.stack([0.5 * s * (s - 1), 1 - s * s, 0.5 * s * (s + 1)], axis=-1)
            der = np.stack([s - 0.5, -2 * s, s + 0.5], axis=-1)
            tang = der @ xe
            normal = np.column_stack([tang[:, 1], -tang[:, 0]])  # outward, ccw circle
            loads.append(inv_ca / a * np.einsum("q,qa,qi->ai", w, val, normal))
        nodes = (2 * np.arange(n)[:, None] + np.arange(3)[None, :]) % (2 * n)
        caps_n = np.zeros((2 * n, 2))
        loads_n = np.zeros((2 * n, 2))
        np.add.at(caps_n, nodes, np.stack(caps))
        np.add.at(loads_n, nodes, np.stack(loads))
        assert np.allclose(caps_n.sum(axis=0), 0.0, atol=1e-12)  # a closed surface
        errors.append(np.abs(caps_n - loads_n).max() / np.abs(loads_n).max())
    order = np.polyfit(np.log([8, 16, 32]), np.log(errors), 1)[0]
    assert errors[-1] < 1e-3 and order < -1.9, (errors, order)


def test_jacobian_matches_central_differences():
    """Every column of the exact Jacobian (the spine lengths' shape terms included)
    against central differences, at a state with flow and a curved surface."""
    guess = reynolds_guess(H0, 1.5)
    mesh, h = film_split_mesh(H0, guess, mesh=(3, 1, 2, 1))
    prob = FilmSplitProblem(mesh, 1.5, 0.7, re=5.0)
    rng = np.random.default_rng(3)
    y = prob.initial_state(h)
    free = np.ones(prob.n_dofs, dtype=bool)
    free[prob.prescribed] = False
    free[prob.height_dofs] = False
    y[free] = rng.standard_normal(int(free.sum()))
    y[prob.height_dofs] *= 1.0 + 0.05 * rng.standard_normal(mesh.n_spines)
    exact = prob.jacobian(y).toarray()
    fd = central_difference_jacobian(prob.residual, y, rel_step=1e-6, floor=1e-3)
    assert np.abs(exact - fd).max() < 1e-6 * np.abs(exact).max()


def test_newton_converges_quadratically(base):
    # full Newton (the default takes chord steps) from the films-and-half-circle shape of
    # the base case's meniscus, on its mesh
    guess = Meniscus(base.x_meniscus, base.thickness_a, base.thickness_b)
    res = solve_film_split_fem(H0, 1.0, guess=guess, remesh=0, options=NewtonOptions())
    norms = np.asarray(res.newton.residual_norms)
    assert res.converged and norms[-1] < 1e-9
    # the steps from r < 1 that end above round-off (~1e-12 here): r_{k+1} <= C r_k^2
    # with one C for all of them (measured 0.07-0.43 over 0.65 -> 0.14 -> 1.3e-3 -> 7.8e-7)
    k = [i for i in range(norms.size - 1) if norms[i] < 1.0 and norms[i + 1] > 1e-11]
    assert len(k) >= 2, norms
    c = norms[1:][k] / norms[:-1][k] ** 2
    assert c.max() < 3.0 and c.max() / c.min() < 10.0, (norms, c)


def test_symmetric_rolls_give_equal_films(base):
    assert abs(base.film_a / base.film_b - 1.0) < 1e-8
    assert abs(base.thickness_a - base.thickness_b) < 1e-8 * base.thickness_a
    # the meniscus sits downstream of Reynolds' separation and below ambient pressure
    assert base.x_meniscus > 0.4751 * np.sqrt(2 * H0)
    assert base.p_min < 0.0 and base.x_p_min < base.x_meniscus


@pytest.mark.parametrize("speed_ratio", [0.5, 2.0])
def test_film_split_follows_coyle_macosko_scriven_power_law(speed_ratio):
    """h_A / h_B = S^0.65 (Coyle et al. 1986, H0/R < 1e-3, Ca > 0.1) within 5%, and
    the mass balance V_A film_a + V_B film_b = Q to solver precision (the films from
    the outflow spines, Q from the inlet section)."""
    r = solve_film_split_fem(H0, 1.0, speed_ratio=speed_ratio)
    ratio = r.film_a / r.film_b
    assert abs(ratio / speed_ratio**0.65 - 1.0) < 0.05, ratio
    assert abs(r.mass_balance) < 1e-12 * r.flux


def test_films_and_meniscus_converge_with_the_mesh(base):
    """Three meshes on one geometry (built around the same meniscus): successive
    differences of film_a and x_meniscus fall at a fitted order >= 1.5."""
    guess = Meniscus(base.x_meniscus, base.thickness_a, base.thickness_b, base.surface)
    out = [solve_film_split_fem(H0, 1.0, mesh=m, guess=guess, remesh=0)
           for m in ((20, 3, 10, 3), (40, 6, 20, 6), (80, 12, 40, 12))]
    for name in ("film_a", "x_meniscus"):
        v = np.array([getattr(r, name) for r in out])
        d1, d2 = abs(v[1] - v[0]), abs(v[2] - v[1])
        assert np.log2(d1 / d2) > 1.5, (name, v)
        assert d2 < 5e-3 * abs(v[2]), (name, v)


def test_large_capillary_numbers_approach_reynolds_separation_from_above():
    """The flux falls with Ca to a limit a few per cent above Reynolds' separation
    condition q = 1.2257 (2 H0) (lubrication's Ca -> inf film split)."""
    lam = [solve_film_split_fem(H0, ca, mesh="coarse").flux / (2 * H0) for ca in (0.3, 3, 30)]
    assert lam[0] > lam[1] > lam[2] > 1.2257
    assert lam[2] / 1.2257 - 1.0 < 0.06


def test_bad_inputs_name_the_parameter():
    from rollnip import InputError

    with pytest.raises(InputError, match="ca"):
        solve_film_split_fem(H0, 0.0)
    with pytest.raises(InputError, match="h0"):
        solve_film_split_fem(-1e-3, 1.0)
    with pytest.raises(InputError, match="mesh"):
        solve_film_split_fem(H0, 1.0, mesh="huge")


def test_the_case_interface_solves_traces_and_reports_si():
    """rollnip.solve / trace of the 2D film split, the SI surface tension giving Ca."""
    import rollnip

    case = rollnip.Case.from_si(model="fem", cover="rigid", viscosity=0.1, speed_b=1.0,
                                radius_b=0.1, gap=2e-4, cover_thickness=0.005,
                                surface_tension=0.05,
                                numerics={"outlet": "film-split", "mesh": "coarse"})
    assert case.ca == pytest.approx(2.0)  # mu V / sigma
    res = rollnip.solve(case)
    s = res.summary()
    assert s["outlet"] == "film-split" and s["p_min"] < 0.0 < s["x_meniscus"]
    assert s["linear_solver"] == "superlu"  # the film split's own, whatever the default
    assert s["si"]["film_a"] == pytest.approx(res.extras["film_a"] * 0.1, rel=1e-12)
    assert s["film_a"] + s["film_b"] == pytest.approx(2 * s["q_star"], rel=1e-10)
    tr = rollnip.trace(case, "ca", [2.0, 1.0])
    assert tr.completed and [r.case.ca for r in tr.results] == [2.0, 1.0]
    films = [r.extras["film_a"] for r in tr.results]
    assert films[1] > films[0]  # more surface tension, a thicker film


@pytest.mark.parametrize(("kwargs", "parameter"), [
    ({"model": "fem", "cover": "rigid", "h0": 1e-3, "numerics": {"outlet": "film-split"}},
     "ca"),
    ({"model": "fem", "cover": "rigid", "h0": 1e-3, "ca": 1.0}, "ca"),
    ({"model": "fem", "cover": "rigid", "ca": 1.0, "h0": -2e-3,
      "numerics": {"outlet": "film-split"}}, "h0"),
    ({"model": "fem", "cover": "elastic", "ca": 1.0, "h0": -2e-3, "es": 0.0,
      "numerics": {"outlet": "film-split"}}, "es"),
    ({"model": "fem", "cover": "viscoelastic", "h0": 1e-3,
      "numerics": {"outlet": "film-split"}}, "ca"),
    ({"model": "fem", "cover": "rigid", "h0": 1e-3, "ca": 1.0, "radius_ratio": 2.0,
      "numerics": {"outlet": "film-split"}}, "radius_ratio"),
    ({"cover": "spring", "ca": 1.0}, "ca"),
    ({"model": "fem", "cover": "rigid", "h0": 1e-3, "ca": 0.0}, "ca"),
])
def test_a_case_the_film_split_cannot_take_is_refused_naming_the_parameter(kwargs, parameter):
    import rollnip

    with pytest.raises(rollnip.InputError) as info:
        rollnip.Case(**kwargs)
    assert info.value.parameter == parameter


def test_the_command_line_solves_the_2d_film_split(capsys):
    import json

    from cli_helpers import run

    code, out, err = run(["solve", "--model", "fem", "--cover", "rigid", "--h0", "1e-3",
                          "--outlet", "film-split", "--ca", "1", "--mesh", "coarse",
                          "--json"], capsys)
    assert code == 0, err
    s = json.loads(out)
    assert s["outlet"] == "film-split" and s["groups"]["ca"] == 1.0
    code, out, err = run(["solve", "--model", "fem", "--cover", "rigid", "--h0", "1e-3",
                          "--ca", "1"], capsys)
    assert code == 2 and err.count("\n") == 1 and "ca" in err


def test_a_film_split_sweep_goes_on_past_a_failed_point(tmp_path, monkeypatch):
    """The film split solves a branch point by point: a point that fails is stored as
    failed and the next one is still solved; the result does not depend on the order."""
    import rollnip
    import rollnip.fem
    from rollnip import ConvergenceError
    from rollnip.studies import StudySpec, run_study

    solve = rollnip.fem.solve_film_split_fem

    def failing_at_2e_3(h0, ca, **kw):
        if h0 == 2e-3:
            raise ConvergenceError("a failure made by the test")
        return solve(h0, ca, **kw)

    monkeypatch.setattr(rollnip.fem, "solve_film_split_fem", failing_at_2e_3)
    base = rollnip.Case(model="fem", cover="rigid", h0=1e-3, ca=1.0,
                        numerics={"outlet": "film-split", "mesh": "coarse"})
    spec = StudySpec(cover="rigid", grid={"h0": [4e-3, 2e-3, 1e-3]}, base=base.params,
                     model="fem", numerics=dict(base.numerics))
    from rollnip.studies import StudyStore

    res = run_study(spec, tmp_path / "study", engine="serial", progress=False, plot=False)
    assert res.done == 2 and list(res.failures) == [1], res.failures
    assert "made by the test" in res.failures[1]
    alone = rollnip.solve(base)
    reached = StudyStore(tmp_path / "study").read_point(2, arrays=False)
    assert reached["x_meniscus"] == pytest.approx(alone.extras["x_meniscus"], rel=1e-5)


def test_the_result_does_not_depend_on_the_way_there():
    """A trace up in H0 and a lone solve give the same meniscus: every mesh is rebuilt
    around its own solution (measured: 1e-8 in x_meniscus, 4e-10 in q*)."""
    import rollnip

    case = rollnip.Case(model="fem", cover="rigid", h0=5e-4, ca=1.0,
                        numerics={"outlet": "film-split", "mesh": "coarse"})
    up = rollnip.trace(case, "h0", [5e-4, 1e-3]).results[-1]
    alone = rollnip.solve(case.replace(h0=1e-3))
    assert up.extras["x_meniscus"] == pytest.approx(alone.extras["x_meniscus"], rel=1e-5)
    assert up.q_star == pytest.approx(alone.q_star, rel=1e-6)
    assert alone.extras["remesh_change"] < 1e-5


def test_a_wide_nip_keeps_radial_outflow_lines_and_its_mass_balance():
    """H0/R = 5e-3, Ca = 0.1: the meniscus 0.24 R downstream; the films run beyond the
    spines' focus, so the result does not depend on their length and mass is kept."""
    a = solve_film_split_fem(5e-3, 0.1, mesh="coarse")
    b = solve_film_split_fem(5e-3, 0.1, mesh="coarse", film_length=1.0)
    assert abs(a.mass_balance) < 1e-12 * a.flux and abs(b.mass_balance) < 1e-12 * b.flux
    assert a.film_a == pytest.approx(b.film_a, rel=1e-4)  # measured 1.5e-5 (coarse)


def test_the_residual_alone_is_the_residual_of_the_residual_and_jacobian(base):
    """The residual without the Jacobian's kernels (chord steps, line searches) equals the
    full evaluation's to round-off, at a state off the solution, with roll B's wall nodes
    at the mesh's and moved."""
    prob = base.problem
    rng = np.random.default_rng(3)
    y = base.state * (1.0 + 1e-3 * rng.standard_normal(base.state.size))
    moved = prob.bottom0 + 1e-5 * rng.standard_normal(prob.bottom0.shape)
    for bottom in (None, moved):
        r_full = prob.residual_and_jacobian(y, bottom)[0]
        r = prob.residual(y, bottom)
        assert np.abs(r_full).max() > 0.1  # off the solution (its residual ~1e-10)
        assert np.abs(r - r_full).max() <= 1e-13 * np.abs(r_full).max()


def test_chord_steps_give_the_films_of_full_newton(monkeypatch):
    """The default Newton (chord steps on the last factorisation) and full Newton: the
    same films and meniscus to 1e-9, with fewer factorisations (measured 4e-14; 21
    against 32 over the start and the mesh rebuilds)."""
    from rollnip.numerics.linear import LinearSolver

    count = [0]
    factor = LinearSolver.factor

    def counted(self, a):
        count[0] += 1
        return factor(self, a)
    monkeypatch.setattr(LinearSolver, "factor", counted)
    chord = solve_film_split_fem(H0, 1.0)
    n_chord, count[0] = count[0], 0
    full = solve_film_split_fem(H0, 1.0, options=NewtonOptions())
    assert n_chord < 0.8 * count[0], (n_chord, count[0])
    for name in ("film_a", "film_b", "x_meniscus", "q_star"):
        a, b = getattr(chord, name), getattr(full, name)
        assert abs(a - b) <= 1e-9 * abs(b), (name, a, b)
