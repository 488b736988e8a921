"""Benchmark: a 33-point H0 trace of the exact-layer lubrication cover, against the other
lubrication covers, their reference paths and a baseline of the same equations.

Case: H0/R from +4e-3 to -4e-3 in 33 points, Es = 1e-4, ratio 0.3, De = 1e-2, L/R = 0.05,
extent 0.25, default grid (400 cells); the layer with its defaults (the 2D model's annulus,
relaxed memory, shear traction and surface stretch). Rigid rolls cannot interfere: their
trace is H0/R = 4e-3 .. 1e-4 (33 points).

* fast paths (what ``rollnip`` runs): the layer's Newton steps by Krylov solves (FGMRES)
  with the exact Jacobian product, preconditioned by a single-precision LU refreshed when
  the solves slow down (``lubrication/_layer.py``, ``LayerLinearSolver``); the local covers'
  sparse Jacobian filled into its structure found once and solved as a band
  (``lubrication/_banded.py``).
* reference paths (``rollnip.lubrication._reynolds.reference_paths``), the same equations
  and continuation: the layer's dense exact Jacobian and a dense LU every Newton
  iteration; the local covers' Jacobian assembled from its triplets and SuperLU.
* baseline: the layer's equations, the same grid and the same continuation, but Newton
  with a dense forward-difference Jacobian (one residual per unknown) and a dense LU.

Fast and reference runs alternate (the machine is shared: both see the same load); each
time is the best of ``REPEATS`` runs, the range over them is printed too, the baseline runs
once. ``ref / fast`` is the speed-up of the fast path, ``dq*`` the largest relative q*
difference between the two over the trace.

Run: ``python benchmarks/bench_layer.py`` (prints a table); ``python
benchmarks/bench_layer.py compare`` prints the q* deviation table against the 2D model
(docs/physics.md, section 2.3.1; 2D traces on the default mesh, ~2 min).
BLAS runs on one thread (OPENBLAS_NUM_THREADS=1 unless set): on the 2 shared cores
a threaded BLAS was 3-15x slower for these 400 x 400 matrices.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import time  # noqa: E402
from collections.abc import Callable  # noqa: E402

import numpy as np  # noqa: E402

from rollnip import NipParameters  # noqa: E402
from rollnip.lubrication import LubricationOptions, trace_lubrication  # noqa: E402
from rollnip.lubrication._layer import LayerFlux, LayerLinearSolver  # noqa: E402
from rollnip.lubrication._reynolds import reference_paths  # noqa: E402

VALUES = np.linspace(4e-3, -4e-3, 33)
RIGID_VALUES = np.linspace(4e-3, 1e-4, 33)
BASE = NipParameters(h0=4e-3, es=1e-4, ratio=0.3, de=1e-2, thickness=0.05, extent=0.25)
PLAIN = LubricationOptions(geometry="flat", shear_traction=False, surface_stretch=False)
REPEATS = 7
#: speed targets (ms per point)
TARGETS = {"layer": 20.0, "rigid": 3.0, "spring": 3.0, "sls": 3.0}


def trace(cover: str, options: LubricationOptions | None = None) -> list[float]:
    values = RIGID_VALUES if cover == "rigid" else VALUES
    return [r.q_star for r in trace_lubrication(BASE, cover, "h0", values,
                                                options=options).results]


def reference(fn: Callable[[], list[float]]) -> Callable[[], list[float]]:
    def run() -> list[float]:
        with reference_paths():
            return fn()
    return run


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
        with reference_paths():  # Newton takes LayerFlux.jacobian and a dense LU
            return trace("layer")
    finally:
        LayerFlux.jacobian = original  # type: ignore[method-assign]


def timed(fn: Callable[[], list[float]]) -> tuple[float, list[float]]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def krylov_counts() -> dict[str, int]:
    """What the layer's linear solver did over one trace."""
    solvers: list[LayerLinearSolver] = []
    init = LayerLinearSolver.__init__

    def keep(self: LayerLinearSolver) -> None:
        init(self)
        solvers.append(self)

    LayerLinearSolver.__init__ = keep  # type: ignore[method-assign]
    try:
        trace("layer")
    finally:
        LayerLinearSolver.__init__ = init  # type: ignore[method-assign]
    total: dict[str, int] = {}
    for s in solvers:
        for k, v in s.stats.items():
            total[k] = total.get(k, 0) + v
    return total


def main() -> None:
    rows: list[tuple[str, str, Callable[[], list[float]]]] = [
        ("layer (ring, shear, stretch)", "layer", lambda: trace("layer")),
        ("layer, flat, pressure only", "flat", lambda: trace("layer", PLAIN)),
        ("rigid (H0/R 4e-3 .. 1e-4)", "rigid", lambda: trace("rigid")),
        ("spring (own Es)", "spring", lambda: trace("spring")),
        ("sls (own Es)", "sls", lambda: trace("sls")),
    ]
    for _, _, fn in rows:  # build the kernel tables and the grid's operators once (cached)
        fn()
        reference(fn)()
    fast: dict[str, list[float]] = {}
    ref: dict[str, list[float]] = {}
    q: dict[str, tuple[list[float], list[float]]] = {}
    for _ in range(REPEATS):
        for _, key, fn in rows:
            t, qf = timed(fn)
            fast.setdefault(key, []).append(t)
            t, qr = timed(reference(fn))
            ref.setdefault(key, []).append(t)
            q[key] = (qf, qr)
    t_base, q_base = timed(baseline)
    npts = len(VALUES)
    print(f"33-point H0 trace {VALUES[0]:g} -> {VALUES[-1]:g}, Es=1e-4, ratio=0.3, De=1e-2, "
          f"L/R=0.05, extent 0.25, 400 cells; BLAS threads "
          f"{os.environ.get('OPENBLAS_NUM_THREADS')}; best of {REPEATS} (range), ms per point; "
          f"load average {os.getloadavg()[0]:.2f} at the end")
    print(f"{'run':32s} {'fast':>7s} {'(range)':>13s} {'reference':>9s} {'(range)':>13s} "
          f"{'ref/fast':>8s} {'dq*':>8s} {'target':>14s}")

    def ms(ts: list[float]) -> tuple[float, str]:
        a = 1e3 * np.array(ts) / npts
        return float(a.min()), f"({a.min():.2f}-{a.max():.2f})"

    for name, key, _ in rows:
        f, fr = ms(fast[key])
        r, rr = ms(ref[key])
        qf, qr = q[key]
        dq = float(np.max(np.abs(np.array(qf) / np.array(qr) - 1.0)))
        goal = TARGETS.get(key)
        verdict = "" if goal is None else f"<= {goal:g}: {'met' if f <= goal else 'NOT met'}"
        print(f"{name:32s} {f:7.2f} {fr:>13s} {r:9.2f} {rr:>13s} {r / f:8.2f} {dq:8.1e} "
              f"{verdict:>14s}")
    f_layer = min(fast["layer"])
    dq = float(np.max(np.abs(np.array(q["layer"][0]) / np.array(q_base) - 1.0)))
    print(f"{'baseline: layer, dense FD Jac.':32s} {1e3 * t_base / npts:7.1f} (once; "
          f"{t_base / f_layer:.0f}x the fast layer, {t_base / min(ref['layer']):.0f}x its "
          f"reference; dq* {dq:.1e})")
    counts = krylov_counts()
    print(f"layer's linear solves over one trace: {counts['solves']} solves, "
          f"{counts['krylov_iterations'] / max(counts['solves'] - counts['dense'], 1):.1f} "
          f"FGMRES iterations each, {counts['preconditioners']} preconditioners, "
          f"{counts['dense']} dense (bordered systems and fallbacks)")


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
