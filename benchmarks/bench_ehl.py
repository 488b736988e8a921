"""Benchmark of the coupled nip (rollnip.ehl): the base case, the cover laws, the Fig. 5 curve.

Usage: python benchmarks/bench_ehl.py [coarse|default|fine] [n_gaps] [--no-laws]

Prints the base case (H0/R = -2e-3, Es = 1e-4, ratio 0.3, De = 1e-2, L/R = 0.05)
with the time per Newton step split into element arrays (liquid, shape, cover
kernels), assembly, factorisation and back-solve with its residual check
(rollnip.numerics.linear, its default backend), against the bare factorisation of
the same matrix by that backend and by SuperLU NATURAL in the same run (medians of
interleaved repeats: the machine is shared);
then the cover's element arrays at the same state for each cover law (Christensen's
hand-written Jacobian, the jacfwd path of Christensen, neo-Hookean and
Mooney-Rivlin laws) and the Mooney-Rivlin base case; then the elastic Fig. 5 curve
(q* vs H0/R from 5e-3 to -5e-3, Es = 1e-4) three times, in seconds and in yardsticks
(``bench_process.py``'s bare SuperLU factorisation of the 40k strip Laplacian, best of
the ones measured before each run: the machine's speed here varies by 1.5x between
hours), with its Newton iterations, and the peak memory.
"""

from __future__ import annotations

import resource
import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse.linalg as spla

sys.path.insert(0, str(Path(__file__).parent))
from bench_process import yardstick  # noqa: E402

from rollnip.cover import MooneyRivlin, NeoHookean, RollingCoverProblem
from rollnip.ehl import solve_nip, trace_nip
from rollnip.numerics.linear import SELF_ORDERING, default_solver, factorizer

REPEAT = 25
CURVE_REPEAT = 3


def _median_ms(fn, repeat: int = 15) -> tuple[float, float]:
    fn()  # compile / warm
    t = []
    for _ in range(repeat):
        ts = time.perf_counter()
        fn()
        t.append(time.perf_counter() - ts)
    return 1e3 * float(np.median(t)), 1e3 * float(np.min(t))


def cover_laws(problem, x_cover: np.ndarray, mesh: str) -> None:
    """Cover element arrays (residual + Jacobian, 240 elements on default) for each law."""
    sector = problem.cover.mesh
    print("cover element arrays at the base case (median / best of 15, ms):")
    general = RollingCoverProblem(sector, problem.law, element_jacobian="ad")
    rows = [("Christensen, hand-written (fast path)",
             lambda: problem.cover.element_arrays(x_cover)),
            ("Christensen, jacfwd (general path)", lambda: general.element_arrays(x_cover))]
    for name, law in (("neo-Hookean, jacfwd", NeoHookean(1.0)),
                      ("Mooney-Rivlin, jacfwd", MooneyRivlin(0.3, 0.2))):
        other = RollingCoverProblem(sector, law)
        x = other.initial_guess()
        n_u = other.n_u
        x[:n_u] = x_cover[:n_u]  # the same displacements (no histories for these laws)
        rows.append((name, lambda other=other, x=x: other.element_arrays(x)))
    for name, fn in rows:
        med, best = _median_ms(fn)
        print(f"  {name:<40} {med:7.2f} {best:7.2f}")
    t0 = time.perf_counter()
    mr = solve_nip(-2e-3, 1e-4, mesh=mesh, law=MooneyRivlin(0.3, 0.2))
    print(f"Mooney-Rivlin (0.3, 0.2) base case: q* = {mr.q_star:.6e}, "
          f"{time.perf_counter() - t0:.2f} s (trace from 4e-3, compile included)")


def main() -> None:
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    mesh = args[0] if args else "default"
    n_gaps = int(args[1]) if len(args) > 1 else 31
    t0 = time.perf_counter()
    tr = trace_nip([4e-3, -2e-3], 1e-4, ratio=0.3, de=1e-2, mesh=mesh)
    t1 = time.perf_counter()
    r = tr.results[-1]
    problem = r.problem
    assert problem is not None and r.state is not None
    # Newton steps at the converged base case, split; steps and bare factorisations of
    # the same matrix interleaved (shared noise), medians and minima over REPEAT
    u_liquid, x_cover = problem.split(r.state)
    bottom = problem.bottom(r.state, r.h0)
    liquid, cover = problem.liquid, problem.cover
    solver = problem.linear_solver()
    res, jac = problem.residual_and_jacobian(r.state, r.h0)
    band = solver.ordered(jac)  # the station-ordered CSC SuperLU factorises
    default = default_solver()
    bare_default = factorizer(default)  # PARDISO: its analysis done once, below
    own = jac if default in SELF_ORDERING else band
    bare_default(own)
    parts: dict[str, list[float]] = {k: [] for k in (
        "step", "factor", "default_factor", "liquid", "shape", "cover", "element_arrays",
        "assembly", "factor_in_step", "backsolve", "check")}
    for _ in range(REPEAT):
        problem.timings.clear()
        ts = time.perf_counter()
        res, jac = problem.residual_and_jacobian(r.state, r.h0)
        solver(jac, -res)
        parts["step"].append(time.perf_counter() - ts)
        for k_in, k_out in (("element_arrays", "element_arrays"), ("assembly", "assembly"),
                            ("factor", "factor_in_step"), ("backsolve", "backsolve"),
                            ("check", "check")):
            parts[k_out].append(problem.timings[k_in])
        ts = time.perf_counter()
        spla.splu(band, permc_spec="NATURAL")
        parts["factor"].append(time.perf_counter() - ts)
        ts = time.perf_counter()
        bare_default(own)
        parts["default_factor"].append(time.perf_counter() - ts)
        for name, fn in (("liquid", lambda: liquid.residual_and_element_jacobians(u_liquid,
                                                                                  bottom)),
                         ("shape", lambda: liquid.shape_element_jacobians(u_liquid, bottom)),
                         ("cover", lambda: cover.element_arrays(x_cover))):
            ts = time.perf_counter()
            fn()
            parts[name].append(time.perf_counter() - ts)
    med = {k: float(np.median(v)) for k, v in parts.items()}
    best = {k: float(np.min(v)) for k, v in parts.items()}
    print(f"mesh {mesh}: {problem.n} unknowns (liquid {problem.n_liquid}, cover "
          f"{problem.n_cover}), nnz {jac.nnz}")
    print(f"base case q* = {r.q_star:.6e}, load = {r.load:.6g}, p_max = {r.p_max:.6g}, "
          f"film_min = {r.h_min:.4e}, nip_width = {r.nip_width:.4f}; trace {t1 - t0:.2f} s "
          f"({tr.steps} steps)")
    print(f"Newton step (median of {REPEAT}), seconds; the solver {solver.backend}, bare "
          f"factorisations by it and by SuperLU NATURAL:")
    print(f"  {'step':>8} {'elements':>9} {'(liquid':>8} {'shape':>7} {'cover)':>7} "
          f"{'assembly':>9} {'factor':>7} {'solve+check':>11} | {'bare own':>9} "
          f"{'SuperLU':>8} {'step/own':>9}")
    print(f"  {med['step']:8.4f} {med['element_arrays']:9.4f} {med['liquid']:8.4f} "
          f"{med['shape']:7.4f} {med['cover']:7.4f} {med['assembly']:9.4f} "
          f"{med['factor_in_step']:7.4f} {med['backsolve'] + med['check']:11.4f} | "
          f"{med['default_factor']:9.4f} {med['factor']:8.4f} "
          f"{med['step'] / med['default_factor']:9.2f}")
    print(f"  best of {REPEAT}: step {best['step']:.4f}, bare own factor "
          f"{best['default_factor']:.4f}, SuperLU {best['factor']:.4f}, step/own "
          f"{best['step'] / best['default_factor']:.2f}")
    if "--no-laws" not in sys.argv:
        cover_laws(problem, x_cover, mesh)
    gaps = np.linspace(5e-3, -5e-3, n_gaps)
    times, units = [], []
    for _ in range(CURVE_REPEAT):  # the first run compiles the elastic cover's kernels
        units.append(yardstick())
        t2 = time.perf_counter()
        curve = trace_nip(gaps, 1e-4, ratio=0.0, mesh=mesh)
        times.append(time.perf_counter() - t2)
    unit = min(units)
    pts = curve.results
    print(f"Fig. 5 curve ({n_gaps} gaps, elastic, Es = 1e-4): runs "
          f"{', '.join(f'{t:.2f}' for t in times)} s (the first compiles), best "
          f"{min(times):.2f} s = {min(times) / unit:.0f} yardsticks of {1e3 * unit:.1f} ms; "
          f"{curve.steps} steps, {curve.rejected_steps} rejected, "
          f"{sum(r.newton.iterations for r in pts)} Newton iterations, "
          f"{sum(r.newton.factorizations for r in pts)} of them with a fresh Jacobian")
    for rr in curve.results:
        print(f"  H0/R = {rr.h0:+.5f}  q* = {rr.q_star:.6e}")
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6
    print(f"peak RSS {rss:.2f} GB")


if __name__ == "__main__":
    main()
