"""Study: where does the exact-layer lubrication cover reproduce the 2D model?

The q* deviation of the ``layer`` cover from the 2D model over H0/R x Es: elastic cover
(De = inf), ratio 0, L/R = 0.05, extent 0.45 for both (the 2D model's default, free
cover ends); H0/R from 5e-3 to -5e-3 in 11 traced values, Es in (1e-5, 3e-5, 1e-4,
3e-4); the 2D model on the default mesh.

Writes docs/figures/layer_validity.csv (h0, es, q_star_2d, q_star_layer, deviation,
max_strain_2d; deviation = q*_layer / q*_2D - 1, empty where either model failed) and
docs/figures/layer_validity.png (deviation in % against H0/R, one curve per Es, with the
2D model's max strain marked where it crosses 5%, 10% and 20%).

Run: ``python benchmarks/study_layer_validity.py [coarse]`` (~1-2 min on the default mesh;
``coarse`` uses the coarse mesh). See docs/physics.md, section 2.3.1.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import csv  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

import rollnip  # noqa: E402
from rollnip._plotting import _figure, _save  # noqa: E402

H0 = [float(v) for v in np.round(np.linspace(5e-3, -5e-3, 11), 12)]
ES = (1e-5, 3e-5, 1e-4, 3e-4)
GROUPS: dict[str, Any] = {"ratio": 0.0, "de": float("inf"), "thickness": 0.05,
                          "extent": 0.45}
STRAINS = (0.05, 0.10, 0.20)
FIGURES = Path(__file__).resolve().parents[1] / "docs" / "figures"


def by_h0(trace: Any) -> dict[float, Any]:
    return {round(r.case.h0, 12): r for r in trace.results}


def compute(mesh: str) -> list[dict[str, float]]:
    rows = []
    for es in ES:
        t0 = time.perf_counter()
        fem = rollnip.trace(rollnip.Case(model="fem", cover="elastic", h0=H0[0], es=es,
                                         numerics={"mesh": mesh}, **GROUPS),
                            "h0", H0, raise_on_failure=False)
        lay = rollnip.trace(rollnip.Case(model="lubrication", cover="layer", h0=H0[0], es=es,
                                         **GROUPS),
                            "h0", H0, raise_on_failure=False)
        a, b = by_h0(fem), by_h0(lay)
        for h0 in H0:
            ra, rb = a.get(round(h0, 12)), b.get(round(h0, 12))
            q2 = ra.q_star if ra is not None else math.nan
            ql = rb.q_star if rb is not None else math.nan
            strain = float(ra.extras["max_strain"]) if ra is not None else math.nan
            rows.append({"h0": h0, "es": es, "q_star_2d": q2, "q_star_layer": ql,
                         "deviation": ql / q2 - 1.0, "max_strain_2d": strain})
        print(f"Es = {es:g}: 2D {len(a)}/{len(H0)}, layer {len(b)}/{len(H0)} points, "
              f"{time.perf_counter() - t0:.1f} s", flush=True)
    return rows


def write_csv(rows: list[dict[str, float]], path: Path) -> None:
    keys = ("h0", "es", "q_star_2d", "q_star_layer", "deviation", "max_strain_2d")
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(keys)
        for r in rows:
            w.writerow(["" if math.isnan(r[k]) else f"{r[k]:.8g}" for k in keys])


def plot(rows: list[dict[str, float]], path: Path, mesh: str) -> None:
    fig = _figure(7.0, 4.8)
    ax = fig.add_subplot()
    markers = {0.05: "o", 0.10: "s", 0.20: "^"}
    for es in ES:
        sel = [r for r in rows if r["es"] == es and not math.isnan(r["deviation"])]
        h = np.array([r["h0"] for r in sel])
        d = 100.0 * np.array([r["deviation"] for r in sel])
        s = np.array([r["max_strain_2d"] for r in sel])
        (line,) = ax.plot(h, d, "-", marker=".", label=f"Es = {es:g}")
        for level in STRAINS:  # first crossing of the strain level along the trace
            for i in range(len(s) - 1):
                if (s[i] - level) * (s[i + 1] - level) <= 0.0 and s[i] != s[i + 1]:
                    t = (level - s[i]) / (s[i + 1] - s[i])
                    ax.plot(h[i] + t * (h[i + 1] - h[i]), d[i] + t * (d[i + 1] - d[i]),
                            markers[level], color=line.get_color(), mfc="white", ms=7)
                    break
    for level, m in markers.items():
        ax.plot([], [], m, color="k", mfc="white", label=f"2D max strain {100 * level:.0f}%")
    ax.axhspan(-0.5, 0.5, color="0.85", zorder=0, label="|deviation| < 0.5%")
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_xlabel("H0/R")
    ax.set_ylabel("q*(layer) / q*(2D) - 1  [%]")
    ax.set_title(f"layer cover vs 2D model: elastic, ratio 0, L/R = 0.05, extent 0.45 "
                 f"({mesh} mesh)", fontsize=9)
    ax.invert_xaxis()
    ax.legend(fontsize=8)
    _save(fig, path)


def main() -> None:
    mesh = "coarse" if sys.argv[1:] == ["coarse"] else "default"
    rows = compute(mesh)
    write_csv(rows, FIGURES / "layer_validity.csv")
    plot(rows, FIGURES / "layer_validity.png", mesh)
    print(f"{'Es':>8s} {'H0/R':>10s} {'2D q*':>12s} {'layer q*':>12s} {'dev':>8s} {'strain':>7s}")
    for r in rows:
        print(f"{r['es']:8.0e} {r['h0']:10.3e} {r['q_star_2d']:12.5e} {r['q_star_layer']:12.5e} "
              f"{100 * r['deviation']:+7.2f}% {r['max_strain_2d']:7.3f}")


if __name__ == "__main__":
    main()
