"""Benchmark: a 33-point H0 sweep of the sls lubrication model, against a baseline.

Case: H0/R from +4e-3 to -4e-3 in 33 points, sls cover, Es = 1e-4, ratio 0.3,
De = 1e-2, extent 0.25, default grid (400 cells).

* rollnip: continuation with the exact sparse Jacobian (filled into its structure found
  once) and a banded LU (``lubrication/_banded.py``).
* reference path (``lubrication._reynolds.reference_paths``): the same, with the Jacobian
  assembled from its triplets and SuperLU every Newton iteration.
* baseline: the same equations, the same grid and the same continuation, but Newton
  with a dense forward-difference Jacobian and a dense LU solve (the straightforward
  way to code it).
* the whole ``rollnip sweep`` process (start-up, solve, CSV, netCDF and PNG), as a user
  runs it.

Run: ``python benchmarks/bench_lubrication.py`` (prints a table; best of 3 runs).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time

import numpy as np

from rollnip import LubricationProblem, NipParameters, trace_lubrication
from rollnip.lubrication import _trace as lc
from rollnip.lubrication._reynolds import reference_paths

VALUES = np.linspace(4e-3, -4e-3, 33)
BASE = NipParameters(h0=4e-3, es=1e-4, ratio=0.3, de=1e-2, extent=0.25)


def dense_fd_jacobian(problem: LubricationProblem):
    def jac(y: np.ndarray, params: NipParameters) -> np.ndarray:
        r0 = problem.residual(y, params)
        out = np.empty((r0.size, y.size))
        for j in range(y.size):
            e = 1.5e-8 * max(abs(y[j]), 1e-3)
            yp = y.copy()
            yp[j] += e
            out[:, j] = (problem.residual(yp, params) - r0) / e
        return out
    return jac


def sweep_rollnip() -> list[float]:
    return [r.q_star for r in trace_lubrication(BASE, "sls", "h0", VALUES).results]


def sweep_reference() -> list[float]:
    with reference_paths():
        return sweep_rollnip()


def sweep_baseline() -> list[float]:
    original = LubricationProblem.jacobian
    LubricationProblem.jacobian = lambda self, y, p: dense_fd_jacobian(self)(y, p)  # type: ignore
    try:
        with reference_paths():  # (a dense Jacobian: LAPACK)
            return [r.q_star for r in lc.trace_lubrication(BASE, "sls", "h0", VALUES).results]
    finally:
        LubricationProblem.jacobian = original  # type: ignore


def best_of(fn, n: int = 3) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def cli_sweep() -> None:
    with tempfile.TemporaryDirectory() as d:
        subprocess.run([sys.executable, "-m", "rollnip", "sweep", "--cover", "sls",
                        "--h0", "4e-3:-4e-3:33", "--es", "1e-4", "--ratio", "0.3",
                        "--de", "1e-2", "--extent", "0.25", "--out", d, "--no-progress"],
                       check=True, capture_output=True)


def main() -> None:
    t_fast, q_fast = best_of(sweep_rollnip, 5)
    t_ref, q_ref = best_of(sweep_reference, 5)
    t_base, q_base = best_of(sweep_baseline, 1)
    t_cli, _ = best_of(cli_sweep)
    dq = float(np.max(np.abs(np.array(q_fast) - np.array(q_base)) / np.array(q_fast)))
    print("33-point H0 sweep, sls, Es=1e-4, ratio=0.3, De=1e-2, extent=0.25, 400 cells")
    print(f"{'run':48s} {'time [s]':>10s}")
    print(f"{'rollnip (sparse exact Jacobian, continuation)':48s} {t_fast:10.3f}")
    dq_ref = float(np.max(np.abs(np.array(q_fast) / np.array(q_ref) - 1.0)))
    print(f"{'reference path (triplets, SuperLU)':48s} {t_ref:10.3f}  ({t_ref / t_fast:.2f}x, "
          f"q* to {dq_ref:.1e})")
    print(f"{'baseline (dense FD Jacobian, same continuation)':48s} {t_base:10.3f}")
    print(f"{'whole `rollnip sweep` process (best of 3)':48s} {t_cli:10.3f}")
    print(f"speed-up over baseline: {t_base / t_fast:.1f}x; max relative q* difference "
          f"{dq:.1e}")
    print(f"targets: sweep < 1 s: {'met' if t_fast < 1 else 'NOT met'}; >= 10x baseline: "
          f"{'met' if t_base / t_fast >= 10 else 'NOT met'}; process < 1.5 s: "
          f"{'met' if t_cli < 1.5 else 'NOT met'}")


if __name__ == "__main__":
    main()
