"""The film-splitting meniscus on a deformable cover (rollnip.ehl._film_split).

Exact properties checked: roll B's wall nodes at their rigid places give the rigid
film split's mesh and equations; the shape Jacobian along the wall nodes and the whole
coupled Jacobian (liquid, free surface, cover, edge fluxes) equal central
differences; Newton converges quadratically; the discrete mass balance is exact; the
cover's state carries to other stations exactly for fields linear along the surface.
The model it reduces to: Es = 0 is the rigid rolls' film split (up to the cover's
projected material velocity, measured 1.8e-5 in q*), and small Es is a linear
response (the deflection doubles with Es); fast relaxation (De -> 0) is the relaxed
elastic cover. The trend it shows: at an interference the films change with the gap
far more slowly than rigid rolls' (Carvalho & Scriven's deformable rolls).
"""

from __future__ import annotations

import numpy as np
import pytest
from fd_helpers import central_difference_jacobian

from rollnip import InputError
from rollnip.ehl import DeformableFilmSplitProblem, solve_film_split_nip
from rollnip.ehl._film_split import _newton, cover_state_on
from rollnip.fem._film_split import (
    FilmSplitProblem,
    film_split_mesh,
    reynolds_guess,
    solve_film_split_fem,
)
from rollnip.materials import PronySeries
from rollnip.numerics.newton import NewtonOptions

H0, CA, S = 1e-3, 1.0, 1.3
ELASTIC = PronySeries.from_ratio(0.0, np.inf)


@pytest.fixture(scope="module")
def rigid() -> object:
    """The rigid rolls' film split, coarse mesh, S = 1.3."""
    return solve_film_split_fem(H0, CA, speed_ratio=S, mesh="coarse")


@pytest.fixture(scope="module")
def problem(rigid) -> DeformableFilmSplitProblem:
    return DeformableFilmSplitProblem(rigid.problem.mesh, 0.05, ELASTIC, speed_ratio=S,
                                      ca=CA)


def test_rigid_wall_nodes_give_the_rigid_mesh_and_equations(rigid):
    liquid = rigid.problem
    y = rigid.state
    assert np.array_equal(liquid.nodes(y, liquid.bottom0), liquid.nodes(y))
    r0, j0 = liquid.residual_and_jacobian(y)
    r1, j1 = liquid.residual_and_jacobian(y, liquid.bottom0)
    assert np.array_equal(r0, r1) and abs(j0 - j1).max() == 0.0


def test_wall_shape_jacobian_equals_central_differences(rigid):
    """d F / d bottom (every element's, the free surface's and the prescribed rows'
    shape terms along roll B's wall nodes) against central differences along a random
    direction; the difference falls as the step squared (measured 7.6e-8 at 1e-8)."""
    liquid = FilmSplitProblem(rigid.problem.mesh, S, CA, 2.0, impose_roll_b=False)
    ramp = liquid._node_w
    assert ((ramp > 0.0) & (ramp < 1.0)).any()  # the nodes whose slide falls to the cut
    rng = np.random.default_rng(0)
    b = liquid.bottom0 + 1e-5 * rng.standard_normal(liquid.bottom0.shape)
    y = rigid.state
    _, _, jac_b = liquid.residual_and_jacobians(y, b)
    d = rng.standard_normal(b.shape)
    exact = jac_b @ d.reshape(-1)
    errors = []
    for eps in (1e-7, 1e-8):
        fd = (liquid.residual_and_jacobian(y, b + eps * d)[0]
              - liquid.residual_and_jacobian(y, b - eps * d)[0]) / (2 * eps)
        errors.append(np.abs(fd - exact).max() / np.abs(exact).max())
    assert errors[1] < 1e-6 and errors[1] < 0.05 * errors[0], errors


def test_coupled_jacobian_equals_central_differences():
    """Every column of the coupled Jacobian (liquid, spine lengths, cover, edge
    multipliers) on a small mesh, at a state with flow, a deformed cover and non-zero
    multipliers."""
    mesh, h = film_split_mesh(H0, reynolds_guess(H0, S), mesh=(3, 1, 2, 1))
    prob = DeformableFilmSplitProblem(mesh, 0.05, PronySeries.from_ratio(0.3, 0.05),
                                      speed_ratio=S, ca=0.7, re=3.0, n_r=1)
    ramp = prob.liquid._node_w
    assert ((ramp > 0.0) & (ramp < 1.0)).any()
    rng = np.random.default_rng(5)
    y = prob.initial_state(prob.liquid.initial_state(h))
    liq = np.ones(prob.n_liquid, dtype=bool)
    liq[prob.liquid.prescribed] = False
    liq[prob.liquid.height_dofs] = False
    y[:prob.n_liquid][liq] = rng.standard_normal(int(liq.sum()))
    cover = prob.n_liquid + np.arange(prob.cover.n_u)
    y[cover] += 2e-5 * rng.standard_normal(cover.size)
    y[prob.n_liquid + prob.n_cover:] = rng.standard_normal(prob.n_edges)
    es = 1e-3
    exact = prob.residual_and_jacobian(y, es)[1].toarray()
    fd = central_difference_jacobian(lambda v: prob.residual(v, es), y, rel_step=1e-6,
                                     floor=1e-4)
    assert np.abs(exact - fd).max() < 1e-6 * np.abs(exact).max()


def test_zero_es_is_the_rigid_film_split(rigid, problem):
    """Es = 0: roll B moves with the cover's projected material velocity instead of the
    rigid rotation, the only difference from the rigid film split (measured on the
    coarse mesh: q* 1.8e-5, films 3e-5 and 1e-4, x_m 3e-5 apart)."""
    y0 = problem.initial_state(rigid.state)
    res = _newton(problem, 0.0, y0, NewtonOptions())
    assert res.converged
    from rollnip.ehl._film_split import _result

    out = _result(problem, res.x, 0.0, res, {})
    assert abs(out.q_star / rigid.q_star - 1.0) < 1e-4
    assert abs(out.film_a / rigid.film_a - 1.0) < 3e-4
    assert abs(out.film_b / rigid.film_b - 1.0) < 3e-4
    assert abs(out.x_meniscus / rigid.x_meniscus - 1.0) < 3e-4
    assert np.abs(out.deflection).max() < 1e-14
    assert abs(out.mass_balance) < 1e-12 * out.flux


def test_small_es_is_a_linear_response(rigid, problem):
    """The deflection at Es = 2e-8 is twice that at 1e-8 (to 1%: a linear response of
    the cover to the rigid nip's load); the mass balance holds to solver precision."""
    from rollnip.ehl._film_split import _result

    y0 = problem.initial_state(rigid.state)
    out = []
    for es in (1e-8, 2e-8):
        res = _newton(problem, es, y0, NewtonOptions())
        assert res.converged
        _, z, _ = problem.split(res.x)
        out.append(z[problem.surface_dofs])
        assert abs(_result(problem, res.x, es, res, {}).mass_balance) < 1e-12
    ratio = np.abs(out[1]).max() / np.abs(out[0]).max()
    assert abs(ratio - 2.0) < 0.02, ratio


def test_newton_converges_quadratically(rigid, problem):
    """From the rigid state to Es = 1e-6 (a deflection a tenth of H0): r_{k+1} <= C r_k^2
    with C < 1 over the steps from r < 10 that end above the round-off floor (the
    cover's rows are divided by Es; measured 1.5 -> 4.5e-2 -> 2e-4 -> 9.9e-9, C =
    0.02-0.25)."""
    res = _newton(problem, 1e-6, problem.initial_state(rigid.state), NewtonOptions())
    norms = np.asarray(res.residual_norms)
    assert res.converged and norms[-1] < 1e-9 * norms[0], norms
    floor = norms.min()
    k = [i for i in range(norms.size - 1) if norms[i] < 10.0 and norms[i + 1] > 10.0 * floor]
    assert len(k) >= 2, norms
    c = norms[1:][k] / norms[:-1][k] ** 2
    assert c.max() < 1.0, (norms, c)


def test_the_residual_alone_is_the_residual_of_the_residual_and_jacobian(rigid, problem):
    """The whole residual without the Jacobian's kernels (chord steps, line searches):
    the full evaluation's to round-off at a state off the solution, with a loaded cover
    and edge multipliers."""
    rng = np.random.default_rng(5)
    y = problem.initial_state(rigid.state)
    y = y + 1e-6 * rng.standard_normal(y.size)
    for es in (0.0, 1e-5):
        r_full = problem.residual_and_jacobian(y, es)[0]
        r = problem.residual(y, es)
        assert np.abs(r_full).max() > 1e-3
        assert np.abs(r - r_full).max() <= 1e-12 * np.abs(r_full).max()


def test_one_thread_or_two_give_the_same_equations_bit_for_bit(rigid, problem):
    """The liquid's and the cover's arrays side by side (two threads) or in turn (one):
    the same residual and Jacobian bit for bit, so the film split on a cover (SuperLU)
    solves the same on either."""
    from rollnip.numerics import threads

    y = problem.initial_state(rigid.state)
    y = y + 1e-6 * np.random.default_rng(7).standard_normal(y.size)
    r2, j2 = problem.residual_and_jacobian(y, 1e-5)
    with threads.limited(1):
        r1, j1 = problem.residual_and_jacobian(y, 1e-5)
        assert threads.available() == 1
    assert np.array_equal(r1, r2)
    assert np.array_equal(j1.indptr, j2.indptr) and np.array_equal(j1.indices, j2.indices)
    assert np.array_equal(j1.data, j2.data)


def test_chord_steps_give_the_films_of_full_newton_on_a_cover():
    """The default Newton (chord steps with the residual alone) and full Newton at
    Es = 1e-6: the same films, meniscus and deflection to 1e-9 (measured 7e-14)."""
    kw = {"mesh": "coarse", "material": ELASTIC}
    chord = solve_film_split_nip(H0, CA, 1e-6, **kw)
    full = solve_film_split_nip(H0, CA, 1e-6, options=NewtonOptions(), **kw)
    for name in ("film_a", "film_b", "x_meniscus", "q_star", "max_deflection"):
        a, b = getattr(chord, name), getattr(full, name)
        assert abs(a - b) <= 1e-9 * abs(b), (name, a, b)


def test_soft_cover_opens_the_gap_and_lifts_under_the_meniscus():
    """An elastic cover at Es = 1e-6 (a deflection a tenth of H0): more flux than rigid
    rolls, the cover pressed in under the pressure peak and lifted under the meniscus's
    sub-ambient loop, the films thicker, the mass balance exact."""
    rig = solve_film_split_fem(H0, CA, mesh="coarse")
    soft = solve_film_split_nip(H0, CA, 1e-6, mesh="coarse", material=ELASTIC)
    assert soft.q_star > 1.005 * rig.q_star
    assert soft.film_a > rig.film_a and soft.film_b > rig.film_b
    assert soft.deflection.max() > 0.05 * H0
    lifted = soft.x_cover[np.argmin(soft.deflection)]
    assert soft.deflection.min() < -0.05 * H0 and soft.x_p_min - 0.02 < lifted < soft.x_meniscus
    assert abs(soft.mass_balance) < 1e-12 * soft.flux
    assert soft.remesh_change < 1e-4


def test_fast_relaxation_is_the_relaxed_elastic_cover():
    """De -> 0: Christensen's modes relax at once, so the viscoelastic cover (ratio 0.3,
    De = 1e-6) is the elastic cover of modulus beta0 = 0.7 (Es / 0.7; measured: q*, film
    and x_m within 6e-7, below the mesh rebuild's tolerance of 1e-5)."""
    vis = solve_film_split_nip(H0, CA, 1e-6, mesh="coarse",
                               material=PronySeries.from_ratio(0.3, 1e-6))
    ela = solve_film_split_nip(H0, CA, 1e-6 / 0.7, mesh="coarse", material=ELASTIC)
    for name in ("q_star", "film_a", "film_b", "x_meniscus"):
        assert abs(getattr(vis, name) / getattr(ela, name) - 1.0) < 1e-5, name


def test_cover_state_carries_linear_fields_exactly(problem):
    """A state linear in the surface coordinate is carried to other stations exactly
    (inside the old sector), the prescribed values kept."""
    a = problem.cover
    other = problem.on(film_split_mesh(H0, reynolds_guess(H0, S), mesh=(20, 3, 10, 3))[0]).cover
    z = a.initial_guess()
    s = np.repeat(a.mesh.stations, 2 * a.mesh.n_r + 1)
    free = np.ones(a.n_u, dtype=bool)
    free[a.dofmap.prescribed[a.dofmap.prescribed < a.n_u]] = False
    lin = np.repeat(0.1 + 2.0 * s, 2)
    z[:a.n_u] = np.where(free, lin, z[:a.n_u])
    out = cover_state_on(a, z, other)
    s_new = np.repeat(other.mesh.stations, 2 * other.mesh.n_r + 1)
    inside = np.repeat((s_new >= a.mesh.stations[0]) & (s_new <= a.mesh.stations[-1]), 2)
    free_new = np.ones(other.n_u, dtype=bool)
    free_new[other.dofmap.prescribed[other.dofmap.prescribed < other.n_u]] = False
    keep = inside & free_new
    assert np.allclose(out[:other.n_u][keep], np.repeat(0.1 + 2.0 * s_new, 2)[keep],
                       rtol=0, atol=1e-13)
    assert np.array_equal(out[other.dofmap.prescribed], other.prescribed_values)
    assert np.array_equal(cover_state_on(a, z, a), np.where(
        np.isin(np.arange(a.n), a.dofmap.prescribed), z, z))


def test_the_cuts_corner_stays_put_when_the_cover_slides(rigid):
    """Roll B's wall nodes moved along x by dx: the nip block's columns slide with them
    (their ends on roll A by dx) up to its last element, where the slide falls to 0 at
    the cut; the cut's corner on roll A, where film A's spines start, and film A's nodes
    stay. (Sliding with the cover, the corner overran film A's first element: the
    continuation in Es stopped at 2.1e-5 at H0/R = 1e-3, coarse mesh.)"""
    liquid = FilmSplitProblem(rigid.problem.mesh, S, CA, 2.0, impose_roll_b=False)
    m = liquid.mesh
    n_x, n_y, _, _ = m.counts
    nrow, ncol = 2 * n_y + 1, 2 * n_x + 1
    dx = 2e-4
    x0 = liquid.nodes(rigid.state)
    x1 = liquid.nodes(rigid.state, liquid.bottom0 + np.array([dx, 0.0]))
    top = np.arange(ncol) * nrow + nrow - 1  # the nip block's nodes on roll A
    shift = x1[top, 0] - x0[top, 0]
    assert np.allclose(shift[:-3], dx, rtol=0, atol=1e-15) and shift[-1] == 0.0
    assert 0.0 < shift[-2] < dx
    film_a = m.wall_a[ncol:]
    assert np.array_equal(x1[film_a], x0[film_a])
    assert np.allclose(np.hypot(x1[top, 0], x1[top, 1] - 1.0 - H0), 1.0, atol=1e-14)


@pytest.fixture(scope="module")
def soft_gap():
    """An elastic cover at Es = 1e-4, H0/R = 1e-3 (coarse mesh, extent 0.45)."""
    return solve_film_split_nip(H0, CA, 1e-4, mesh="coarse", extent=0.45, material=ELASTIC)


def test_a_cover_deflected_by_three_gaps_keeps_an_admissible_mesh(soft_gap):
    """Es = 1e-4 at H0/R = 1e-3: the cover is pressed in by three gaps (measured 3.02
    H0) and its meniscus runs to x = 0.120 R from 0.074 R for rigid rolls; every mesh
    rebuilt on the way has no sliver, the last is at its fixed point, the mass balance
    is exact."""
    from rollnip.ehl._film_split import MIN_QUALITY, _quality
    from rollnip.fem._film_split import REMESH_TOL

    r = soft_gap
    assert r.es == 1e-4 and r.max_deflection > 2.5 * H0
    assert r.x_meniscus > 1.5 * 0.074
    assert _quality(r.problem.nodes(r.state), r.problem.mesh.elements) > MIN_QUALITY
    assert r.remesh_change < REMESH_TOL
    assert abs(r.mass_balance) < 1e-12 * r.flux


def test_an_interfering_cover_meters_films_that_level_off(soft_gap):
    """H0/R = -1e-3 at Es = 1e-4, reached from H0/R = 1e-3 by closing the gap: the films
    change with the gap a third as fast as rigid rolls' (film = 1.30 H0): Carvalho &
    Scriven's deformable-roll trend (measured film_a 2.768e-3 at +1e-3, 1.915e-3 at
    -1e-3: a slope of 0.43). A trace from the gap gives the lone solve; Newton is
    quadratic at the interference; the mass balance is exact."""
    lone = solve_film_split_nip(-H0, CA, 1e-4, mesh="coarse", extent=0.45, material=ELASTIC)
    traced = solve_film_split_nip(-H0, CA, 1e-4, mesh="coarse", extent=0.45,
                                  material=ELASTIC, start=soft_gap)
    for key in ("q_star", "film_a", "film_b", "x_meniscus"):
        assert abs(getattr(traced, key) / getattr(lone, key) - 1.0) < 1e-5, key
    for film in ("film_a", "film_b"):
        slope = (getattr(soft_gap, film) - getattr(lone, film)) / (2.0 * H0)
        assert 0.2 < slope < 0.5 * 1.30, (film, slope)
    assert lone.h_min > 0.0 and abs(lone.mass_balance) < 1e-12 * lone.flux
    res = _newton(lone.problem, 1.1e-4, lone.state, NewtonOptions())
    norms = np.asarray(res.residual_norms)
    assert res.converged and norms[-1] < 1e-9 * norms[0], norms
    k = [i for i in range(norms.size - 1)
         if norms[i] < 10.0 and norms[i + 1] > 10.0 * norms.min()]
    assert len(k) >= 2 and (norms[1:][k] / norms[:-1][k] ** 2).max() < 1.0, norms


def test_a_rigid_cover_cannot_interfere():
    import rollnip

    with pytest.raises(InputError) as err:
        rollnip.solve(rollnip.Case(model="fem", cover="elastic", h0=-1e-3, es=0.0, ca=1.0,
                                   numerics={"outlet": "film-split"}))
    assert err.value.parameter == "es"
    with pytest.raises(InputError) as err:
        solve_film_split_nip(-1e-3, CA, 0.0, mesh="coarse")
    assert err.value.parameter == "h0"


def test_what_the_film_split_on_a_cover_cannot_do_is_refused_in_one_line(tmp_path, capsys):
    """Before any work, one line naming the parameter, exit code 2: a sweep or trace in a
    group the film split does not follow, a prescribed load, a roll at rest; a solve that
    fails leaves no empty output directory behind."""
    from cli_helpers import run

    import rollnip
    from rollnip.studies import StudySpec

    base = dict(model="fem", cover="elastic", h0=1e-3, es=3e-6, ca=1.0,
                numerics={"outlet": "film-split", "mesh": "coarse"})
    with pytest.raises(InputError) as err:
        rollnip.trace(rollnip.Case(**base), "ratio", [0.0, 0.3])
    assert err.value.parameter == "ratio"
    case = rollnip.Case(**base)
    with pytest.raises(InputError) as err:
        StudySpec(cover="elastic", grid={"ratio": [0.0, 0.3]}, base=case.params,
                  model="fem", numerics=case.numerics)
    assert err.value.parameter == "ratio"
    flags = ["--model", "fem", "--cover", "elastic", "--outlet", "film-split", "--ca", "1",
             "--es", "3e-6", "--mesh", "coarse"]
    for extra, name in ((["--ratio", "0,0.3", "--h0", "1e-3"], "ratio"),):
        code, _, err_text = run(["sweep", *flags, *extra, "--out", str(tmp_path / "s")], capsys)
        assert code == 2 and err_text.count("\n") == 1 and err_text.startswith(
            f"rollnip: error: {name}:"), err_text
        assert not (tmp_path / "s").exists()
    for extra, name in ((["--load", "800"], "load"),
                        (["--h0", "1e-3", "--speed-ratio", "0"], "speed_ratio")):
        code, _, err_text = run(["solve", *flags, *extra], capsys)
        assert code == 2 and err_text.count("\n") == 1 and err_text.startswith(
            f"rollnip: error: {name}:"), err_text
    # a solve refused or failed after its output directory was made (here a load beyond
    # the cover's capacity, refused in the solve) leaves no empty directory
    out = tmp_path / "failed"
    code, _, err_text = run(["solve", "--cover", "sls", "--load", "1e12", "--out", str(out)],
                            capsys)
    assert code == 2 and err_text.startswith("rollnip: error: load:") and not out.exists()


def test_a_trace_starts_each_point_from_the_last_and_gives_the_lone_solves(monkeypatch):
    """A trace in h0 builds each point's mesh around the previous meniscus (scaled by the
    nip's similarity) and carries the cover over, so only its first point starts from
    the rigid rolls; the mesh is rebuilt to its fixed point, so the points equal lone
    solves (measured: q* to 1.1e-8, x_m to 2e-7)."""
    import rollnip
    from rollnip.ehl import _film_split as module

    rigid_starts = []
    original = module.solve_film_split_fem

    def counted(*args, **kwargs):
        rigid_starts.append(args[0])
        return original(*args, **kwargs)

    case = rollnip.Case(model="fem", cover="elastic", h0=2e-3, es=3e-6, ca=1.0, ratio=0.0,
                        numerics={"outlet": "film-split", "mesh": "coarse"})
    monkeypatch.setattr(module, "solve_film_split_fem", counted)
    tr = rollnip.trace(case, "h0", [2e-3, 1e-3])
    assert tr.completed and rigid_starts == [2e-3]
    monkeypatch.setattr(module, "solve_film_split_fem", original)
    lone = rollnip.solve(case.replace(h0=1e-3))
    last = tr.results[-1]
    assert abs(last.q_star / lone.q_star - 1.0) < 1e-6
    for key in ("film_a", "film_b", "x_meniscus"):
        assert abs(last.extras[key] / lone.extras[key] - 1.0) < 1e-5, key


def test_a_meniscus_the_rebuilt_mesh_does_not_settle_on_is_not_returned(monkeypatch):
    """The result must come from a mesh rebuilt around its own meniscus that moved the
    films and the tip by less than SETTLED (measured: settled solutions end at 5e-7-9e-6;
    a 15:1 film split at S = 1 with the air finger collapsed onto the cover ended at
    9.4e-4). Here SETTLED is set below what any rebuild reaches."""
    from rollnip import ConvergenceError
    from rollnip.ehl import _film_split as module

    ok = solve_film_split_nip(H0, CA, 1e-6, mesh="coarse", material=ELASTIC)
    assert ok.remesh_change < module.SETTLED
    monkeypatch.setattr(module, "SETTLED", 1e-15)
    with pytest.raises(ConvergenceError) as err:
        solve_film_split_nip(H0, CA, 1e-6, mesh="coarse", material=ELASTIC)
    assert str(err.value).startswith("h0: the mesh rebuilt around the meniscus did not settle")
    assert "--mesh" in str(err.value)
