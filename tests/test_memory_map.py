"""The memory of the previous revolution (docs/physics.md 2.3.2).

The exact-layer cover with ``memory = "periodic"`` against ``"relaxed"``: the exact
limits (no memory as De -> 0 and De -> inf), the closed-form memory at one point, and
rows of the stored map (docs/figures/memory.csv, benchmarks/study_memory.py) recomputed
through the public API, so that the map cannot go stale silently. Every point here is a
row of the map: each nip is solved once (cached) and serves both kinds of test.
"""

from __future__ import annotations

import csv
import functools
import math
from pathlib import Path

import numpy as np
import pytest

import rollnip

CSV = Path(__file__).resolve().parents[1] / "docs" / "figures" / "memory.csv"
GROUPS = ("thickness", "de", "ratio", "h0", "es", "extent")

# rows of the map: (extent, thickness, ratio, H0/R, Es, De)
SMALL_DE = (0.9, 0.05, 0.5, -2e-3, 1e-4, 1e-3)
LARGE_DE = (0.9, 0.05, 0.5, -2e-3, 1e-4, 1e8)
LARGE_DE_THICK_DEFAULT_EXTENT = (0.25, 0.3, 0.5, -2e-3, 1e-4, 1e8)
HAND = (0.9, 0.05, 0.3, -2e-3, 1e-4, 10**0.5)


@functools.cache
def solve(memory: str, **groups: float) -> rollnip.Result:
    return rollnip.solve(rollnip.Case(model="lubrication", cover="layer",
                                      numerics={"memory": memory}, **groups))


def groups_of(point: tuple[float, ...]) -> dict[str, float]:
    extent, thickness, ratio, h0, es, de = point
    return {"thickness": thickness, "de": de, "ratio": ratio, "h0": h0, "es": es,
            "extent": extent}


def changes(point: tuple[float, ...] | dict[str, float]) -> dict[str, float]:
    g = point if isinstance(point, dict) else groups_of(point)
    rel, per = solve("relaxed", **g), solve("periodic", **g)
    return {k: getattr(per, k) / getattr(rel, k) - 1.0 for k in ("q_star", "load", "p_max")}


@functools.cache
def rows() -> tuple[dict[str, str], ...]:
    with CSV.open() as f:
        return tuple(csv.DictReader(f))


def stored(point: tuple[float, ...]) -> dict[str, str]:
    g = groups_of(point)
    hits = [r for r in rows() if all(math.isclose(float(r[k]), g[k], rel_tol=1e-12)
                                     for k in GROUPS)]
    assert len(hits) == 1, point
    return hits[0]


def largest() -> tuple[float, ...]:
    """The map's largest |change of q*| (X = 0.9, De <= 1e3)."""
    r = max((r for r in rows() if float(r["extent"]) == 0.9 and float(r["de"]) <= 1e3),
            key=lambda r: abs(float(r["rel_change_q"])))
    return tuple(float(r[k]) for k in ("extent", "thickness", "ratio", "h0", "es", "de"))


# ------------------------------------------------------------------ exact limits
def test_no_memory_as_de_goes_to_zero():
    # the history left at the exit decays round the ring by exp(-kappa),
    # kappa = 2 pi beta0 / (G_inst De) = 4.2e3 at De = 1e-3: nothing comes back
    d = changes(SMALL_DE)
    assert max(abs(v) for v in d.values()) <= 1e-12


def test_no_memory_for_the_elastic_cover():
    # De = inf: no history variables at all, periodic is the relaxed elastic layer
    d = changes({**groups_of(LARGE_DE), "de": math.inf, "extent": 0.25})
    assert max(abs(v) for v in d.values()) <= 1e-14


def test_memory_vanishes_as_de_grows_where_the_domain_holds_the_deflection():
    # De = 1e8 with the cover's deflection field inside the domain (X = 0.9, L/R = 0.05):
    # what is left is the grid's integral of the deflection (exactly 0 on the ring), a
    # discretisation error (7e-8 on 400 cells, 9e-9 on 800)
    d = changes(LARGE_DE)
    assert max(abs(v) for v in d.values()) <= 3e-7


def test_memory_vanishes_as_de_grows_on_the_default_domain_of_a_thick_cover():
    # the field carried round the ring integrates to zero (docs/physics.md 2.3.1), so
    # the history vanishes with 1/De: before, the tails' integral came back (+1.7e-3)
    assert abs(changes(LARGE_DE_THICK_DEFAULT_EXTENT)["q_star"]) <= 1e-8


# ------------------------------------------------------------------ the physics
def test_memory_is_the_shear_and_load_moments_of_the_deflection_carried_round_the_ring():
    # closed form (docs/physics.md 2.3.2): the deflection brought back to the nip is
    # Delta d = (b/G) (alpha/beta0) (alpha M1 + alpha^2 M2 / 2) / (e^kappa - 1), with the
    # thin layer's moments M1 = -(L^2/2) Es int tau, M2 = -(2/3) L^3 Es W, and the nip
    # takes it as a change Delta d / 2 of H0
    g = groups_of(HAND)
    L, de, ratio, es = g["thickness"], g["de"], g["ratio"], g["es"]
    rel = solve("relaxed", **g)
    dh0 = 1e-6
    slope = (solve("relaxed", **{**g, "h0": g["h0"] + dh0}).q_star
             - solve("relaxed", **{**g, "h0": g["h0"] - dh0}).q_star) / (2 * dh0)
    tau = -6.0 / rel.h + 12.0 * rel.q_star / rel.h**2
    m1 = -0.5 * L**2 * es * np.trapezoid(tau, np.arcsin(rel.x))
    m2 = -2.0 / 3.0 * L**3 * es * rel.load
    gi, b, beta0 = 1 - ratio / 2, ratio / 2, 1 - ratio
    alpha = beta0 / (gi * de)
    dd = (b / gi) * (alpha / beta0) * (alpha * m1 + alpha**2 * m2 / 2) / math.expm1(
        2 * math.pi * alpha)
    hand = slope * dd / 2 / rel.q_star
    model = changes(HAND)["q_star"]
    assert 1e-6 < model < 1e-5
    assert hand == pytest.approx(model, rel=0.2)


# ------------------------------------------------------------------ the stored map
def test_the_map_covers_the_whole_range_and_every_point_converged():
    assert {float(r["thickness"]) for r in rows()} >= {0.02, 0.3}
    assert {float(r["ratio"]) for r in rows()} >= {0.1, 0.5}
    de = {float(r["de"]) for r in rows()}
    assert min(de) <= 1e-3 and max(v for v in de if v <= 1e3) >= 1e3
    assert all(r["status"] == "ok" for r in rows())
    # the verdict of docs/physics.md 2.3.2: below 0.1% in q* on the map's domain
    assert abs(float(stored(largest())["rel_change_q"])) < 1e-3


@pytest.mark.parametrize("which", ["largest", "small-de", "large-de", "thick-default", "hand"])
def test_stored_rows_are_reproduced_by_the_public_api(which):
    point = {"largest": largest(), "small-de": SMALL_DE, "large-de": LARGE_DE,
             "thick-default": LARGE_DE_THICK_DEFAULT_EXTENT, "hand": HAND}[which]
    r, g = stored(point), groups_of(point)
    rel, per = solve("relaxed", **g), solve("periodic", **g)
    # the ring's history solve, (I - Phi T) h(x_0) = ..., has I - Phi T ~ circumference/De:
    # it turns round-off into ~1e-16 De (1.4e-8 to 2.3e-8 in load and p_max at De = 1e8,
    # the elastic-limit rows, between library builds); every other row reproduces to 1e-14
    per_tol = max(1e-8, 1e-15 * g["de"])
    for name, attr in (("q_star", "q_star"), ("load", "load"), ("p_max", "p_max")):
        assert getattr(rel, attr) == pytest.approx(float(r[f"{name}_relaxed"]), rel=1e-8)
        assert getattr(per, attr) == pytest.approx(float(r[f"{name}_periodic"]), rel=per_tol)
    for name, attr in (("q", "q_star"), ("load", "load"), ("p_max", "p_max")):
        change = getattr(per, attr) / getattr(rel, attr) - 1.0
        assert change == pytest.approx(float(r[f"rel_change_{name}"]), rel=1e-5,
                                       abs=max(1e-10, 2 * 1e-15 * g["de"]))
    d_over_l = float(np.max(np.abs(rel.deflection))) / g["thickness"]
    assert d_over_l == pytest.approx(float(r["max_deflection_over_thickness"]), rel=1e-8)
