"""Study: the 2D film-splitting meniscus between rigid rolls, the tables of docs/fem.md.

1. Mesh convergence at H0/R = 1e-3, Ca = 1, S = 1: the named meshes and one finer, all
   built around the default mesh's meniscus (one geometry), film, x_m, p_min, the
   observed order and the Richardson estimate of each mesh's error.
2. The film split against S^0.65 (Coyle, Macosko & Scriven 1986: H0/R < 1e-3, Ca > 0.1,
   their Ca on the mean speed) at Ca = 0.1 and 1, S = 0.25 ... 4, and the mass balance.
3. Ca from 0.03 to 100 at H0/R = 1e-3: lambda = Q/(2 H0 V), the meniscus x_m/sqrt(2 H0 R),
   the sub-ambient pressure p_min H0^1.5 (mu V/R units).
4. The Ca -> inf, H0/R -> 0 limit against the lubrication film split (Reynolds'
   separation): lambda at Ca = 100 and H0/R = 1e-2, 1e-3, 1e-4.
5. The lubrication meniscus at finite Ca (Ruschak's meniscus, Landau-Levich films)
   against the 2D free surface, both through rollnip.solve at extent 0.45 (the 2D
   default mesh): lambda, x_m, p_min.

Run: ``python benchmarks/study_meniscus_2d.py [PART ...]`` (all five ~4 min on 2 cores).
"""

from __future__ import annotations

import time

import numpy as np

import rollnip
from rollnip.fem import FILM_SPLIT_MESHES, solve_film_split_fem

H0 = 1e-3


def mesh_convergence() -> None:
    base = solve_film_split_fem(H0, 1.0)
    meshes = [*FILM_SPLIT_MESHES.items(), ("4x default", (160, 16, 80, 24))]
    rows = []
    for name, counts in meshes:
        t = time.perf_counter()
        r = solve_film_split_fem(H0, 1.0, mesh=counts, guess=base.meniscus, remesh=0)
        rows.append((name, counts, r, time.perf_counter() - t))
    print("\n1. mesh convergence, H0/R = 1e-3, Ca = 1, S = 1 (one geometry)\n")
    print("| mesh | (n_x, n_y, n_film, n_r) | unknowns | film / H0 | x_m / sqrt(2 H0 R) | "
          "p_min H0^1.5 | time [s] |")
    print("|---|---|---|---|---|---|---|")
    for name, counts, r, t in rows:
        print(f"| {name} | {counts} | {r.n_unknowns} | {r.film_a / H0:.7f} | "
              f"{r.x_meniscus / np.sqrt(2 * H0):.5f} | {r.p_min * H0**1.5:.5f} | {t:.1f} |")
    for key, label in (("film_a", "film"), ("x_meniscus", "x_m"), ("p_min", "p_min")):
        v = np.array([getattr(r, key) for _, _, r, _ in rows])
        d = np.diff(v)
        order = np.log2(np.abs(d[:-1] / d[1:]))
        p = order[-1]
        limit = v[-1] + d[-1] / (2**p - 1)
        errs = ", ".join(f"{n} {abs(x / limit - 1):.1e}" for (n, _, _, _), x in zip(rows, v,
                                                                                   strict=True))
        print(f"{label}: observed orders {', '.join(f'{o:.2f}' for o in order)}; "
              f"Richardson errors: {errs}")


def speed_ratios() -> None:
    print("\n2. film split against S^0.65, H0/R = 1e-3\n")
    print("| Ca | S | film_a / film_b | S^0.65 | difference | mass balance / Q |")
    print("|---|---|---|---|---|---|")
    for ca in (0.1, 1.0):
        for s in (0.25, 0.5, 2.0, 4.0):
            r = solve_film_split_fem(H0, ca, speed_ratio=s)
            ratio = r.film_a / r.film_b
            print(f"| {ca:g} | {s:g} | {ratio:.4f} | {s**0.65:.4f} | "
                  f"{ratio / s**0.65 - 1:+.1%} | {r.mass_balance / r.flux:.1e} |")


def capillary_numbers() -> None:
    print("\n3. the capillary number, H0/R = 1e-3, S = 1\n")
    print("| Ca | lambda = Q/(2 H0 V) | x_m / sqrt(2 H0 R) | p_min H0^1.5 | x_p_min / "
          "sqrt(2 H0 R) |")
    print("|---|---|---|---|---|")
    for ca in (0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 100.0):
        r = solve_film_split_fem(H0, ca)
        print(f"| {ca:g} | {r.flux / (2 * H0):.4f} | {r.x_meniscus / np.sqrt(2 * H0):.3f} | "
              f"{r.p_min * H0**1.5:.4f} | {r.x_p_min / np.sqrt(2 * H0):.3f} |")


def lubrication_limit() -> None:
    print("\n4. Ca = 100 against the lubrication film split (Ca -> inf), S = 1\n")
    print("| H0/R | lambda 2D | lambda lubrication | 2D / lubrication - 1 |")
    print("|---|---|---|---|")
    for h0 in (1e-2, 1e-3, 1e-4):
        r = solve_film_split_fem(h0, 100.0)
        lub = rollnip.solve(rollnip.Case(cover="rigid", h0=h0,
                                         numerics={"outlet": "film-split"}))
        lam_l = 2 * lub.q_star / (2 * h0)  # q* = Q/2
        lam = r.flux / (2 * h0)
        print(f"| {h0:g} | {lam:.4f} | {lam_l:.4f} | {lam / lam_l - 1:+.2%} |")


def lubrication_meniscus() -> None:
    print("\n5. the lubrication meniscus at finite Ca against the 2D free surface, H0/R = "
          "1e-3, S = 1, extent 0.45\n")
    print("| Ca | lambda 2D | lambda lubrication | difference | x_m/sqrt(2 H0 R) 2D | "
          "lubrication | p_min H0^1.5 2D | lubrication |")
    print("|---|---|---|---|---|---|---|---|")
    scale = np.sqrt(2 * H0)
    for ca in (0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0):
        kw = {"cover": "rigid", "h0": H0, "ca": ca, "numerics": {"outlet": "film-split"}}
        fem = rollnip.solve(rollnip.Case(model="fem", **kw))
        lub = rollnip.solve(rollnip.Case(extent=0.45, **kw))
        lf, ll = fem.q_star / H0, lub.q_star / H0
        print(f"| {ca:g} | {lf:.4f} | {ll:.4f} | {ll / lf - 1:+.2%} | "
              f"{fem.extras['x_meniscus'] / scale:.3f} | {lub.extras['x_meniscus'] / scale:.3f} "
              f"| {fem.extras['p_min'] * H0**1.5:.4f} | {lub.extras['p_min'] * H0**1.5:.4f} |")


if __name__ == "__main__":
    import sys

    parts = {"1": mesh_convergence, "2": speed_ratios, "3": capillary_numbers,
             "4": lubrication_limit, "5": lubrication_meniscus}
    for key in sys.argv[1:] or sorted(parts):
        parts[key]()
