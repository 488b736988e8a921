"""Benchmark of the coupled nip (rollnip.ehl): the base case and the Fig. 5 curve.

Usage: python benchmarks/bench_ehl.py [coarse|default|fine] [n_gaps]

Prints the base case (H0/R = -2e-3, Es = 1e-4, ratio 0.3, De = 1e-2, L/R = 0.05)
with the time per Newton step split into element arrays (liquid, shape, cover
kernels), assembly, factorisation and back-solve, then the elastic Fig. 5 curve
(q* vs H0/R from 5e-3 to -5e-3, Es = 1e-4) and the peak memory.
"""

from __future__ import annotations

import resource
import sys
import time

import numpy as np

from rollnip.ehl import trace_nip


def main() -> None:
    mesh = sys.argv[1] if len(sys.argv) > 1 else "default"
    n_gaps = int(sys.argv[2]) if len(sys.argv) > 2 else 31
    t0 = time.perf_counter()
    tr = trace_nip([4e-3, -2e-3], 1e-4, ratio=0.3, de=1e-2, mesh=mesh)
    t1 = time.perf_counter()
    r = tr.results[-1]
    P = r.problem
    assert P is not None and r.state is not None
    # one Newton step at the converged base case, split
    P.timings.clear()
    sol = P.linear_solver()
    ts = time.perf_counter()
    res, jac = P.residual_and_jacobian(r.state, r.h0)
    sol(jac, -res)
    step = time.perf_counter() - ts
    tm = dict(P.timings)
    print(f"mesh {mesh}: {P.n} unknowns (liquid {P.n_liquid}, cover {P.n_cover}), "
          f"nnz {jac.nnz}")
    print(f"base case q* = {r.q_star:.6e}, load = {r.load:.6g}, p_max = {r.p_max:.6g}, "
          f"film_min = {r.h_min:.4e}, nip_width = {r.nip_width:.4f}; trace {t1 - t0:.2f} s "
          f"({tr.steps} steps)")
    print(f"Newton step {step:.3f} s: element arrays {tm.get('element_arrays', 0):.3f}, "
          f"assembly {tm.get('assembly', 0):.3f}, factor {tm.get('factor', 0):.3f}, "
          f"back-solve+check {tm.get('backsolve', 0):.3f}; step/factor "
          f"{step / max(tm.get('factor', 1e-9), 1e-9):.2f}")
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
