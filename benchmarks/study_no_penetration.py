"""No liquid through the cover surface: section fluxes and q* with and without the constraint.

Usage: python benchmarks/study_no_penetration.py [meshes...]   (default: coarse default fine)

For the paper's base case (H0/R = -2e-3, Es = 1e-4, ratio 0.3, De = 1e-2, L/R = 0.05)
and a deep interference (H0/R = -5e-3), on each mesh: q*, the spread of the flux
through the element-end sections (max - min over q*), the load, p_max and the Newton
iterations of the landing, with the zero-flux interface (default) and with the plain
projection of the cover's velocity (`no_penetration=False`, the earlier model). Then
Richardson estimates of q*'s mesh error (ratio 2 meshes) for both. Prints a table and
writes docs/figures/no_penetration.csv.
"""

from __future__ import annotations

import csv
import sys
import time
from pathlib import Path

import numpy as np

from rollnip.ehl import CoupledNipProblem, newton_at, nip_mesh_spec
from rollnip.ehl._solve import DEFAULT_NEWTON, _result, make_law
from rollnip.numerics.continuation import ContinuationOptions, continuation

OUT = Path(__file__).resolve().parents[1] / "docs" / "figures" / "no_penetration.csv"
GAPS = (-2e-3, -5e-3)


def branch(mesh: str, no_penetration: bool) -> list:
    law = make_law("viscoelastic", 0.3, 1e-2, None, None)
    problem = CoupledNipProblem(nip_mesh_spec(mesh), 0.05, law, 1e-4,
                                no_penetration=no_penetration)
    res = newton_at(problem, 4e-3, problem.initial_state())
    assert res.converged, res.message
    out = []
    opts = ContinuationOptions(initial_step=0.1, max_step=0.5, min_step=1e-4,
                               newton=DEFAULT_NEWTON, easy_iterations=5, rescale_state=True)
    tr = continuation(problem.residual, problem.jacobian, problem.dF_dh0, res.x, 4e-3,
                      list(GAPS), opts, admissible=problem.admissible,
                      linear_solver=problem.linear_solver(),
                      y_scale=float(np.linalg.norm(res.x)))
    assert tr.completed, tr.message
    for pt in tr.points:
        r = _result(problem, pt.y, pt.lam, pt.newton, "viscoelastic", {})
        out.append((r, problem.n))
    return out


def main() -> None:
    meshes = sys.argv[1:] or ["coarse", "default", "fine"]
    rows = []
    for mesh in meshes:
        for npen in (True, False):
            t0 = time.perf_counter()
            results = branch(mesh, npen)
            dt = time.perf_counter() - t0
            for r, n in results:
                rows.append({"mesh": mesh, "no_penetration": int(npen), "h0": r.h0,
                             "unknowns": n, "q_star": r.q_star,
                             "q_star_spread": float(np.ptp(r.q_star_sections) / r.q_star),
                             "load": r.load, "p_max": r.p_max,
                             "newton_iterations": r.newton_iterations,
                             "branch_seconds": round(dt, 2)})
    print(f"{'mesh':>8} {'zero-flux':>9} {'H0/R':>8} {'unknowns':>8} {'q*':>14} "
          f"{'spread':>9} {'load':>10} {'p_max':>10} {'it':>3}")
    for w in rows:
        print(f"{w['mesh']:>8} {w['no_penetration']:>9} {w['h0']:>8.0e} {w['unknowns']:>8} "
              f"{w['q_star']:>14.8e} {w['q_star_spread']:>9.1e} {w['load']:>10.5g} "
              f"{w['p_max']:>10.5g} {w['newton_iterations']:>3}")
    # Richardson: q*_h - q*_(h/2) over the mesh pair (ratio 2 in every direction)
    for npen in (1, 0):
        for h0 in GAPS:
            q = [w["q_star"] for m in meshes for w in rows
                 if w["mesh"] == m and w["no_penetration"] == npen and w["h0"] == h0]
            if len(q) == 3:
                p = np.log2(abs((q[0] - q[1]) / (q[1] - q[2])))
                err = (q[2] - q[1]) / (2 ** p - 1)
                print(f"zero-flux={npen} H0/R={h0:g}: observed order {p:.2f}, "
                      f"Richardson error of the finest q* {err / q[2]:+.2e} (relative)")
    OUT.parent.mkdir(parents=True, exist_ok=True)
    with OUT.open("w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=list(rows[0]))
        wr.writeheader()
        wr.writerows(rows)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
