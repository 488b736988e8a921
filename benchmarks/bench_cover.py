"""Benchmark of the rolling-cover Newton solve: sizes and where the time goes.

Run: ``python benchmarks/bench_cover.py [--quick]``. For each mesh and number
of relaxation modes K it solves the annulus (L/R = 0.05) under a nip-like
pressure bump and prints unknowns, Jacobian non-zeros, Newton iterations and
the time per Newton step split into residual, Jacobian (kernel + assembly)
and sparse solve (SuperLU), after one warm-up solve (JAX compilation).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from rollnip import newton
from rollnip.cover import PronySeries, RollingCoverProblem, cover_mesh


def run(n_t: int, n_r: int, K: int) -> dict[str, float]:
    mesh = cover_mesh(0.05, n_t, n_r, extent=0.5, nip_length=0.05)
    des = tuple(np.logspace(-2, 0, K)) if K else ()
    mat = PronySeries.from_ratio(0.3, des) if K else PronySeries(1.0)
    t0 = time.perf_counter()
    prob = RollingCoverProblem(mesh, mat, lambda s: 0.2 * np.exp(-((s / 0.05) ** 2)))
    setup = time.perf_counter() - t0
    newton(prob.residual, prob.jacobian, prob.initial_guess())  # warm-up (compile)
    t0 = time.perf_counter()
    res = newton(prob.residual, prob.jacobian, prob.initial_guess(),
                 admissible=prob.admissible)
    total = time.perf_counter() - t0
    it = max(res.iterations, 1)
    nnz = prob.jacobian(res.x).nnz
    return {"elements": mesh.n_elements, "K": K, "unknowns": prob.n_free, "nnz": nnz,
            "iterations": res.iterations, "setup": setup,
            "residual": res.timings["residual"] / it, "jacobian": res.timings["jacobian"] / it,
            "solve": res.timings["solve"] / it, "total": total / it,
            "converged": float(res.converged)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="small cases only")
    args = ap.parse_args()
    cases = [(50, 2, 1), (50, 2, 3)] if args.quick else [
        (50, 2, 0), (50, 2, 1), (50, 2, 3), (100, 4, 1), (200, 4, 1), (200, 8, 1)]
    head = (f"{'ne':>5} {'K':>2} {'unknowns':>9} {'nnz':>9} {'it':>3} {'setup s':>8} "
            f"{'res ms':>8} {'jac ms':>8} {'solve ms':>9} {'step ms':>8}")
    print(head)
    print("-" * len(head))
    for n_t, n_r, K in cases:
        r = run(n_t, n_r, K)
        print(f"{r['elements']:>5} {r['K']:>2} {r['unknowns']:>9} {r['nnz']:>9} "
              f"{r['iterations']:>3} {r['setup']:>8.2f} {1e3 * r['residual']:>8.1f} "
              f"{1e3 * r['jacobian']:>8.1f} {1e3 * r['solve']:>9.1f} {1e3 * r['total']:>8.1f}"
              + ("" if r["converged"] else "  (not converged)"))


if __name__ == "__main__":
    main()
