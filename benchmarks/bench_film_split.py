"""Benchmark: the lubrication models' film-split outlet against the submerged nip.

For rigid rolls (H0/R = 1e-3) and the sls base case (H0/R = -2e-3, Es = 1e-4, ratio 0.3,
De = 1e-2), 400 cells, one BLAS thread: a whole ``rollnip.solve`` and one Newton step
(residual, Jacobian and linear solve at the solution) with each outlet, alternating,
best and median of REPEAT. The film-split Jacobian is the submerged one with the cut
cell's row, the separation row and the meniscus column spliced in, solved by SuperLU
(the submerged local covers use the band solver). Prints a table; the ratios are
film-split / submerged in the same run. Run: ``python benchmarks/bench_film_split.py``
(~10 s).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import time  # noqa: E402

import numpy as np  # noqa: E402

import rollnip  # noqa: E402
from rollnip.lubrication import LubricationOptions, LubricationProblem  # noqa: E402

REPEAT = 21
CASES = {"rigid, H0/R = 1e-3": {"cover": "rigid", "h0": 1e-3},
         "sls base case": {"cover": "sls"}}
OUTLETS = ("submerged", "film-split")


def _step(case: rollnip.Case, res: rollnip.Result) -> float:
    """One Newton step at the solution: residual, Jacobian, linear solve [s]."""
    native = res.native
    prob = LubricationProblem.for_nip(native.params, str(case.cover),
                                      LubricationOptions(outlet=case.numerics["outlet"]))
    y = native.state
    t = time.perf_counter()
    r = prob.residual(y, native.params)
    J = prob.newton_jacobian(y, native.params)
    prob.linear_solver(J, r)
    return time.perf_counter() - t


def main() -> None:
    print("| case | outlet | solve best [ms] | solve median [ms] | Newton step best [ms] | "
          "q* | film_a |")
    print("|---|---|---|---|---|---|---|")
    for label, kw in CASES.items():
        cases = {o: rollnip.Case(numerics={"outlet": o}, **kw) for o in OUTLETS}
        times: dict[str, list[float]] = {o: [] for o in OUTLETS}
        steps: dict[str, list[float]] = {o: [] for o in OUTLETS}
        results = {o: rollnip.solve(c) for o, c in cases.items()}  # warm
        for _ in range(REPEAT):
            for o, c in cases.items():
                t = time.perf_counter()
                results[o] = rollnip.solve(c)
                times[o].append(time.perf_counter() - t)
                steps[o].append(_step(c, results[o]))
        for o in OUTLETS:
            r = results[o]
            film = r.extras.get("film_a")
            print(f"| {label} | {o} | {1e3 * min(times[o]):.2f} | "
                  f"{1e3 * float(np.median(times[o])):.2f} | {1e3 * min(steps[o]):.3f} | "
                  f"{r.q_star:.6e} | {'-' if film is None else f'{film:.6e}'} |")
        ratio = min(times["film-split"]) / min(times["submerged"])
        step = min(steps["film-split"]) / min(steps["submerged"])
        print(f"| {label} | film-split / submerged | {ratio:.2f} | | {step:.2f} | | |")


if __name__ == "__main__":
    main()
