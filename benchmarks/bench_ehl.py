"""Benchmark of the coupled nip (rollnip.ehl): the base case and the Fig. 5 curve.

Usage: python benchmarks/bench_ehl.py [coarse|default|fine] [n_gaps]

Prints the base case (H0/R = -2e-3, Es = 1e-4, ratio 0.3, De = 1e-2, L/R = 0.05)
with the time per Newton step split into element arrays (liquid, shape, cover
kernels), assembly, factorisation and back-solve, against the bare SuperLU
factorisation of the same matrix in the same run (medians of interleaved
repeats: the machine is shared), then the elastic Fig. 5 curve
(q* vs H0/R from 5e-3 to -5e-3, Es = 1e-4) and the peak memory.
"""

from __future__ import annotations

import resource
import sys
import time

import numpy as np
import scipy.sparse.linalg as spla

from rollnip.ehl import trace_nip

REPEAT = 25


def main() -> None:
    mesh = sys.argv[1] if len(sys.argv) > 1 else "default"
    n_gaps = int(sys.argv[2]) if len(sys.argv) > 2 else 31
    t0 = time.perf_counter()
    tr = trace_nip([4e-3, -2e-3], 1e-4, ratio=0.3, de=1e-2, mesh=mesh)
    t1 = time.perf_counter()
    r = tr.results[-1]
    P = r.problem
    assert P is not None and r.state is not None
    # Newton steps at the converged base case, split; steps and bare factorisations of
    # the same matrix interleaved (shared noise), medians and minima over REPEAT
    uL, xc = P.split(r.state)
    bottom = P.bottom(r.state, r.h0)
    lq, cov = P.liquid, P.cover
    sol = P.linear_solver()
    res, jac = P.residual_and_jacobian(r.state, r.h0)
    band = P._band_csc(jac)
    parts: dict[str, list[float]] = {k: [] for k in (
        "step", "factor", "liquid", "shape", "cover", "element_arrays", "assembly",
        "factor_in_step", "backsolve")}
    for _ in range(REPEAT):
        P.timings.clear()
        ts = time.perf_counter()
        res, jac = P.residual_and_jacobian(r.state, r.h0)
        sol(jac, -res)
        parts["step"].append(time.perf_counter() - ts)
        for k_in, k_out in (("element_arrays", "element_arrays"), ("assembly", "assembly"),
                            ("factor", "factor_in_step"), ("backsolve", "backsolve")):
            parts[k_out].append(P.timings[k_in])
        ts = time.perf_counter()
        spla.splu(band, permc_spec="NATURAL")
        parts["factor"].append(time.perf_counter() - ts)
        for name, fn in (("liquid", lambda: lq.residual_and_element_jacobians(uL, bottom)),
                         ("shape", lambda: lq.shape_element_jacobians(uL, bottom)),
                         ("cover", lambda: cov.element_arrays(xc))):
            ts = time.perf_counter()
            fn()
            parts[name].append(time.perf_counter() - ts)
    med = {k: float(np.median(v)) for k, v in parts.items()}
    best = {k: float(np.min(v)) for k, v in parts.items()}
    print(f"mesh {mesh}: {P.n} unknowns (liquid {P.n_liquid}, cover {P.n_cover}), "
          f"nnz {jac.nnz}")
    print(f"base case q* = {r.q_star:.6e}, load = {r.load:.6g}, p_max = {r.p_max:.6g}, "
          f"film_min = {r.h_min:.4e}, nip_width = {r.nip_width:.4f}; trace {t1 - t0:.2f} s "
          f"({tr.steps} steps)")
    print(f"Newton step (median of {REPEAT}), seconds:")
    print(f"  {'step':>8} {'elements':>9} {'(liquid':>8} {'shape':>7} {'cover)':>7} "
          f"{'assembly':>9} {'factor':>7} {'backsolve':>10} | {'bare factor':>11} "
          f"{'step/factor':>11}")
    print(f"  {med['step']:8.4f} {med['element_arrays']:9.4f} {med['liquid']:8.4f} "
          f"{med['shape']:7.4f} {med['cover']:7.4f} {med['assembly']:9.4f} "
          f"{med['factor_in_step']:7.4f} {med['backsolve']:10.4f} | {med['factor']:11.4f} "
          f"{med['step'] / med['factor']:11.2f}")
    print(f"  best of {REPEAT}: step {best['step']:.4f}, bare factor {best['factor']:.4f}, "
          f"step/factor {best['step'] / best['factor']:.2f}")
    t2 = time.perf_counter()
    gaps = np.linspace(5e-3, -5e-3, n_gaps)
    curve = trace_nip(gaps, 1e-4, ratio=0.0, mesh=mesh)
    t3 = time.perf_counter()
    print(f"Fig. 5 curve ({n_gaps} gaps, elastic, Es = 1e-4): {t3 - t2:.1f} s, "
          f"{curve.steps} steps, {curve.rejected_steps} rejected")
    for rr in curve.results:
        print(f"  H0/R = {rr.h0:+.5f}  q* = {rr.q_star:.6e}")
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6
    print(f"peak RSS {rss:.2f} GB")


if __name__ == "__main__":
    main()
