"""Study: are the thin-layer cover's folds at small gaps physics or numerics?

Thin-layer cover, Es_G = 1e-6, L/R = 0.05, extent 0.25. Continue in H0/R from 5e-3
down to 2e-4 on grids of 200 ... 1600 cells (pseudo-arclength) and report, per grid:
the number of folds met, the largest H0 at which one appears, how far the branch got,
and q* at H0/R = 1.8e-3 (where every grid converges) and at 5e-4.

A physical fold sits at the same H0 on every fine grid; a fold that moves, multiplies
and shrinks under refinement is a discretisation artefact.

Run: ``python benchmarks/study_thin_layer_folds.py`` (minutes).
"""

from __future__ import annotations

import time

import numpy as np

from rollnip import LubricationOptions, NipParameters, trace_lubrication

VALUES = np.round(np.linspace(5e-3, 2e-4, 49), 10)


def main() -> None:
    print(f"{'cells':>6s} {'folds':>6s} {'first fold H0':>14s} {'reached H0':>11s} "
          f"{'q*(1.8e-3)':>11s} {'q*(5e-4)':>11s} {'time [s]':>9s}")
    for n in (200, 400, 800, 1600):
        t0 = time.perf_counter()
        b = trace_lubrication(NipParameters(h0=5e-3, es=1e-6), "thin-layer", "h0", VALUES,
                              options=LubricationOptions(n_cells=n))
        q = {round(r.params.h0, 10): r.q_star for r in b.results}
        folds = b.continuation.folds
        print(f"{n:6d} {len(folds):6d} {max(folds) if folds else float('nan'):14.4e} "
              f"{b.results[-1].params.h0:11.2e} {q.get(1.8e-3, float('nan')):11.6g} "
              f"{q.get(5e-4, float('nan')):11.6g} {time.perf_counter() - t0:9.1f}")


if __name__ == "__main__":
    main()
