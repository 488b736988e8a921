"""Benchmark: a 1,000-point lubrication study, serial vs local processes vs local Dask.

sls cover, H0/R from +4e-3 to -4e-3 (20 values) x Es (5 values) x De (10 values):
50 branches of 20 points, each branch by continuation. Prints points per second
and the parallel efficiency (speed-up / workers) of each engine against serial, all
in the same run. Run: ``python benchmarks/bench_study.py``.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from rollnip import NipParameters, StudySpec, run_study

SPEC = StudySpec(
    cover="sls",
    grid={"h0": tuple(np.linspace(4e-3, -4e-3, 20)),
          "es": (1e-5, 2e-5, 5e-5, 1e-4, 2e-4),
          "de": tuple(np.logspace(-3, 0, 10))},
    base=NipParameters(ratio=0.3),
)


def main() -> None:
    rows = []
    q = {}
    for engine, workers in (("serial", None), ("processes", 2), ("dask", 2)):
        with tempfile.TemporaryDirectory() as d:
            res = run_study(SPEC, Path(d), engine=engine, workers=workers, progress=False,
                            plot=False)
            from rollnip import open_study

            q[engine] = open_study(d)["q_star"].values
        rows.append((engine, workers or 1, res.done, res.failed, res.wall_time))
    t_serial = rows[0][4]
    print(f"1,000-point sls study ({SPEC.shape} grid, 50 branches), 2 cores")
    print(f"{'engine':12s} {'workers':>7s} {'done':>5s} {'failed':>6s} {'time [s]':>9s} "
          f"{'points/s':>9s} {'speed-up':>8s} {'efficiency':>10s}")
    for engine, w, done, failed, t in rows:
        print(f"{engine:12s} {w:7d} {done:5d} {failed:6d} {t:9.2f} {done / t:9.1f} "
              f"{t_serial / t:8.2f} {t_serial / t / w:10.2f}")
    same = all(np.array_equal(q["serial"], q[e], equal_nan=True) for e in q)
    print(f"identical q* on every engine: {same}")


if __name__ == "__main__":
    main()
