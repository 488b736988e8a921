"""Benchmark: a 33-point H0 trace of the exact-layer lubrication cover, against the other
lubrication covers and a baseline of the same equations.

Case: H0/R from +4e-3 to -4e-3 in 33 points, Es = 1e-4, ratio 0.3, De = 1e-2, L/R = 0.05,
extent 0.25, default grid (400 cells); the layer with its defaults (the 2D model's annulus,
relaxed memory, shear traction and surface stretch).

* layer: continuation with the exact dense Jacobian and LAPACK's LU.
* layer, flat and plain: the flat layer loaded by the pressure only (no corrections).
* spring, sls: their own Es (mu V/(K R^2)), exact sparse Jacobian, SuperLU.
* baseline: the layer's equations, the same grid and the same continuation, but Newton
  with a dense forward-difference Jacobian (one residual per unknown) and a dense LU.

Run: ``python benchmarks/bench_layer.py`` (prints a table; best of 3 runs, the baseline
once); ``python benchmarks/bench_layer.py compare`` prints the q* deviation table against
the 2D model (docs/physics.md, section 2.3.1; 2D traces on the default mesh, ~2 min).
BLAS runs on one thread (OPENBLAS_NUM_THREADS=1 unless set): on the 2 shared cores
a threaded BLAS was 3-15x slower for these 400 x 400 matrices.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import time  # noqa: E402

import numpy as np  # noqa: E402

from rollnip import NipParameters  # noqa: E402
from rollnip.lubrication import LubricationOptions, trace_lubrication  # noqa: E402
from rollnip.lubrication._layer import LayerFlux  # noqa: E402

VALUES = np.linspace(4e-3, -4e-3, 33)
BASE = NipParameters(h0=4e-3, es=1e-4, ratio=0.3, de=1e-2, thickness=0.05, extent=0.25)
PLAIN = LubricationOptions(geometry="flat", shear_traction=False, surface_stretch=False)


def trace(cover: str, options: LubricationOptions | None = None) -> list[float]:
    return [r.q_star for r in trace_lubrication(BASE, cover, "h0", VALUES,
                                                options=options).results]


def fd_jacobian(self: LayerFlux, y, g_nodes, g_gauss, ops, speed_ratio) -> np.ndarray:
    r0 = self.residual(y, g_nodes, g_gauss, ops, speed_ratio)
    out = np.empty((r0.size, y.size))
    for j in range(y.size):
        e = 1.5e-8 * max(abs(y[j]), 1e-3)
        yp = y.copy()
        yp[j] += e
        out[:, j] = (self.residual(yp, g_nodes, g_gauss, ops, speed_ratio) - r0) / e
    return out


def baseline() -> list[float]:
    original = LayerFlux.jacobian
    LayerFlux.jacobian = fd_jacobian  # type: ignore[method-assign]
    try:
        return trace("layer")
    finally:
        LayerFlux.jacobian = original  # type: ignore[method-assign]


def best_of(fn, n: int = 3) -> tuple[float, list[float]]:
    best, out = float("inf"), []
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    trace("layer")  # build the kernel tables and the grid's operators once (cached)
    trace("layer", PLAIN)
    rows = [("layer (ring, shear, stretch; exact dense Jacobian)", lambda: trace("layer"), 3),
            ("layer, flat, pressure only", lambda: trace("layer", PLAIN), 3),
            ("sls (own Es; sparse Jacobian)", lambda: trace("sls"), 3),
            ("spring (own Es; sparse Jacobian)", lambda: trace("spring"), 3),
            ("baseline: layer equations, dense FD Jacobian", baseline, 1)]
    results = [(name, *best_of(fn, n)) for name, fn, n in rows]
    t_layer = results[0][1]
    npts = len(VALUES)
    print(f"33-point H0 trace {VALUES[0]:g} -> {VALUES[-1]:g}, Es=1e-4, ratio=0.3, De=1e-2, "
          "L/R=0.05, extent 0.25, 400 cells; BLAS threads "
          f"{os.environ.get('OPENBLAS_NUM_THREADS')}")
    print(f"{'run':52s} {'total [s]':>10s} {'per point [ms]':>15s} {'/ layer':>8s} "
          f"{'q*(-4e-3)':>11s}")
    for name, t, q in results:
        print(f"{name:52s} {t:10.3f} {1e3 * t / npts:15.1f} {t / t_layer:8.2f} {q[-1]:11.5e}")
    q_layer, q_base = np.array(results[0][2]), np.array(results[-1][2])
    dq = float(np.max(np.abs(q_layer - q_base) / q_layer))
    print(f"baseline / layer: {results[-1][1] / t_layer:.1f}x; max relative q* difference "
          f"{dq:.1e}; target <= 20 ms per point: "
          f"{'met' if 1e3 * t_layer / npts <= 20 else 'NOT met'}")


SERIES = {  # the 2D comparison: Fig. 5's elastic curves and the base case
    "Es = 1e-5, elastic (ratio 0)": {"es": 1e-5, "ratio": 0.0, "de": float("inf")},
    "Es = 1e-4, elastic (ratio 0)": {"es": 1e-4, "ratio": 0.0, "de": float("inf")},
    "base case, viscoelastic": {"es": 1e-4, "ratio": 0.3, "de": 1e-2},
}


def compare() -> None:
    import rollnip

    h0 = [float(v) for v in np.linspace(5e-3, -5e-3, 31)]
    print("q* of the layer cover against the 2D model (default mesh), extent 0.3, L/R = 0.05")
    print(f"{'series':32s} {'H0/R':>10s} {'2D q*':>12s} {'strain':>7s} {'layer q*':>12s} "
          f"{'dev':>8s}")
    for name, groups in SERIES.items():
        cover = "elastic" if groups["de"] == float("inf") else "viscoelastic"
        fem = rollnip.trace(rollnip.Case(model="fem", cover=cover, h0=h0[0], thickness=0.05,
                                         numerics={"mesh": "default"}, **groups), "h0", h0)
        lay = rollnip.trace(rollnip.Case(model="lubrication", cover="layer", h0=h0[0],
                                         thickness=0.05, extent=0.3, **groups), "h0", h0)
        worst = 0.0
        for a, b in zip(fem.results, lay.results, strict=True):
            dev = b.q_star / a.q_star - 1.0
            strain = float(a.extras["max_strain"])
            if strain < 0.05:
                worst = max(worst, abs(dev))
            print(f"{name:32s} {a.case.h0:10.3e} {a.q_star:12.5e} {strain:7.3f} "
                  f"{b.q_star:12.5e} {100 * dev:+7.2f}%")
        print(f"{name}: largest |deviation| where the 2D max strain < 5%: {100 * worst:.2f}% "
              f"(target 0.5%: {'met' if worst <= 5e-3 else 'NOT met'})")


if __name__ == "__main__":
    import sys

    compare() if sys.argv[1:] == ["compare"] else main()
