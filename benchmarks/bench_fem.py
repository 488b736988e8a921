"""Benchmark of the FEM Newton step on rigid-roll nips (rollnip.fem).

For meshes of ~10k, ~40k and ~160k unknowns (H0/R = 1e-3, extent 0.25, Re = 0
and Re = 100 for the residual/Jacobian of a non-trivial state) it measures, per
Newton step: element residuals and Jacobians in one kernel call (JAX; Newton
evaluates both together at each trial point, ``resid`` is a residual alone, for
reference, not part of the step), sparse assembly (scatter map),
factorisation and back-solve of the default solver (PARDISO with its analysis
reused where MKL is installed, else SuperLU); the bare factorisation of
the same matrix by every available backend; a complete warm ``solve_rigid_fem``;
the first-call (compile) time; and the peak resident memory. Each size runs in
its own subprocess so that its peak memory is its own.

    /work/venv/bin/python benchmarks/bench_fem.py            # 10k, 40k, 160k
    /work/venv/bin/python benchmarks/bench_fem.py --quick    # 10k, 40k
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time

SIZES = {"10k": (200, 4), "40k": (800, 4), "40k-ny8": (400, 8), "160k": (3200, 4)}


def _best(f, n=3):
    f()
    best = float("inf")
    out = None
    for _ in range(n):
        t0 = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t0)
    return best, out


def run_one(n_x: int, n_y: int) -> dict:
    import numpy as np

    t_imp = time.perf_counter()
    import rollnip.fem as fem
    from rollnip.fem import _navier_stokes as ns
    from rollnip.numerics.linear import SOLVERS, default_solver, factorizer, vector_norm

    t_import = time.perf_counter() - t_imp
    h0 = 1e-3
    t0 = time.perf_counter()
    mesh = fem.nip_mesh(h0, 0.25, n_x, n_y)
    va, vb = fem.rigid_roll_velocities(mesh, h0)
    prob = fem.NavierStokesProblem(mesh, va, vb, fem.FlowOptions(re=100.0))
    t_setup = time.perf_counter() - t0
    # a non-trivial state: the Stokes solution
    u = prob.initial_state()
    t0 = time.perf_counter()
    r, jac = prob.residual_and_jacobian(u)
    t_first = time.perf_counter() - t0  # includes compile (or persistent-cache load)
    prob.residual(u)
    default = default_solver()
    solve_default = factorizer(default)  # one backend object: PARDISO keeps its analysis
    u = u + solve_default(jac)(-r)
    volume, edge = prob._data(None)
    rows = np.concatenate([prob.rows, prob.rows[prob.edge_elements]])

    t_res, _ = _best(lambda: prob.residual(u), n=5)

    def elem():
        a = ns._VOLUME.residual_and_jacobian(u, prob.dofs, volume, prob._params)
        b = ns._EDGE.residual_and_jacobian(u, prob.dofs[prob.edge_elements], edge,
                                           prob._params)
        return a, b
    t_elem, ((rv, kv), (rb, kb)) = _best(elem, n=5)
    def assemble():
        vec = fem.assemble_vector(np.concatenate([rv, rb]), rows, prob.n_dofs)
        return vec, prob.scatter.assemble([kv, kb], prob._ones)
    t_asm, (_, jac) = _best(assemble)
    r = prob.residual(u)
    t_fac, lu = _best(lambda: solve_default(jac), n=3)
    t_bs, dx = _best(lambda: lu(-r))
    t_chk, _ = _best(lambda: vector_norm(jac @ dx + r))
    rel = float(np.linalg.norm(jac @ dx + r) / np.linalg.norm(r))
    bare = {}
    for name in SOLVERS:
        try:
            f = solve_default if name == default else factorizer(name)
            tf, sol = _best(lambda f=f: f(jac), n=3 if name.startswith("superlu") else 2)
            x = sol(-r)
            bare[name] = {"factor_s": tf,
                          "rel_residual": float(np.linalg.norm(jac @ x + r) / np.linalg.norm(r))}
        except Exception as exc:  # optional backend missing or failing: report it
            bare[name] = {"error": f"{type(exc).__name__}: {exc}"[:80]}
    # the default's factorisation timed twice (step and bare): use the best of both
    if "factor_s" in bare.get(default, {}):
        t_fac = min(t_fac, bare[default]["factor_s"])
        bare[default]["factor_s"] = t_fac
    # Newton evaluates residual and Jacobian in one kernel call per trial point
    # (solve_flow passes residual_and_jacobian), so a step is: element kernels (residual
    # and Jacobian), assembly of both, factorisation, back-solve, residual check
    step = t_elem + t_asm + t_fac + t_bs + t_chk
    # complete rigid solve, warm (Re = 0, one Newton step + convergence check)
    t_solve, res = _best(lambda: fem.solve_rigid_fem(h0, 0.25, mesh=(n_x, n_y)), n=2)
    return {
        "n_x": n_x, "n_y": n_y, "unknowns": prob.n_dofs, "nnz": jac.nnz,
        "elements": mesh.n_elements, "import_s": t_import, "setup_s": t_setup,
        "first_call_s": t_first, "residual_s": t_res, "element_jacobian_s": t_elem,
        "assembly_s": t_asm, "factor_s": t_fac, "backsolve_s": t_bs, "check_s": t_chk,
        "step_s": step, "step_over_factor": step / t_fac, "rel_residual": rel,
        "bare": bare, "default": default, "solve_rigid_s": t_solve, "solve_newton_iterations":
            res.newton_iterations, "q_star": res.q_star,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the 160k mesh")
    ap.add_argument("--one", nargs=2, type=int, metavar=("NX", "NY"), help=argparse.SUPPRESS)
    ap.add_argument("--json", action="store_true", help="print the raw numbers as JSON")
    args = ap.parse_args()
    if args.one:
        print(json.dumps(run_one(*args.one)))
        return
    names = [k for k in SIZES if not (args.quick and k == "160k")]
    rows = []
    for name in names:
        out = subprocess.run([sys.executable, __file__, "--one", *map(str, SIZES[name])],
                             capture_output=True, text=True, check=True)
        rows.append((name, json.loads(out.stdout.strip().splitlines()[-1])))
    if args.json:
        print(json.dumps(dict(rows), indent=1))
        return
    print("Newton step of the 2D Navier-Stokes nip (Re = 100 state, H0/R = 1e-3), seconds; "
          f"factor = the default backend ({rows[0][1]['default']})")
    hdr = (f"{'mesh':>8} {'unknowns':>9} {'resid':>7} {'el.jac':>7} {'assem':>7} {'factor':>7}"
           f" {'bsolve':>7} {'check':>7} {'step':>7} {'step/f':>6} {'solve':>6} {'1st':>5}"
           f" {'peakMB':>7}")
    print(hdr)
    for name, d in rows:
        print(f"{name:>8} {d['unknowns']:>9d} {d['residual_s']:7.4f} {d['element_jacobian_s']:7.4f}"
              f" {d['assembly_s']:7.4f} {d['factor_s']:7.4f} {d['backsolve_s']:7.4f}"
              f" {d['check_s']:7.4f} {d['step_s']:7.4f} {d['step_over_factor']:6.2f}"
              f" {d['solve_rigid_s']:6.3f} {d['first_call_s']:5.2f} {d['peak_rss_mb']:7.0f}")
    print("\nBare factorisation of the same Jacobian, seconds (relative residual)")
    solvers = list(rows[0][1]["bare"])
    print(f"{'mesh':>8} " + " ".join(f"{s:>22}" for s in solvers))
    for name, d in rows:
        cells = []
        for s in solvers:
            b = d["bare"][s]
            cells.append(f"{b['factor_s']:9.4f} ({b['rel_residual']:.0e})" if "factor_s" in b
                         else b["error"][:22])
        print(f"{name:>8} " + " ".join(f"{c:>22}" for c in cells))
    print("\nsolve = complete warm solve_rigid_fem (Re = 0); 1st = first residual+Jacobian call"
          " (compile or persistent-cache load); peakMB = peak RSS of the process")


if __name__ == "__main__":
    main()
