"""The exact-layer lubrication cover (docs/physics.md, section 2.3.1) against exact results."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

import rollnip
from rollnip import NipParameters
from rollnip.lubrication import (
    LubricationOptions,
    LubricationProblem,
    graded_nodes,
    solve_lubrication,
)
from rollnip.lubrication._layer import (
    KERNEL_DECAY,
    LayerMaterial,
    complex_modulus,
    creep_operator,
    elastic_operators,
    layer_compliance,
    layer_symbols,
    ring_symbols,
)

FLAT = LubricationOptions(geometry="flat")
PLAIN = LubricationOptions(geometry="flat", shear_traction=False, surface_stretch=False)


# ------------------------------------------------------------------ compliance
def _flat_layer_by_ode(k: float, L: float) -> complex:
    """Inward surface displacement per unit pressure e^{ikx}: the stream function's ODE
    phi'''' - 2 k^2 phi'' + k^4 phi = 0 integrated from the bonded base by the matrix
    exponential of its companion matrix (no hyperbolic closed form), then the two surface
    conditions (no shear, normal stress -p) solved for the free amplitudes."""
    A = np.array([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [-k**4, 0, 2 * k * k, 0]], float)
    prop = expm(A * L)  # (phi, phi', phi'', phi''') at y = L from the values at y = 0
    base = prop[:, 2:]  # phi(0) = phi'(0) = 0 (u = v = 0); phi''(0), phi'''(0) free
    shear = base[2] + k * k * base[0]               # sigma_xy / G = phi'' + k^2 phi
    normal = -(base[3] - 3 * k * k * base[1])        # i k sigma_yy / G
    amp = np.linalg.solve(np.array([shear, normal], dtype=complex),
                          np.array([0.0, -1j * k]))  # sigma_yy = -p, p = 1
    w = -1j * k * (base[0] @ amp)                    # outward displacement v = -i k phi
    return complex(-w)


def _ring_by_ode(n: float, L: float) -> complex:
    """The same for the bonded annulus 1 - L <= r <= 1 and a pressure e^{i n phi}: the
    radial ODE of the biharmonic stream function integrated numerically (DOP853) from
    the core, then the surface conditions."""
    def rhs(r: float, f: np.ndarray) -> np.ndarray:
        # (D^2 + D/r - n^2/r^2)^2 f = 0 written out for f''''
        f0, f1, f2, f3 = f
        f4 = (-2 * f3 / r + (1 + 2 * n * n) * f2 / r**2 - (1 + 2 * n * n) * f1 / r**3
              - (n**4 - 4 * n * n) * f0 / r**4)
        return np.array([f1, f2, f3, f4])

    a = 1.0 - L
    sols = [solve_ivp(rhs, (a, 1.0), y0, method="DOP853", rtol=1e-13, atol=1e-16).y[:, -1]
            for y0 in ([0, 0, 1, 0], [0, 0, 0, 1])]
    f = np.array(sols).T  # rows f, f', f'', f''' at r = 1 for the two free amplitudes
    srt = -f[2] + f[1] - n * n * f[0]
    lap_t = -f[3] - f[2] + n * n * f[1] + f[1] - 2 * n * n * f[0]   # (lap u)_theta
    srr = -lap_t / (1j * n) + 2j * n * (f[1] - f[0])
    amp = np.linalg.solve(np.array([srt, srr], dtype=complex), np.array([0.0, -1.0]))
    return complex(-(1j * n * (f[0] @ amp)))  # inward = -u_r


@pytest.mark.parametrize("kl", [1e-2, 0.1, 0.65, 2.0, 8.0])
def test_compliance_matches_an_independent_solve_of_the_layer_equations(kl: float):
    L = 0.05
    k = kl / L
    exact = _flat_layer_by_ode(k, L)
    assert abs(exact.imag) < 1e-12 * abs(exact)
    assert layer_compliance(k, L) == pytest.approx(exact.real, rel=1e-8)
    assert layer_symbols(np.array([k]), L)["pn"][0] == pytest.approx(exact.real, rel=1e-8)
    assert layer_compliance(-k, L) == layer_compliance(k, L)


@pytest.mark.parametrize("n", [2.0, 5.0, 13.0, 40.0])
def test_ring_compliance_matches_an_independent_solve_of_the_annulus_equations(n: float):
    exact = _ring_by_ode(n, 0.05)
    assert ring_symbols(n, 0.05)["pn"][0] == pytest.approx(exact.real, rel=1e-8)


def test_ring_tends_to_the_flat_layer_as_the_cover_thins_and_to_the_solid_cylinder():
    # fixed n L = 0.65: the curvature's share falls like L/R
    dev = [ring_symbols(0.65 / L, L)["pn"][0] / layer_compliance(0.65 / L, L) - 1.0
           for L in (0.02, 0.01, 0.005)]
    assert dev[0] / dev[1] == pytest.approx(2.0, rel=0.02)
    assert dev[1] / dev[2] == pytest.approx(2.0, rel=0.02)
    n = 1000.0
    sym = ring_symbols(n, 0.05)
    assert sym["pn"][0] == pytest.approx(n / (2 * (n * n - 1)), rel=1e-12)
    assert sym["px"][0] == pytest.approx(-0.5j / (n * n - 1), rel=1e-8)
    # reciprocity: inward normal per shear = - tangential per pressure
    sym = ring_symbols(np.array([2.0, 13.0, 40.0]), 0.05)
    np.testing.assert_allclose(sym["tn"], -sym["px"], rtol=1e-10)


def test_thin_layer_limit_is_reached_at_rate_kl_squared():
    L = 0.05
    kl = np.array([0.04, 0.02, 0.01])
    k = kl / L
    err = layer_compliance(k, L) / (k * k * L**3 / 3.0) - 1.0
    slope = np.polyfit(np.log(kl), np.log(np.abs(err)), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.02)
    assert err == pytest.approx(-(9.0 / 5.0) * kl**2, rel=0.01)  # (1 + t^2/5)/(1 + 2t^2) - 1


def test_half_space_limit_is_reached_at_its_exponential_rate():
    L = 0.05
    t = np.array([4.0, 6.0, 8.0])
    k = t / L
    err = 1.0 - 2.0 * k * layer_compliance(k, L)        # 1/(2|k|) is the half-space
    asymptote = 2.0 * (2 * t * t + 2 * t + 1) * np.exp(-2.0 * t)
    assert np.all(np.abs(err / asymptote - 1.0) < 5.0 * t * t * np.exp(-2.0 * t))


# ------------------------------------------------------------------ operators
def _fourier_reference(s: np.ndarray, p: np.ndarray, symbol, box: float) -> np.ndarray:
    """The piecewise-linear load on a periodic box, multiplied by the symbol per mode."""
    m = 2**21
    grid = (np.arange(m) - m // 2) * (box / m)
    k = 2 * np.pi * np.fft.fftfreq(m, d=box / m)
    hat = np.fft.fft(np.fft.ifftshift(np.interp(grid, s, p, left=0.0, right=0.0)))
    out = np.real(np.fft.fftshift(np.fft.ifft(symbol(k) * hat)))
    return np.interp(s, grid, out)


@pytest.mark.parametrize("geometry", ["flat", "ring"])
def test_operators_integrate_the_exact_kernels_against_piecewise_linear_loads(geometry: str):
    L = 0.05
    x = graded_nodes(0.25, 60, 0.03)
    s = np.arcsin(x) if geometry == "ring" else x
    normal, tangential = elastic_operators(s, L, geometry == "ring")
    p = np.exp(-(s / 0.04) ** 2)
    p[0] = p[-1] = 0.0
    if geometry == "flat":
        def sym_n(k):
            return layer_symbols(k, L)["pn"]

        def sym_x(k):
            return layer_symbols(k, L)["px"]
        box = 10.0
    else:
        def ring(k: np.ndarray, key: str) -> np.ndarray:
            n = np.abs(np.rint(k))
            out = np.zeros(k.shape, dtype=complex)
            small = n <= 1500
            out[small] = ring_symbols(n[small], L)[key]
            nb = n[~small]
            out[~small] = nb / (2 * (nb * nb - 1)) if key == "pn" else -0.5j / (nb * nb - 1)
            return out if key == "pn" else np.where(k >= 0, out, np.conj(out))

        def sym_n(k):
            return ring(k, "pn")

        def sym_x(k):
            return ring(k, "px")
        box = 2 * np.pi
    ref_n = _fourier_reference(s, p, sym_n, box)
    ref_x = _fourier_reference(s, p, sym_x, box)
    assert np.abs(normal @ p - ref_n).max() < 2e-8 * np.abs(ref_n).max()
    assert np.abs(tangential @ p - ref_x).max() < 2e-8 * np.abs(ref_x).max()


@pytest.mark.parametrize("geometry", ["flat", "ring"])
def test_deflection_integrates_to_zero_for_an_incompressible_layer(geometry: str):
    # load on |x| < 0.25; the deflection wherever the layer is (the rubber bulges beside)
    L = 0.05
    inner = graded_nodes(0.25, 100, 0.03)
    if geometry == "flat":  # out to where the kernel is exp(-60)
        outer = 0.25 + np.geomspace(2e-3, 60 * L / KERNEL_DECAY, 300)
    else:                   # round the whole ring
        outer = 0.25 + np.geomspace(2e-3, math.pi - 0.25, 400)
    s = np.concatenate([-outer[::-1], inner, outer])
    normal, _ = elastic_operators(s, L, geometry == "ring")
    p = np.where(np.abs(s) < 0.25, np.exp(-(s / 0.05) ** 2) * (1 + 3 * s), 0.0)
    d = normal @ p
    scale = float(np.sum(0.5 * (np.abs(d[1:]) + np.abs(d[:-1])) * np.diff(s)))
    total = float(np.sum(0.5 * (d[1:] + d[:-1]) * np.diff(s)))
    assert d.min() < -0.005 * d.max()  # the bulge
    assert abs(total) < 1e-3 * scale   # (trapezoid rule on the outer nodes)


# ------------------------------------------------------------------ material
def test_complex_modulus_limits_and_the_lag_of_the_deflection():
    ratio = 0.3
    g = complex_modulus(np.array([0.0, 1e12, -5.0, 5.0]), 1 - ratio, (ratio,), (1e-2,))
    assert g[0] == pytest.approx(1 - ratio, abs=1e-15)
    assert g[1] == pytest.approx(1 - ratio / 2, abs=1e-10)
    assert g[2] == pytest.approx(np.conj(g[3]))
    assert g[3].imag > 0.0  # stress leads the strain: the deflection lags


def test_relaxed_creep_of_a_moving_pattern_is_one_over_the_complex_modulus():
    # the rubber moves in +x through e = cos(kx): after the entry transient d = Re(e^ikx/G*(k))
    m = LayerMaterial.from_series(0.5, (0.3, 0.2), (0.05, 0.3))
    x = np.linspace(0.0, 20.0, 8001)
    k = 7.0
    d = creep_operator(x, m) @ np.cos(k * x)
    exact = np.real(np.exp(1j * k * x) / m.complex_modulus(k))
    tail = x > 15.0
    assert np.abs(d - exact)[tail].max() < 2e-5 * np.abs(exact).max()


# ------------------------------------------------------------------ the nip
def _q(h0: float, es: float, ratio: float, de: float, options=None, **kw) -> float:
    params = NipParameters(h0=h0, es=es, ratio=ratio, de=de, thickness=0.05, **kw)
    return solve_lubrication(params, "layer", options).q_star


def test_es_to_zero_gives_the_rigid_flow_rate_with_an_es_squared_increment_when_elastic():
    q_rigid = solve_lubrication(NipParameters(h0=2e-3, es=0.0), "rigid").q_star
    assert _q(2e-3, 0.0, 0.3, math.inf) == pytest.approx(q_rigid, rel=1e-13)
    es = np.array([2e-7, 4e-7, 8e-7])
    dq = [abs(_q(2e-3, e, 0.3, math.inf) - q_rigid) for e in es]
    slope = np.polyfit(np.log(es), np.log(dq), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.05)  # first-order deflection antisymmetric


def test_es_to_zero_gives_an_es_increment_when_viscoelastic():
    # (the O(Es) coefficient is small, 1.96 here against 4.2e5 Es for the O(Es^2) one)
    q_rigid = solve_lubrication(NipParameters(h0=2e-3, es=0.0), "rigid").q_star
    es = np.array([1e-9, 2e-9, 4e-9])
    dq = [abs(_q(2e-3, e, 0.3, 1e-2) - q_rigid) for e in es]
    slope = np.polyfit(np.log(es), np.log(dq), 1)[0]
    assert slope == pytest.approx(1.0, abs=0.01)  # the lag breaks the symmetry


@pytest.mark.parametrize("h0", [2e-3, -1e-3])
def test_deborah_limits_equal_the_elastic_layer_with_the_relaxed_and_instantaneous_moduli(
        h0: float):
    es, ratio = 1e-4, 0.3
    slow = _q(h0, es, ratio, 1e-14)
    fast = _q(h0, es, ratio, 1e12)
    relaxed = _q(h0, es / (1 - ratio), 0.0, math.inf)        # modulus 1 - ratio
    instantaneous = _q(h0, es / (1 - ratio / 2), 0.0, math.inf)  # modulus 1 - ratio/2
    assert slow == pytest.approx(relaxed, rel=1e-9)
    assert fast == pytest.approx(instantaneous, rel=1e-9)
    assert _q(h0, es, ratio, math.inf) == pytest.approx(instantaneous, rel=1e-12)


def test_one_mode_spectrum_equals_ratio_and_deborah():
    case = rollnip.Case(model="lubrication", cover="layer", h0=2e-3, es=1e-4, ratio=0.3,
                        de=1e-2)
    spectrum = rollnip.PronySeries(0.7, (0.1, 0.2), (1e-2, 1e-2))  # one time, split
    a = rollnip.solve(case)
    b = rollnip.solve(case.replace(modes=spectrum, ratio=0.0, de=5.0))  # ratio, de unused
    assert b.q_star == pytest.approx(a.q_star, rel=1e-12)
    assert "ratio" not in case.replace(modes=spectrum).used_groups


def test_periodic_memory_tends_to_the_relaxed_as_the_ring_grows():
    # a long memory (De = 0.5), flat layer on rings of growing circumference C: the cover
    # re-enters with its history decayed by exp(-beta0 (C - 2X) / (G_inst De))
    params = NipParameters(h0=2e-3, es=1e-4, ratio=0.3, de=0.5, thickness=0.05)
    relaxed = solve_lubrication(params, "layer", FLAT).q_star
    circ = np.array([3.0, 4.0, 5.0, 6.0])
    diff = np.array([solve_lubrication(params, "layer", LubricationOptions(
        geometry="flat", memory="periodic", circumference=c)).q_star - relaxed for c in circ])
    rate = (1 - 0.3) / ((1 - 0.15) * 0.5)
    assert np.all(np.abs(diff[1:]) < np.abs(diff[:-1]))
    fitted = -np.polyfit(circ, np.log(np.abs(diff)), 1)[0]
    assert fitted == pytest.approx(rate, rel=1e-2)
    long = LubricationOptions(geometry="flat", memory="periodic", circumference=60.0)
    assert solve_lubrication(params, "layer", long).q_star == pytest.approx(relaxed,
                                                                            rel=1e-12)


def test_flow_rate_grid_convergence_is_second_order():
    params = NipParameters(h0=2e-3, es=1e-4, ratio=0.3, de=1e-2, thickness=0.05)
    q = [solve_lubrication(params, "layer", LubricationOptions(n_cells=n, grading=0.03)).q_star
         for n in (100, 200, 400, 800)]
    d = np.abs(np.diff(q))
    slopes = np.log2(d[:-1] / d[1:])
    assert slopes == pytest.approx([2.0, 2.0], abs=0.15)


@pytest.mark.parametrize("options", [
    LubricationOptions(),
    LubricationOptions(geometry="flat", memory="periodic", circumference=1.5),
    LubricationOptions(shear_traction=False, surface_stretch=False),
    LubricationOptions(modes=rollnip.PronySeries(0.6, (0.25, 0.15), (3e-3, 0.1))),
], ids=["ring", "flat-periodic", "plain", "spectrum"])
def test_jacobian_matches_finite_differences(options: LubricationOptions):
    params = NipParameters(h0=2e-3, es=1e-4, ratio=0.3, de=1e-2, thickness=0.05)
    res = solve_lubrication(params, "layer", options)
    problem = LubricationProblem.for_nip(params, "layer", options)
    rng = np.random.default_rng(1)
    y = res.state * (1 + 0.01 * rng.standard_normal(res.state.size))
    v = rng.standard_normal(y.size) * np.abs(y)
    e = 1e-6
    fd = (problem.residual(y + e * v, params) - problem.residual(y - e * v, params)) / (2 * e)
    assert np.linalg.norm(problem.jacobian(y, params) @ v - fd) < 1e-8 * np.linalg.norm(fd)
    dh = 1e-9
    fd_h0 = (problem.residual(y, params.replace(h0=params.h0 + dh))
             - problem.residual(y, params.replace(h0=params.h0 - dh))) / (2 * dh)
    assert np.linalg.norm(problem.d_residual_d_h0(y, params) - fd_h0) < \
        1e-8 * np.linalg.norm(fd_h0)
    orders = rollnip.convergence_orders(res.newton.residual_norms)
    assert res.converged and np.nanmax(orders[-2:]) > 1.7  # quadratic at the end


# ------------------------------------------------------------------ Newton's linear solves
_OPERATOR_OPTIONS = [
    LubricationOptions(),
    LubricationOptions(geometry="flat", memory="periodic", circumference=1.5),
    LubricationOptions(shear_traction=False, surface_stretch=False),
    LubricationOptions(shear_traction=False),
    LubricationOptions(surface_stretch=False),
    LubricationOptions(modes=rollnip.PronySeries(0.6, (0.25, 0.15), (3e-3, 0.1))),
]
_OPERATOR_IDS = ["ring", "flat-periodic", "plain", "stretch-only", "shear-only", "spectrum"]


def _perturbed_layer_state(options: LubricationOptions, h0: float = 2e-3):
    params = NipParameters(h0=h0, es=1e-4, ratio=0.3, de=1e-2, thickness=0.05)
    res = solve_lubrication(params, "layer", options)
    problem = LubricationProblem.for_nip(params, "layer", options)
    rng = np.random.default_rng(2)
    return problem, params, res.state * (1 + 0.01 * rng.standard_normal(res.state.size)), rng


@pytest.mark.parametrize("options", _OPERATOR_OPTIONS, ids=_OPERATOR_IDS)
def test_jacobian_operator_is_the_exact_jacobian(options: LubricationOptions):
    from rollnip.lubrication._layer import LayerJacobian

    problem, params, y, rng = _perturbed_layer_state(options)
    op = problem.newton_jacobian(y, params)
    assert isinstance(op, LayerJacobian)
    dense = problem.jacobian(y, params)
    assert np.array_equal(np.asarray(op), dense)  # what the bordered systems get
    v = rng.standard_normal(y.size) * np.abs(y)
    e = 1e-6
    fd = (problem.residual(y + e * v, params) - problem.residual(y - e * v, params)) / (2 * e)
    assert np.linalg.norm(op.matvec(v) - fd) < 1e-8 * np.linalg.norm(fd)
    # the dense matrix forms the shear traction's product in single precision
    assert np.linalg.norm(op.matvec(v) - dense @ v) < 1e-6 * np.linalg.norm(dense @ v)
    # the surface stretch from the products with dt and dp is ds's
    ops = problem.layer_operators(params)
    if ops.inv_arc is not None:
        p = problem.split(y)[0]
        assert np.allclose(ops.stretch_from(ops.dt @ p, ops.dp @ p), ops.ds @ p,
                           rtol=0.0, atol=1e-12 * np.abs(ops.ds @ p).max())


def test_fgmres_reaches_its_tolerance_with_a_single_precision_preconditioner():
    from scipy.linalg import lapack

    from rollnip.lubrication._layer import fgmres

    rng = np.random.default_rng(3)
    n = 120
    a = np.diag(np.geomspace(1.0, 1e4, n)) + rng.standard_normal((n, n))
    lu, piv, _ = lapack.sgetrf(a.astype(np.float32))

    def precondition(b: np.ndarray) -> np.ndarray:
        return lapack.sgetrs(lu, piv, b.astype(np.float32))[0].astype(float)

    b = rng.standard_normal(n)
    x, its = fgmres(lambda v: a @ v, precondition, b, 1e-12, 30)
    assert x is not None and its <= 6
    assert np.linalg.norm(a @ x - b) <= 2e-12 * np.linalg.norm(b)
    assert np.allclose(x, np.linalg.solve(a, b), rtol=1e-10, atol=0.0)
    # without a preconditioner it needs many more iterations, and says so when it stops
    x, its = fgmres(lambda v: a @ v, lambda v: v, b, 1e-12, 10)
    assert x is None and its == 10
    assert fgmres(lambda v: a @ v, precondition, np.zeros(n), 1e-12, 30)[0] is not None


def test_layer_linear_solver_falls_back_to_the_dense_lu():
    from rollnip.lubrication._layer import LayerLinearSolver

    problem, params, y, rng = _perturbed_layer_state(LubricationOptions())
    op = problem.newton_jacobian(y, params)
    b = rng.standard_normal(y.size)
    exact = np.linalg.solve(op.dense(), b)
    solver = LayerLinearSolver()
    x = solver(op, b)  # a fresh preconditioner at this Jacobian: a few iterations
    assert np.linalg.norm(x - exact) < 1e-8 * np.linalg.norm(exact)
    assert solver.stats["preconditioners"] == 1 and solver.stats["dense"] == 0
    assert 0 < solver.stats["krylov_iterations"] <= solver.refresh_after
    starved = LayerLinearSolver()
    starved.max_iterations = 1
    x = starved(op, b)  # FGMRES gives up: the dense Jacobian and the double LU
    assert starved.stats["dense"] == 1
    assert np.linalg.norm(x - exact) < 1e-12 * np.linalg.norm(exact)
    x = solver(op.dense(), b)  # a matrix (a bordered system): the dense LU
    assert solver.stats["dense"] == 1
    assert np.linalg.norm(x - exact) < 1e-12 * np.linalg.norm(exact)


def test_krylov_newton_gives_the_reference_answer_at_the_same_quadratic_rate():
    """Newton with the fast solves (FGMRES, exact products, a reused single-precision
    preconditioner) and with the reference (dense Jacobian, dense LU every iteration):
    the same iterates to the linear solves' tolerance, so the same residual histories,
    the same quadratic rate and the same q*; the preconditioner is not rebuilt at every
    iteration."""
    from rollnip.lubrication._reynolds import reference_paths

    params = NipParameters(h0=2e-3, es=1e-4, ratio=0.3, de=1e-2, thickness=0.05)
    values = [1e-3, 0.0, -1e-3, -2e-3]
    fast = rollnip.lubrication.trace_lubrication(params, "layer", "h0", values)
    with reference_paths():
        ref = rollnip.lubrication.trace_lubrication(params, "layer", "h0", values)
    assert fast.completed and ref.completed
    for a, b in zip(fast.results, ref.results, strict=True):
        assert a.q_star == pytest.approx(b.q_star, rel=1e-12)
        ra, rb = np.array(a.newton.residual_norms), np.array(b.newton.residual_norms)
        assert ra.size == rb.size
        big = rb > 1e-11
        assert np.allclose(ra[big], rb[big], rtol=1e-5)
        # the rate above the round-off floor (~1e-13: whether the last iterate lands just
        # above or below it depends on the BLAS build)
        orders = rollnip.convergence_orders(ra[ra > 1e-11])
        assert orders.size and orders[-1] > 1.7, (orders, ra)
    # from a neighbour's state, the same Newton solve on one problem, fast and reference
    problem = LubricationProblem.for_nip(params.replace(h0=-2e-3), "layer")
    with reference_paths():
        reference = LubricationProblem.for_nip(params.replace(h0=-2e-3), "layer")
    start = solve_lubrication(params.replace(h0=-1.6e-3), "layer").state
    target = params.replace(h0=-2e-3)
    a = rollnip.lubrication.solve_state(problem, target, start)
    b = rollnip.lubrication.solve_state(reference, target, start)
    assert a.converged and b.converged and a.iterations == b.iterations >= 4
    assert a.x[problem.n - 1] == pytest.approx(b.x[problem.n - 1], rel=1e-12)
    orders = rollnip.convergence_orders(np.array(a.residual_norms)[:-1])
    assert orders.max() > 1.8, (orders, a.residual_norms)
    stats = problem.linear_solver.stats
    assert stats["dense"] == 0 and stats["krylov_iterations"] > 0
    assert stats["preconditioners"] < stats["solves"]


def test_interference_case_solves_through_rollnip_solve():
    case = rollnip.Case(model="lubrication", cover="layer", h0=-2e-3, es=1e-4, ratio=0.3,
                        de=1e-2, thickness=0.05)
    res = rollnip.solve(case)
    assert res.converged and res.case.h0 == -2e-3
    assert res.h_min > 0.0 and res.load > 0.0
    # the 2D model's base case at this extent (0.25) is within a few per cent (strain 35%)
    assert 1.6e-3 < res.q_star < 1.9e-3
    # the lag: the deflection's peak lies downstream of the pressure's
    assert res.x[int(np.argmax(res.deflection))] > res.x_p_max
    again = rollnip.resume(case, res.state)
    assert again is not None and again.q_star == pytest.approx(res.q_star, rel=1e-10)


def test_trace_in_h0_through_zero_gap_and_the_numerics_options():
    case = rollnip.Case(model="lubrication", cover="layer", h0=2e-3, es=1e-4, ratio=0.3,
                        de=1e-2, numerics={"memory": "periodic", "geometry": "ring"})
    tr = rollnip.trace(case, "h0", [1e-3, 0.0, -1e-3])
    assert tr.completed and np.all(np.diff([r.q_star for r in tr.results]) < 0)
    with pytest.raises(rollnip.InputError, match="numerics.memory"):
        rollnip.Case(model="lubrication", cover="layer", numerics={"memory": "forever"})
    with pytest.raises(rollnip.InputError, match="numerics.shear_traction"):
        rollnip.Case(model="lubrication", cover="layer", numerics={"shear_traction": 1})
