"""Study: how far the 2D model's default mesh is from a 4x finer one, at its default setup.

The setup is the 2D model's default: free cover ends on the X = 0.45 sector. For each
cover thickness L/R, the mesh ``nip_mesh_spec("default", thickness=L)`` (the preset
rollnip uses: the uniform (80, 3, 3) for L/R in 0.03-0.15, the thick-cover family's
(80, 2, 4) graded towards the surface outside) is compared with a reference
mesh of the same family with every element split in two in every direction: (160, 6,
6) for the uniform preset, (160, 4, 8) with ``radial_ratio`` square-rooted for the thick
one. For every thickness but the base case it also runs the other preset, so the table
shows why each thickness takes its preset. Elastic cover, Es = 1e-4, ratio 0.3, H0/R = +2e-3 and
-2e-3 on one trace from 4e-3 (the base case's viscoelastic cover, De = 1e-2, at L/R =
0.05 as well).

``dq`` = q*(mesh) / q*(reference) - 1. Prints the table and the run time (no files).
``... cost`` instead times the elastic Fig. 5 curve (31 gaps, 5e-3 to -5e-3, Es = 1e-4,
default mesh) at the default setup against the paper's (clamped ends, X = 0.3, the
presets' n_x at 0.3: the same 8188 unknowns), alternating, after one warm-up each.
Run: ``python benchmarks/study_default_mesh.py`` (~3 min on 2 shared cores), ``...
cost`` (~1 min). See docs/ehl.md, "Thick covers" and "Cover ends".
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from rollnip.ehl import (  # noqa: E402
    DEFAULT_EXTENT,
    THICK_PRESETS,
    NipMesh,
    nip_mesh_spec,
    trace_nip,
)

ES = 1e-4
RATIO = 0.3
GAPS = (2e-3, -2e-3)
START = 4e-3


def refined(mesh: NipMesh) -> NipMesh:
    """Every element split in two in every direction."""
    return NipMesh(2 * mesh.n_x, 2 * mesh.n_y, 2 * mesh.n_r, mesh.extent, mesh.nip_length,
                   mesh.radial_ratio ** 0.5)


def uniform(thickness: float) -> NipMesh:
    return nip_mesh_spec("default", DEFAULT_EXTENT)


def thick(thickness: float) -> NipMesh:
    """The thick-cover family's middle member (the preset outside L/R 0.03-0.15)."""
    return NipMesh(*THICK_PRESETS["default"], DEFAULT_EXTENT, 0.05,
                   max(1.0, thickness / 0.02) ** 0.25)


#: (L/R, cover, De, [(label, mesh builder)]); the first builder is rollnip's default
RUNS = (
    (0.02, "elastic", None, [("default (thick family)", thick), ("uniform", uniform)]),
    (0.05, "elastic", None, [("default", uniform), ("thick family", thick)]),
    (0.05, "viscoelastic", 1e-2, [("default", uniform)]),
    (0.1, "elastic", None, [("default", uniform), ("thick family", thick)]),
    (0.3, "elastic", None, [("default (thick family)", thick), ("uniform", uniform)]),
)


def q_stars(thickness: float, cover: str, de: float | None,
            mesh: NipMesh) -> tuple[list[float], int]:
    """q* at GAPS and the number of unknowns."""
    tr = trace_nip([START, *GAPS], ES, RATIO, de, thickness, cover=cover,  # type: ignore[arg-type]
                   extent=mesh.extent, mesh=mesh)
    return [r.q_star for r in tr.results[1:]], tr.results[-1].n_unknowns


def main() -> None:
    t0 = time.perf_counter()
    print("| L/R | cover | mesh (n_x, n_y, n_r, q) | unknowns | dq at +2e-3 | dq at -2e-3 |")
    print("|---|---|---|---|---|---|")
    for thickness, cover, de, builders in RUNS:
        meshes = [(label, build(thickness)) for label, build in builders]
        ref_mesh = refined(meshes[0][1])
        ref, _ = q_stars(thickness, cover, de, ref_mesh)
        for label, mesh in meshes:
            q, n = q_stars(thickness, cover, de, mesh)
            dq = " | ".join(f"{a / b - 1:+.1e}" for a, b in zip(q, ref, strict=True))
            print(f"| {thickness} | {cover} | {label}: ({mesh.n_x}, {mesh.n_y}, {mesh.n_r}, "
                  f"{mesh.radial_ratio:.3g}) | {n} | {dq} |", flush=True)
        print(f"| {thickness} | {cover} | reference ({ref_mesh.n_x}, {ref_mesh.n_y}, "
              f"{ref_mesh.n_r}, {ref_mesh.radial_ratio:.3g}) | | q* {ref[0]:.8e} | "
              f"{ref[1]:.8e} |", flush=True)
    print(f"\nrun time {time.perf_counter() - t0:.0f} s")


def cost(repeat: int = 3) -> None:
    gaps = np.linspace(5e-3, -5e-3, 31)
    setups = {"default (free, 0.45)": {"mesh": nip_mesh_spec("default")},
              "paper (clamped, 0.3)": {"mesh": nip_mesh_spec("default", 0.3, preset_extent=0.3),
                                       "extent": 0.3, "cover_ends": "clamped"}}
    times: dict[str, list[float]] = {k: [] for k in setups}
    for kw in setups.values():  # warm-up: compile the kernels
        trace_nip(gaps[:3], ES, RATIO, **kw)
    n = {}
    for _ in range(repeat):
        for k, kw in setups.items():
            t = time.perf_counter()
            tr = trace_nip(gaps, ES, RATIO, **kw)
            times[k].append(time.perf_counter() - t)
            n[k] = tr.results[-1].n_unknowns
    base = min(times["paper (clamped, 0.3)"])
    print("| setup | unknowns | Fig. 5 curve, best [s] | all [s] | best / paper's |")
    print("|---|---|---|---|---|")
    for k, t in times.items():
        print(f"| {k} | {n[k]} | {min(t):.2f} | {', '.join(f'{v:.2f}' for v in t)} | "
              f"{min(t) / base:.2f} |")


if __name__ == "__main__":
    cost() if sys.argv[1:] == ["cost"] else main()
