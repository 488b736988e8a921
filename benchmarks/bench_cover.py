"""Benchmark of the rolling-cover Newton solve: sizes, laws, solvers and where the time goes.

Run: ``python benchmarks/bench_cover.py [--quick]``. For each mesh and cover law
(Christensen with K relaxation modes, neo-Hookean, Mooney-Rivlin) it solves the
annulus (L/R = 0.05) under a nip-like pressure bump and prints unknowns, Jacobian
non-zeros, Newton iterations and the time per Newton step split into residual,
Jacobian (kernel + assembly) and the checked sparse solve
(:meth:`RollingCoverProblem.linear_solver`), after one warm-up solve (JAX
compilation). Then the linear solve of the converged Jacobian with SuperLU COLAMD
(the cover's solver) against SuperLU NATURAL on the station (band) order
(:meth:`RollingCoverProblem.station_keys`), interleaved medians.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from rollnip import newton
from rollnip.cover import (
    CoverLaw,
    MooneyRivlin,
    NeoHookean,
    PronySeries,
    RollingCoverProblem,
    cover_mesh,
)
from rollnip.numerics.linear import LinearSolver, vector_norm


def _law(K: int | str) -> CoverLaw | PronySeries:
    if K == "nh":
        return NeoHookean(1.0)
    if K == "mr":
        return MooneyRivlin(0.3, 0.2)
    des = tuple(np.logspace(-2, 0, int(K))) if K else ()
    return PronySeries.from_ratio(0.3, des) if K else PronySeries(1.0)


def run(n_t: int, n_r: int, K: int | str) -> dict[str, float]:
    mesh = cover_mesh(0.05, n_t, n_r, extent=0.5, nip_length=0.05)
    t0 = time.perf_counter()
    prob = RollingCoverProblem(mesh, _law(K), lambda s: 0.2 * np.exp(-((s / 0.05) ** 2)))
    setup = time.perf_counter() - t0
    lin = prob.linear_solver()
    newton(prob.residual, prob.jacobian, prob.initial_guess(), linear_solver=lin)  # compile
    t0 = time.perf_counter()
    res = newton(prob.residual, prob.jacobian, prob.initial_guess(),
                 admissible=prob.admissible, linear_solver=lin, norm=vector_norm)
    total = time.perf_counter() - t0
    it = max(res.iterations, 1)
    nnz = prob.jacobian(res.x).nnz
    return {"elements": mesh.n_elements, "K": K, "unknowns": prob.n, "nnz": nnz,
            "iterations": res.iterations, "setup": setup,
            "residual": res.timings["residual"] / it, "jacobian": res.timings["jacobian"] / it,
            "solve": res.timings["solve"] / it, "total": total / it,
            "converged": float(res.converged), "x": res.x, "problem": prob}


def solvers(prob: RollingCoverProblem, x: np.ndarray, repeat: int = 11) -> tuple[float, float]:
    """Median seconds of the checked solve: COLAMD against NATURAL on the band order."""
    r, J = prob.residual_and_jacobian(x)
    band = LinearSolver("superlu", permutation=np.argsort(prob.station_keys(), kind="stable"))
    colamd = prob.linear_solver()
    t: dict[str, list[float]] = {"colamd": [], "band": []}
    for i in range(repeat):
        for name, s in ((("colamd", colamd), ("band", band)) if i % 2 == 0
                        else (("band", band), ("colamd", colamd))):
            ts = time.perf_counter()
            s(J, -r)
            t[name].append(time.perf_counter() - ts)
    return float(np.median(t["colamd"])), float(np.median(t["band"]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="small cases only")
    args = ap.parse_args()
    cases: list[tuple[int, int, int | str]] = [(50, 2, 1), (50, 2, 3), (50, 2, "mr")] \
        if args.quick else [(50, 2, 0), (50, 2, 1), (50, 2, 3), (50, 2, "nh"), (50, 2, "mr"),
                            (100, 4, 1), (100, 4, "mr"), (200, 4, 1), (200, 8, 1)]
    head = (f"{'ne':>5} {'K':>3} {'unknowns':>9} {'nnz':>9} {'it':>3} {'setup s':>8} "
            f"{'res ms':>8} {'jac ms':>8} {'solve ms':>9} {'step ms':>8} | "
            f"{'colamd ms':>9} {'band ms':>8}")
    print(head)
    print("-" * len(head))
    for n_t, n_r, K in cases:
        r = run(n_t, n_r, K)
        c, b = solvers(r["problem"], r["x"])
        print(f"{r['elements']:>5} {r['K']!s:>3} {r['unknowns']:>9} {r['nnz']:>9} "
              f"{r['iterations']:>3} {r['setup']:>8.2f} {1e3 * r['residual']:>8.1f} "
              f"{1e3 * r['jacobian']:>8.1f} {1e3 * r['solve']:>9.1f} {1e3 * r['total']:>8.1f} | "
              f"{1e3 * c:>9.1f} {1e3 * b:>8.1f}"
              + ("" if r["converged"] else "  (not converged)"))
    print("K: relaxation modes of Christensen's law; nh neo-Hookean, mr Mooney-Rivlin (0.3, 0.2)")


if __name__ == "__main__":
    main()
