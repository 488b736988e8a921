"""Peer benchmark: the rigid-nip Newton step in DOLFINx (PETSc + MUMPS) and in rollnip.

The same mesh (rollnip's graded nip mesh, H0/R = 1e-3, extent 0.25; Q2 geometry,
Q2 velocity, P1-disc pressure: DOLFINx's ``DPC`` degree 1, so the unknown counts are
equal), the same equations (steady Navier-Stokes at Re = 10, symmetric stress,
traction-free ends, rigid-rotation no-slip walls with rollnip's nodal values), the
same state (the first Newton iterate from rest), the same 3 x 3 Gauss rule. Per
Newton step it times:

* rollnip: residual and Jacobian (one kernel call, assembly), factorisation (the
  default backend of ``rollnip.numerics.linear``: PARDISO with its analysis reused
  where MKL is installed), back-solve and residual check; and the bare factorisation
  by that backend and by SuperLU NATURAL;
* DOLFINx: assembly of the residual (with lifting) and the Jacobian (form kernels
  compiled with ``-O2 -march=native``), then a direct
  solve with MUMPS (AMF ordering, ``ICNTL(7) = 2``) through a ``preonly``/``lu`` KSP,
  either a fresh KSP each step (analysis + factorisation + solve) or the same KSP for
  every step, so that PETSc reuses the symbolic analysis and refactors numerically.

The two codes alternate round by round (``--rounds``), each round ``--steps`` steps
after a warm-up; medians and minima are printed, and the ratios DOLFINx / rollnip.

Run it with rollnip's Python; it starts DOLFINx's Python for the peer part::

    python benchmarks/peer_dolfinx.py [--sizes 38k 154k] [--rounds 2] [--steps 5]
        [--dolfinx-python ~/dolfinx-venv/bin/python]

DOLFINx is an optional benchmark dependency in its own Python 3.12 environment::

    python3.12 -m venv ~/dolfinx-venv
    ~/dolfinx-venv/bin/pip install dolfinx-solver-real   # wheels: DOLFINx 0.11,
                                                             # PETSc 3.25 + MUMPS, MPICH

(its ``libmpi.so.12`` sits in the environment's ``lib/``, which this script puts on
``LD_LIBRARY_PATH`` for the peer process).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from typing import Any

import numpy as np

SIZES = {"10k": (200, 4), "38k": (800, 4), "154k": (3200, 4)}
H0, EXTENT, RE = 1e-3, 0.25, 10.0


# ---------------------------------------------------------------------------- rollnip side
def rollnip_setup(n_x: int, n_y: int, path: str) -> Any:
    """Problem and first Newton iterate; writes the mesh and wall data for the peer."""
    import rollnip.fem as fem
    from rollnip.fem._element import VTK_QUAD9
    from rollnip.numerics.linear import LinearSolver

    mesh = fem.nip_mesh(H0, EXTENT, n_x, n_y)
    va, vb = fem.rigid_roll_velocities(mesh, H0)
    prob = fem.NavierStokesProblem(mesh, va, vb, fem.FlowOptions(re=RE))
    u = prob.initial_state()
    r, jac = prob.residual_and_jacobian(u)
    u = u + LinearSolver().factor(jac)(-r)
    nodes = np.asarray(mesh.nodes, dtype=float)
    walls = np.concatenate([mesh.roll_a_nodes, mesh.roll_b_nodes])
    np.savez(path, nodes=nodes, cells=np.asarray(mesh.elements)[:, VTK_QUAD9],
             wall_nodes=walls, wall_velocity=np.concatenate([va, vb]),
             n_dofs=prob.n_dofs)
    return prob, u


def rollnip_steps(prob: Any, u: np.ndarray, steps: int) -> dict[str, list[float]]:
    from rollnip.numerics.linear import LinearSolver, default_solver, factorizer, vector_norm

    solver = LinearSolver()  # the default backend
    bare = factorizer(default_solver())
    superlu = factorizer("superlu")
    out: dict[str, list[float]] = {"step": [], "assemble": [], "factor": [],
                                   "solve_check": [], "bare_factor": [], "bare_superlu": []}
    out["residual_norm"] = [vector_norm(prob.residual(u))]
    _, jac = prob.residual_and_jacobian(u)  # warm; PARDISO's analysis of the pattern
    solver.factor(jac)
    bare(jac)
    for _ in range(steps):
        t0 = time.perf_counter()
        r, jac = prob.residual_and_jacobian(u)
        t1 = time.perf_counter()
        f = solver.factor(jac)
        t2 = time.perf_counter()
        dx = f(-r)
        t3 = time.perf_counter()
        assert vector_norm(jac @ dx + r) <= 1e-8 * vector_norm(r)
        out["step"].append(t3 - t0)
        out["assemble"].append(t1 - t0)
        out["factor"].append(t2 - t1)
        out["solve_check"].append(t3 - t2)
        t4 = time.perf_counter()
        bare(jac)
        t5 = time.perf_counter()
        superlu(jac)
        out["bare_factor"].append(t5 - t4)
        out["bare_superlu"].append(time.perf_counter() - t5)
    return out


# ---------------------------------------------------------------------------- DOLFINx side
def dolfinx_steps(path: str, steps: int) -> dict[str, Any]:  # pragma: no cover - peer env
    import basix.ufl
    import dolfinx
    import dolfinx.fem.petsc
    import ufl
    from mpi4py import MPI
    from petsc4py import PETSc

    d = np.load(path)
    perm = dolfinx.cpp.io.perm_vtk(dolfinx.mesh.CellType.quadrilateral, 9)
    cells = np.asarray(d["cells"], dtype=np.int64)[:, perm]
    coord = basix.ufl.element("Lagrange", "quadrilateral", 2, shape=(2,))
    t0 = time.perf_counter()
    mesh = dolfinx.mesh.create_mesh(MPI.COMM_WORLD, cells, ufl.Mesh(coord), d["nodes"])
    ve = basix.ufl.element("Lagrange", "quadrilateral", 2, shape=(2,))
    pe = basix.ufl.element("DPC", "quadrilateral", 1)
    w_space = dolfinx.fem.functionspace(mesh, basix.ufl.mixed_element([ve, pe]))
    v_space, v_map = w_space.sub(0).collapse()
    # no-slip data: rollnip's nodal wall velocities at the matching dof coordinates
    xy = v_space.tabulate_dof_coordinates()[:, :2]
    walls = d["nodes"][d["wall_nodes"]]
    key = {(float(a), float(b)): i for i, (a, b) in enumerate(walls)}
    wall_dofs, wall_rows = [], []
    for i, (a, b) in enumerate(xy):
        j = key.get((float(a), float(b)))
        if j is None:  # not bitwise equal: nearest wall node within 1e-12
            k = int(np.argmin(np.sum((walls - (a, b)) ** 2, axis=1)))
            if np.sum((walls[k] - (a, b)) ** 2) < 1e-24:
                j = k
        if j is not None:
            wall_dofs.append(i)
            wall_rows.append(j)
    g = dolfinx.fem.Function(v_space)
    bs = v_space.dofmap.index_map_bs
    arr = g.x.array.reshape(-1, bs)
    arr[np.asarray(wall_dofs)] = d["wall_velocity"][np.asarray(wall_rows)]
    blocked = np.asarray(wall_dofs, dtype=np.int32)
    dofs_v = (blocked[:, None] * bs + np.arange(bs)).reshape(-1).astype(np.int32)
    dofs_w = np.asarray(v_map, dtype=np.int32).reshape(-1)[dofs_v]  # (a list of one array)
    bc = dolfinx.fem.dirichletbc(g, [dofs_w, dofs_v], w_space.sub(0))
    w = dolfinx.fem.Function(w_space)
    u, p = ufl.split(w)
    vt, q = ufl.TestFunctions(w_space)
    re = dolfinx.fem.Constant(mesh, PETSc.ScalarType(RE))
    gu = ufl.grad(u)
    dx = ufl.dx(metadata={"quadrature_degree": 4})  # 3 x 3 Gauss points, as rollnip
    form = (re * ufl.inner(gu * u, vt) + ufl.inner(gu + gu.T - p * ufl.Identity(2),
                                                    ufl.grad(vt)) - q * ufl.div(u)) * dx
    # kernels compiled optimised (FFCx's default is -O1 without -march)
    jit = {"cffi_extra_compile_args": ["-O2", "-march=native"]}
    jform = dolfinx.fem.form(ufl.derivative(form, w), jit_options=jit)
    fform = dolfinx.fem.form(form, jit_options=jit)
    t_setup = time.perf_counter() - t0
    a_mat = dolfinx.fem.petsc.assemble_matrix(jform, bcs=[bc])
    a_mat.assemble()
    try:
        b_vec = dolfinx.fem.petsc.create_vector(fform)
    except TypeError:
        b_vec = dolfinx.fem.petsc.create_vector(w_space)
    dx_vec = a_mat.createVecRight()

    parts = {"matrix": [], "vector": []}

    def assemble() -> None:
        t0 = time.perf_counter()
        a_mat.zeroEntries()
        dolfinx.fem.petsc.assemble_matrix(a_mat, jform, bcs=[bc])
        a_mat.assemble()
        t1 = time.perf_counter()
        parts["matrix"].append(t1 - t0)
        with b_vec.localForm() as loc:
            loc.set(0.0)
        dolfinx.fem.petsc.assemble_vector(b_vec, fform)
        dolfinx.fem.petsc.apply_lifting(b_vec, [jform], bcs=[[bc]], x0=[w.x.petsc_vec],
                                        alpha=-1.0)
        b_vec.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        dolfinx.fem.petsc.set_bc(b_vec, [bc], w.x.petsc_vec, -1.0)
        parts["vector"].append(time.perf_counter() - t1)

    def make_ksp() -> Any:
        ksp = PETSc.KSP().create(MPI.COMM_WORLD)
        ksp.setOperators(a_mat)
        ksp.setType("preonly")
        pc = ksp.getPC()
        pc.setType("lu")
        pc.setFactorSolverType("mumps")
        pc.setFactorSetUpSolverType()
        pc.getFactorMatrix().setMumpsIcntl(7, 2)  # AMF ordering
        return ksp

    def newton_update(ksp: Any) -> tuple[float, float]:
        t1 = time.perf_counter()
        ksp.setOperators(a_mat)
        ksp.setUp()  # factorisation (analysis too on a fresh KSP)
        t2 = time.perf_counter()
        ksp.solve(b_vec, dx_vec)
        t3 = time.perf_counter()
        return t2 - t1, t3 - t2

    # state: from rest (walls imposed), one Newton step (the state rollnip times at)
    w.x.array[:] = 0.0
    dolfinx.fem.set_bc(w.x.array, [bc])
    assemble()
    ksp = make_ksp()
    newton_update(ksp)
    w.x.array[:] -= dx_vec.array_r
    w.x.scatter_forward()
    out: dict[str, Any] = {"n_dofs": int(w_space.dofmap.index_map.size_global
                                         * w_space.dofmap.index_map_bs),
                           "setup_s": t_setup, "assemble": [], "fresh_factor": [],
                           "fresh_solve": [], "reused_factor": [], "reused_solve": []}
    assemble()
    out["residual_norm"] = float(b_vec.norm())  # ||F|| at the state (Dirichlet rows 0)
    kept = make_ksp()
    newton_update(kept)  # warm: the analysis happens here, once
    for _ in range(steps):
        t0 = time.perf_counter()
        assemble()
        out["assemble"].append(time.perf_counter() - t0)
        fresh = make_ksp()
        tf, ts = newton_update(fresh)
        out["fresh_factor"].append(tf)
        out["fresh_solve"].append(ts)
        fresh.destroy()
        # the kept KSP: the matrix changed since its last set-up (assembled again), so
        # PETSc refactors it numerically on the analysis it kept
        tf, ts = newton_update(kept)
        out["reused_factor"].append(tf)
        out["reused_solve"].append(ts)
    b = b_vec.copy()
    a_mat.mult(dx_vec, b)
    b.axpy(-1.0, b_vec)
    out["rel_residual"] = float(b.norm() / b_vec.norm())
    out["assemble_matrix"] = parts["matrix"][-steps:]
    out["assemble_vector"] = parts["vector"][-steps:]
    return out


# ---------------------------------------------------------------------------- driver
def _peer_env(python: str) -> dict[str, str]:
    env = dict(os.environ)
    lib = os.path.join(os.path.dirname(os.path.dirname(python)), "lib")
    env["LD_LIBRARY_PATH"] = lib + (":" + env["LD_LIBRARY_PATH"]
                                    if env.get("LD_LIBRARY_PATH") else "")
    return env


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="*", default=["38k", "154k"], choices=sorted(SIZES))
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--steps", type=int, default=5)
    ap.add_argument("--dolfinx-python", default="~/dolfinx-venv/bin/python")
    ap.add_argument("--peer", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.peer:
        print(json.dumps(dolfinx_steps(args.peer, args.steps)))
        return
    from rollnip.numerics.linear import default_solver

    args.dolfinx_python = os.path.expanduser(args.dolfinx_python)
    if not os.path.exists(args.dolfinx_python):
        sys.exit(f"no DOLFINx Python at {args.dolfinx_python} (see the module docstring)")
    env = _peer_env(args.dolfinx_python)
    print(f"Newton step, rigid nip, Re = {RE:g}, H0/R = {H0:g}: medians (minima) in seconds;"
          f" {args.rounds} rounds x {args.steps} steps, the codes alternating")
    for size in args.sizes:
        n_x, n_y = SIZES[size]
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "mesh.npz")
            prob, u = rollnip_setup(n_x, n_y, path)
            ours: dict[str, list[float]] = {}
            peer: dict[str, Any] = {}
            for _ in range(args.rounds):
                for k, v in rollnip_steps(prob, u, args.steps).items():
                    ours.setdefault(k, []).extend(v)
                proc = subprocess.run([args.dolfinx_python, __file__, "--peer", path,
                                       "--steps", str(args.steps)], env=env,
                                      capture_output=True, text=True)
                if proc.returncode != 0:
                    sys.exit(f"DOLFINx peer failed: {proc.stderr.strip()[-800:]}")
                got = json.loads(proc.stdout.strip().splitlines()[-1])
                for k, v in got.items():
                    if isinstance(v, list):
                        peer.setdefault(k, []).extend(v)
                    else:
                        peer[k] = v

        def med(v: list[float]) -> str:
            return f"{np.median(v):.4f} ({np.min(v):.4f})"
        fresh = [a + f + s for a, f, s in zip(peer["assemble"], peer["fresh_factor"],
                                              peer["fresh_solve"], strict=True)]
        reused = [a + f + s for a, f, s in zip(peer["assemble"], peer["reused_factor"],
                                               peer["reused_solve"], strict=True)]
        print(f"\n{size}: rollnip {prob.n_dofs} unknowns, DOLFINx {peer['n_dofs']}; ||F|| "
              f"at the state: rollnip {ours['residual_norm'][0]:.6e}, DOLFINx "
              f"{peer['residual_norm']:.6e}; DOLFINx solve's relative residual "
              f"{peer['rel_residual']:.1e}; load {os.getloadavg()[0]:.1f}")
        print(f"  rollnip  step {med(ours['step'])} = assemble {med(ours['assemble'])} + "
              f"factor {med(ours['factor'])} + solve/check {med(ours['solve_check'])}; "
              f"bare {default_solver()} factor {med(ours['bare_factor'])}, bare SuperLU "
              f"{med(ours['bare_superlu'])}")
        print(f"  DOLFINx  assemble {med(peer['assemble'])} (matrix "
              f"{med(peer['assemble_matrix'])}, vector with lifting "
              f"{med(peer['assemble_vector'])}); fresh KSP: factor "
              f"{med(peer['fresh_factor'])} solve {med(peer['fresh_solve'])}, step "
              f"{med(fresh)}; reused analysis: factor {med(peer['reused_factor'])} solve "
              f"{med(peer['reused_solve'])}, step {med(reused)}")
        step = float(np.median(ours["step"]))
        print(f"  ratios (medians): DOLFINx fresh / rollnip {np.median(fresh) / step:.2f}, "
              f"DOLFINx reused / rollnip {np.median(reused) / step:.2f}; rollnip step / "
              f"its bare factor {step / np.median(ours['bare_factor']):.2f}")


if __name__ == "__main__":
    main()
