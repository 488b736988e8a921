"""Benchmark: the 2D film-splitting meniscus against the submerged 2D nip, rigid rolls.

H0/R = 1e-3, S = 1, Ca = 1, Re = 0, each model on its default mesh, one BLAS thread: a
whole solve (``rollnip.solve`` of the case, start included: the film split builds its
start on a coarse mesh from the lubrication guess, then solves twice on the default
mesh, the second time on the mesh rebuilt around the first meniscus) and one Newton
step at the solution (residual, exact Jacobian, sparse LU and solve), alternating the
two, best and median of REPEAT. The first solve of each (JAX tracing and compilation)
is reported apart. Prints a table; ratios are film-split / submerged in the same run.
Run: ``python benchmarks/bench_meniscus_2d.py`` (~1 min).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import time  # noqa: E402

import numpy as np  # noqa: E402

import rollnip  # noqa: E402
from rollnip.numerics.linear import make_linear_solver  # noqa: E402

REPEAT = 5
CASES = {
    "submerged": rollnip.Case(model="fem", cover="rigid", h0=1e-3),
    "film-split": rollnip.Case(model="fem", cover="rigid", h0=1e-3, ca=1.0,
                               numerics={"outlet": "film-split"}),
}


def _step(name: str, res: rollnip.Result) -> float:
    """One Newton step at the solution [s]."""
    native = res.native
    prob, y = native.problem, native.state
    lin = prob.linear_solver() if name == "film-split" else make_linear_solver("superlu")
    t = time.perf_counter()
    r, jac = prob.residual_and_jacobian(y)
    lin(jac, -r)
    return time.perf_counter() - t


def main() -> None:
    first = {}
    for name, case in CASES.items():
        t = time.perf_counter()
        rollnip.solve(case)
        first[name] = time.perf_counter() - t
    solves: dict[str, list[float]] = {n: [] for n in CASES}
    steps: dict[str, list[float]] = {n: [] for n in CASES}
    results = {}
    for _ in range(REPEAT):
        for name, case in CASES.items():
            t = time.perf_counter()
            results[name] = rollnip.solve(case)
            solves[name].append(time.perf_counter() - t)
            steps[name].append(min(_step(name, results[name]) for _ in range(3)))
    print("| outlet | unknowns | first solve [s] | solve best [s] | solve median [s] | "
          "Newton step best [ms] | q* |")
    print("|---|---|---|---|---|---|---|")
    for name in CASES:
        r = results[name]
        print(f"| {name} | {r.extras['n_unknowns']} | {first[name]:.2f} | "
              f"{min(solves[name]):.2f} | {np.median(solves[name]):.2f} | "
              f"{1e3 * min(steps[name]):.1f} | {r.q_star:.8e} |")
    ratio_solve = min(solves["film-split"]) / min(solves["submerged"])
    ratio_step = min(steps["film-split"]) / min(steps["submerged"])
    fs = results["film-split"]
    print(f"\nfilm-split / submerged: solve {ratio_solve:.2f}, Newton step {ratio_step:.2f}; "
          f"film-split timings of the last solve: "
          + ", ".join(f"{k} {v:.2f} s" for k, v in fs.native.timings.items()))


if __name__ == "__main__":
    main()
