"""Study: does the memory of the previous revolution matter?

The paper's assumption is that the rubber arrives at the nip relaxed. The exact-layer
lubrication cover (``cover="layer"``, docs/physics.md 2.3.1) can instead carry the
rubber round the ring (``numerics={"memory": "periodic"}``). This study maps the relative
change periodic/relaxed - 1 of q*, load and p_max over

    L/R = thickness   0.02, 0.05, 0.1, 0.2, 0.3
    De                1e-3 .. 1e3 (13 values, log spaced), and 1e8 (the elastic limit,
                      where the exact answer is 0: it measures the model's own error)
    ratio             0.1, 0.3, 0.5
    (H0/R, Es)        (-2e-3, 1e-4) the base case's interference, (+1e-3, 1e-4) a gap,
                      (+1e-3, 1e-5) a gap at small strain (every point inside the layer's
                      validity)

for two extents: X = 0.9 (the map: the domain holds the cover's deflection field, so the
rubber's entry and exit are where it has relaxed) and X = 0.25 (the lubrication model's
default, for comparison; the first two nips only). Every point is traced in De with
``rollnip.trace`` through the public API (one trace per memory; the trace lands on the
same values as ``rollnip.solve``, to 1e-13).

A linear model: the points are marked by the cover's largest deflection over its
thickness, d/L. The layer's q* is within 0.5% of the 2D model where the 2D max strain is
below 9% (docs/physics.md 2.3.1), which at L/R = 0.05 is d/L <= 0.045 (the 2D max strain
is 1.6-3.1 d/L, about 2 d/L at small strain); column ``valid``.

Ring check (``ring_check``, uses the layer's internals, reading only): the periodic
memory of the model carries the rubber round the unloaded ring on exponential tails of
its elastic field, whose integral is not zero. The exact ring's deflection integrates to
zero (incompressible), so the memory ends in the tails' error as De -> inf. For the
largest points the script recomputes the memory the rubber brings back with the ring's
exact field (``ring_kernels`` round the whole free arc) and scales the model's change by
it (the change is linear in the entry history).

Writes docs/figures/memory.csv (one row per case) and docs/figures/memory.png, prints a
table, the ring check, a hand estimate and the run time.

Run: ``python benchmarks/study_memory.py`` (~7.5 min on 2 loaded cores: the map ~6 min, the
ring check ~2 min; ``--workers 1`` for one process).
See docs/physics.md, section 2.3.2.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import csv  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

import rollnip  # noqa: E402

THICKNESS = (0.02, 0.05, 0.1, 0.2, 0.3)
DE = tuple(float(v) for v in np.logspace(-3.0, 3.0, 13))
DE_LIMIT = 1e8          # the elastic limit (De = inf has no history variables at all)
RATIO = (0.1, 0.3, 0.5)
NIPS = ((-2e-3, 1e-4), (1e-3, 1e-4), (1e-3, 1e-5))   # (H0/R, Es)
EXTENT = 0.9            # the map
EXTENT_DEFAULT = 0.25   # the lubrication model's default domain, for comparison
THRESHOLD = 1e-3        # the paper's assumption counts as holding below 0.1% in q*
VALID_D_OVER_L = 0.045  # 2D max strain ~ 9% (docs/physics.md 2.3.1)
FIGURES = Path(__file__).resolve().parents[1] / "docs" / "figures"
KEYS = ("extent", "thickness", "de", "ratio", "h0", "es",
        "q_star_relaxed", "q_star_periodic", "rel_change_q",
        "load_relaxed", "load_periodic", "rel_change_load",
        "p_max_relaxed", "p_max_periodic", "rel_change_p_max",
        "max_deflection_over_thickness", "valid", "status")


def case(thickness: float, de: float, ratio: float, h0: float, es: float, extent: float,
         memory: str = "relaxed") -> rollnip.Case:
    """The layer cover at one point of the map (what the tests recompute)."""
    return rollnip.Case(model="lubrication", cover="layer", h0=h0, es=es, ratio=ratio,
                        de=de, thickness=thickness, extent=extent,
                        numerics={"memory": memory})


def row(extent: float, thickness: float, de: float, ratio: float, h0: float, es: float,
        rel: Any, per: Any) -> dict[str, Any]:
    out: dict[str, Any] = {"extent": extent, "thickness": thickness, "de": de, "ratio": ratio,
                           "h0": h0, "es": es}
    if rel is None or per is None:
        for k in KEYS[6:16]:
            out[k] = math.nan
        out.update(valid="", status="failed")
        return out
    for name, attr in (("q", "q_star"), ("load", "load"), ("p_max", "p_max")):
        a, b = float(getattr(rel, attr)), float(getattr(per, attr))
        stem = "q_star" if name == "q" else name
        out[f"{stem}_relaxed"], out[f"{stem}_periodic"] = a, b
        out[f"rel_change_{name}"] = b / a - 1.0
    d_over_l = float(np.max(np.abs(rel.deflection))) / thickness
    out["max_deflection_over_thickness"] = d_over_l
    out["valid"] = "yes" if d_over_l <= VALID_D_OVER_L else "no"
    out["status"] = "ok"
    return out


def group(args: tuple[float, float, float, float, float]) -> list[dict[str, Any]]:
    """One (extent, thickness, ratio, h0, es): both memories traced through De."""
    extent, thickness, ratio, h0, es = args
    values = list(DE) + [DE_LIMIT]
    found: dict[str, dict[int, Any]] = {}
    for memory in ("relaxed", "periodic"):
        got: dict[int, Any] = {}
        try:
            tr = rollnip.trace(case(thickness, values[0], ratio, h0, es, extent, memory), "de",
                               values, raise_on_failure=False)
            for i, r in enumerate(tr.results):  # the trace lands on every value in order
                if r.converged and math.isclose(r.case.de, values[i], rel_tol=1e-12):
                    got[i] = r
        except rollnip.RollnipError:
            pass
        for i, de in enumerate(values):  # what the trace did not reach: solve alone
            if i not in got:
                try:
                    got[i] = rollnip.solve(case(thickness, de, ratio, h0, es, extent, memory))
                except rollnip.RollnipError:
                    pass
        found[memory] = got
    return [row(extent, thickness, de, ratio, h0, es, found["relaxed"].get(i),
                found["periodic"].get(i)) for i, de in enumerate(values)]


def compute(workers: int) -> list[dict[str, Any]]:
    jobs = [(x, t, r, h, es) for x in (EXTENT, EXTENT_DEFAULT)
            for h, es in (NIPS if x == EXTENT else NIPS[:2]) for t in THICKNESS for r in RATIO]
    rows: list[dict[str, Any]] = []
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            for job, part in zip(jobs, pool.map(group, jobs), strict=True):
                rows += part
                print(f"  X = {job[0]:g}, L/R = {job[1]:g}, ratio = {job[2]:g}, "
                      f"H0/R = {job[3]:+g}, Es = {job[4]:g}: "
                      f"{sum(r['status'] == 'ok' for r in part)}/"
                      f"{len(part)}", flush=True)
    else:
        for job in jobs:
            rows += group(job)
    return rows


# ---------------------------------------------------------------------------- ring check
def ring_memory(thickness: float, de: float, ratio: float, h0: float, es: float,
                extent: float) -> dict[str, float]:
    """The history the rubber brings back to x = -X, periodic minus relaxed, as the model
    carries it (its field outside [-X, X] = exponential tails) and on the exact ring
    (the layer's ring kernels round the whole free arc, relaxed = undeformed with no
    history at the antipode); one relaxation mode, so the memory is one number per
    displacement component and the change of q* is proportional to it."""
    from rollnip.lubrication._layer import (
        KERNEL_DECAY,
        LayerMaterial,
        creep_operator,
        elastic_operators,
        ring_kernels,
    )

    rel = rollnip.solve(case(thickness, de, ratio, h0, es, extent))
    x, p, h, q = rel.x, rel.p, rel.h, 2.0 * rel.q_star
    tau = -6.0 / h + 6.0 * q / h**2            # the liquid's shear traction (S = 1)
    s = np.arcsin(x)
    normal, tangential = elastic_operators(s, thickness, True)
    e = es * (normal @ p - tangential @ tau)   # unit-modulus radial deflection, nodes
    g, b, beta0 = 1.0 - 0.5 * ratio, 0.5 * ratio, 1.0 - ratio
    alpha, c = beta0 / (g * de), 1.0 / (g * de)
    ring = 2.0 * math.pi
    ell = thickness / KERNEL_DECAY
    mat = LayerMaterial.single(ratio, de)
    creep = (creep_operator(s, mat, "periodic", ring, ell)
             - creep_operator(s, mat, "relaxed", ring, ell))
    model = (g / b) * float(creep[0] @ e)      # model's periodic - relaxed history at -X
    # the exact field on the free arc (s_N, s_0 + 2 pi): kernels x piecewise-linear loads
    kern = ring_kernels(thickness)
    sf = np.linspace(s[0], s[-1], 8001)
    pf, tf = np.interp(sf, s, p), np.interp(sf, s, tau)
    wq = np.full(sf.size, sf[1] - sf[0])
    wq[[0, -1]] *= 0.5
    free = ring - (s[-1] - s[0])
    u = np.linspace(0.0, free, 1601)
    e_free = np.empty(u.size)
    for i0 in range(0, u.size, 200):
        r = (s[-1] + u[i0:i0 + 200, None] - sf[None, :] + math.pi) % ring - math.pi
        with np.errstate(divide="ignore"):
            kn = np.where(r == 0.0, 0.0, kern.normal(np.where(r == 0.0, 1.0, r)))
        e_free[i0:i0 + 200] = es * ((kn * (wq * pf)).sum(1)
                                    - (kern.tangential(r) * (wq * tf)).sum(1))
    y = np.linspace(s[0], s[-1], 100001)
    e_y = np.interp(y, s, e)
    domain = np.trapezoid(np.exp(alpha * (y - s[0])) * e_y, y)
    periodic = c / math.expm1(alpha * ring) * (
        domain + np.trapezoid(np.exp(alpha * (s[-1] + u - s[0])) * e_free, u))
    approach = u >= 0.5 * free
    relaxed = c * np.trapezoid(np.where(approach, np.exp(-alpha * (free - u)) * e_free, 0.0), u)
    return {"model": model, "ring": periodic - relaxed,
            "moment0_model": float(np.trapezoid(e_y, y) + ell * (e[0] + e[-1])),
            "moment0_ring": float(np.trapezoid(e_y, y) + np.trapezoid(e_free, u))}


def ring_check(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per extent and thickness, the nip (ratio, H0, Es) of the largest |change of q*|
    (De <= 1e3): its point at De = 3.16 (where the ring's memory peaks), its largest point
    if elsewhere, and its elastic limit, with the memory of the exact ring."""
    out = []
    for extent in (EXTENT, EXTENT_DEFAULT):
        for t in THICKNESS:
            sel = [r for r in rows if r["extent"] == extent and r["thickness"] == t
                   and r["status"] == "ok"]
            if not sel:
                continue
            top = max((r for r in sel if r["de"] != DE_LIMIT),
                      key=lambda r: abs(r["rel_change_q"]))
            same = [r for r in sel if (r["ratio"], r["h0"], r["es"])
                    == (top["ratio"], top["h0"], top["es"])]
            picks = [r for r in same if r["de"] == DE[7]]
            picks += [top] if top["de"] != DE[7] else []
            picks += [r for r in same if r["de"] == DE_LIMIT]
            for r in picks:
                m = ring_memory(t, r["de"], r["ratio"], r["h0"], r["es"], extent)
                scale = m["ring"] / m["model"] if m["model"] != 0.0 else math.nan
                out.append({**{k: r[k] for k in ("extent", "thickness", "de", "ratio", "h0",
                                                 "es", "rel_change_q", "rel_change_load",
                                                 "rel_change_p_max")},
                            "history_model": m["model"], "history_ring": m["ring"],
                            "moment0_model": m["moment0_model"],
                            "moment0_ring": m["moment0_ring"],
                            "rel_change_q_ring": r["rel_change_q"] * scale,
                            "rel_change_load_ring": r["rel_change_load"] * scale,
                            "rel_change_p_max_ring": r["rel_change_p_max"] * scale})
    return out


# ---------------------------------------------------------------------------- hand estimate
def hand_estimate(thickness: float = 0.05, de: float = DE[7], ratio: float = 0.3,
                  h0: float = -2e-3, es: float = 1e-4, extent: float = EXTENT
                  ) -> dict[str, float]:
    """The memory in closed form (docs/physics.md 2.3.2), public API only.

    The rubber's history h relaxes as dh/dx = -alpha h + c e (alpha = beta0/(G_inst De),
    c = 1/(G_inst De)); in the ring's steady state the deflection the rubber brings back to
    the nip is Delta d = (b/G_inst) c/(e^kappa - 1) int e^(alpha y) e(y) dy (kappa =
    2 pi alpha; the integral over one turn, y from the nip). The ring's deflection has no
    mean (incompressible), and its first and second moments are those of the shear
    traction and the load (thin layer): int e = 0, int y e = -(L^2/2) Es int tau,
    int y^2 e = -(2/3) L^3 Es W. The nip takes Delta d as a change Delta d / 2 of H0.
    """
    rel = rollnip.solve(case(thickness, de, ratio, h0, es, extent))
    per = rollnip.solve(case(thickness, de, ratio, h0, es, extent, "periodic"))
    dh0 = 1e-6
    slope = (rollnip.solve(case(thickness, de, ratio, h0 + dh0, es, extent)).q_star
             - rollnip.solve(case(thickness, de, ratio, h0 - dh0, es, extent)).q_star
             ) / (2 * dh0)
    q = 2.0 * rel.q_star
    tau = -6.0 / rel.h + 6.0 * q / rel.h**2
    int_tau = float(np.trapezoid(tau, np.arcsin(rel.x)))
    m1 = -0.5 * thickness**2 * es * int_tau
    m2 = -2.0 / 3.0 * thickness**3 * es * rel.load
    g, b, beta0 = 1.0 - 0.5 * ratio, 0.5 * ratio, 1.0 - ratio
    alpha = beta0 / (g * de)
    kappa = 2.0 * math.pi * alpha
    dd = (b / g) * (alpha / beta0) * (alpha * m1 + 0.5 * alpha**2 * m2) / math.expm1(kappa)
    return {"thickness": thickness, "de": de, "ratio": ratio, "h0": h0, "es": es,
            "extent": extent, "kappa": kappa, "decay_per_turn": math.exp(-kappa),
            "int_tau": int_tau, "load": rel.load, "m1": m1, "m2": m2,
            "alpha_m1": alpha * m1, "alpha2_m2_half": 0.5 * alpha**2 * m2,
            "dq_dh0": slope, "delta_d": dd, "max_deflection": float(np.max(rel.deflection)),
            "rel_change_q_hand": slope * 0.5 * dd / rel.q_star,
            "rel_change_q_model": per.q_star / rel.q_star - 1.0}


# ---------------------------------------------------------------------------- output
def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(KEYS)
        for r in rows:
            out = []
            for k in KEYS:
                v = r[k]
                if isinstance(v, str):
                    out.append(v)
                elif math.isnan(v):
                    out.append("")
                elif k.startswith("rel_change"):
                    out.append(f"{v:.6e}")
                else:
                    out.append(repr(float(v)))
            w.writerow(out)


def plot(rows: list[dict[str, Any]], checks: list[dict[str, Any]], path: Path) -> None:
    from rollnip._plotting import _figure, _save

    fig = _figure(11.0, 9.0)
    axes = fig.subplots(len(NIPS), len(RATIO), sharex=True, sharey=True, squeeze=False)
    colours = dict(zip(THICKNESS, ("C0", "C1", "C2", "C3", "C4"), strict=True))
    floor = 1e-12
    for i, (h0, es) in enumerate(NIPS):
        for j, ratio in enumerate(RATIO):
            ax = axes[i][j]
            for t in THICKNESS:
                sel = [r for r in rows if r["extent"] == EXTENT and r["h0"] == h0
                       and r["es"] == es and r["ratio"] == ratio and r["thickness"] == t
                       and r["status"] == "ok"]
                curve = [r for r in sel if r["de"] != DE_LIMIT]
                de = np.array([r["de"] for r in curve])
                y = np.maximum(np.abs([r["rel_change_q"] for r in curve]), floor)
                ax.plot(de, y, "-", color=colours[t], marker=".",
                        label=f"L/R = {t:g}" if i == j == 0 else None)
                inval = [k for k, r in enumerate(curve) if r["valid"] != "yes"]
                ax.plot(de[inval], y[inval], "o", mfc="white", color=colours[t], ms=5)
                lim = [r for r in sel if r["de"] == DE_LIMIT]
                if lim:  # the elastic limit: exact answer 0, so this is the model's error
                    ax.plot(3e3, max(abs(lim[0]["rel_change_q"]), floor), "x", ms=7,
                            color=colours[t])
                for c in checks:
                    if (c["extent"] == EXTENT and c["h0"] == h0 and c["es"] == es
                            and c["ratio"] == ratio and c["thickness"] == t
                            and c["de"] != DE_LIMIT):
                        ax.plot(c["de"], max(abs(c["rel_change_q_ring"]), floor), "*", ms=11,
                                color=colours[t], mec="k", mew=0.6)
            ax.axhline(THRESHOLD, color="r", lw=1.2, ls="--")
            ax.text(1.3e-3, THRESHOLD * 1.5, "0.1% in q*", color="r",
                    fontsize=8)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_ylim(floor * 0.5, 3e-2)
            ax.set_title(f"ratio = {ratio:g},  H0/R = {h0:+g},  Es = {es:g}", fontsize=9)
            if i == len(NIPS) - 1:
                ax.set_xlabel("De = lambda V / R")
            if j == 0:
                ax.set_ylabel("|q*(periodic) / q*(relaxed) - 1|")
    ax0 = axes[0][0]
    ax0.plot([], [], "o", mfc="white", color="k",
             label="d/L > 0.045: layer > 0.5% off the 2D model")
    ax0.plot([], [], "x", color="k", label="at the right edge: De = 1e8 (exact: 0)")
    ax0.plot([], [], "*", color="k", mec="k", label="exact ring's field (ring check)")
    fig.legend(loc="outside lower center", ncol=4, fontsize=8)
    fig.suptitle("Memory of the previous revolution (exact-layer cover, periodic vs relaxed "
                 f"rubber), extent X = {EXTENT:g} R; values below 1e-12 drawn at 1e-12",
                 fontsize=10)
    _save(fig, path)


def print_table(rows: list[dict[str, Any]], checks: list[dict[str, Any]],
                hand: dict[str, float]) -> None:
    print(f"\n{'X':>5s} {'L/R':>5s} {'ratio':>5s} {'H0/R':>7s} {'Es':>6s} {'De':>8s} "
          f"{'q* relaxed':>13s} {'dq*/q*':>11s} {'dW/W':>11s} {'dp/p':>11s} {'d/L':>6s} valid")
    for r in rows:
        head = (f"{r['extent']:5g} {r['thickness']:5g} {r['ratio']:5g} {r['h0']:+7.0e} "
                f"{r['es']:6.0e} {r['de']:8.2e}")
        if r["status"] != "ok":
            print(f"{head}  FAILED")
            continue
        print(f"{head} {r['q_star_relaxed']:13.6e} {r['rel_change_q']:+11.3e} "
              f"{r['rel_change_load']:+11.3e} {r['rel_change_p_max']:+11.3e} "
              f"{r['max_deflection_over_thickness']:6.3f} {r['valid']}")
    print("\nlargest |change| (De <= 1e3), by extent (and inside the layer's validity):")
    for extent in (EXTENT, EXTENT_DEFAULT):
        ok = [r for r in rows if r["extent"] == extent and r["status"] == "ok"
              and r["de"] != DE_LIMIT]
        for label, subset in (("all", ok), ("valid", [r for r in ok if r["valid"] == "yes"])):
            if not subset:
                continue
            for key in ("rel_change_q", "rel_change_load", "rel_change_p_max"):
                top = max(subset, key=lambda r, k=key: abs(r[k]))
                print(f"  X = {extent:g} {label:5s} {key:17s} {top[key]:+.3e} at "
                      f"L/R = {top['thickness']:g}, De = {top['de']:.3g}, ratio = "
                      f"{top['ratio']:g}, H0/R = {top['h0']:+g}, Es = {top['es']:g}")
        lim = [r for r in rows if r["extent"] == extent and r["status"] == "ok"
               and r["de"] == DE_LIMIT]
        top = max(lim, key=lambda r: abs(r["rel_change_q"]))
        print(f"  X = {extent:g} De = {DE_LIMIT:g} (exact 0): largest |dq*/q*| "
              f"{top['rel_change_q']:+.3e} at L/R = {top['thickness']:g}, "
              f"ratio = {top['ratio']:g}, H0/R = {top['h0']:+g}, Es = {top['es']:g}")
    print(f"  failed points: {sum(r['status'] != 'ok' for r in rows)}")
    print("\nring check (the memory with the exact ring's field round the free arc):")
    print(f"{'X':>5s} {'L/R':>5s} {'ratio':>5s} {'H0/R':>7s} {'Es':>6s} {'De':>8s} "
          f"{'model dq*/q*':>13s} {'ring dq*/q*':>12s} {'ring dW/W':>11s} {'ring dp/p':>11s} "
          f"{'M0 model':>10s} {'M0 ring':>10s}")
    for c in checks:
        print(f"{c['extent']:5g} {c['thickness']:5g} {c['ratio']:5g} {c['h0']:+7.0e} "
              f"{c['es']:6.0e} {c['de']:8.2e} {c['rel_change_q']:+13.3e} "
              f"{c['rel_change_q_ring']:+12.3e} {c['rel_change_load_ring']:+11.3e} "
              f"{c['rel_change_p_max_ring']:+11.3e} {c['moment0_model']:+10.2e} "
              f"{c['moment0_ring']:+10.2e}")
    print("\nhand estimate (closed form, docs/physics.md 2.3.2):")
    for k, v in hand.items():
        print(f"  {k:20s} {v:+.5e}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    t0 = time.perf_counter()
    rows = compute(args.workers)
    t_map = time.perf_counter() - t0
    checks = ring_check(rows)
    hand = hand_estimate()
    write_csv(rows, FIGURES / "memory.csv")
    plot(rows, checks, FIGURES / "memory.png")
    print_table(rows, checks, hand)
    print(f"\nrun time: map {t_map:.0f} s ({len(rows)} points x 2 memories, "
          f"{args.workers} workers), total {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
