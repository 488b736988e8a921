"""Thick covers in the 2D model (benchmarks/study_thick_covers.py, docs/ehl.md "Thick
covers"): L/R = 0.3 converges on three small meshes of one nested family, q* differences
falling at the rate measured for these members, and rows of the stored study reproduce.

Elastic, Es = 1e-4, ratio 0.3, extent 0.3, clamped ends (the study's setup), traced
from H0/R = 4e-3 as in the study.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

import rollnip
from rollnip.ehl import nip_mesh_spec, trace_nip

CSV_PATH = Path(__file__).resolve().parents[2] / "docs" / "figures" / "thick_covers.csv"
GROUPS = {"es": 1e-4, "ratio": 0.3, "thickness": 0.3, "cover": "elastic",
          "cover_ends": "clamped"}
H0 = -2e-3
#: a nested family (counts x2, radial ratio square-rooted per member), the study's
#: construction on members small enough for the test (812, 2860, 10676 unknowns)
SMALL_FAMILY = ((20, 1, 1, 4.0), (40, 2, 2, 2.0), (80, 4, 4, math.sqrt(2.0)))
#: a converged Newton solution recomputed along another continuation path
RTOL_VALUE = 1e-6


def _mesh(n_x: int, n_y: int, n_r: int, q: float):
    return nip_mesh_spec((n_x, n_y, n_r), 0.3, radial_ratio=q)


@pytest.fixture(scope="module")
def small_family():
    return [trace_nip([4e-3, H0], mesh=_mesh(*m), **GROUPS).results[-1] for m in SMALL_FAMILY]


def _stored(part: str, model: str, thickness: float, h0: float, level: str) -> dict:
    """The study's row (elastic, extent 0.3; the 2D rows with clamped ends)."""
    with CSV_PATH.open() as f:
        for r in csv.DictReader(f):
            if (r["part"], r["model"], r["level"], r["law"]) == (part, model, level,
                                                                  "elastic") \
                    and r["ends"] in ("clamped", "-") and float(r["extent"]) == 0.3 \
                    and float(r["thickness"]) == thickness and r["h0"] \
                    and math.isclose(float(r["h0"]), h0, abs_tol=1e-12):
                return r
    raise KeyError((part, model, thickness, h0, level))


def test_thick_cover_converges_on_three_meshes_of_one_family(small_family):
    q = [r.q_star for r in small_family]
    assert all(r.converged for r in small_family)
    d1, d2 = q[1] - q[0], q[2] - q[1]
    # q* rises monotonically as the cover's thickness and the nip are resolved
    assert d1 > 0.0 and d2 > 0.0
    # measured d1 / d2 = 16 (observed order 4.0): on members this coarse the single
    # element across the gap and the cover dominates, not the order-1 error of the
    # clamped corners at the sector's ends (which takes over on finer meshes)
    order = math.log2(d1 / d2)
    assert 3.0 < order < 5.0
    q_ext = q[2] + d2 / (2.0 ** order - 1.0)
    # against the study's finest member (160, 4, 8, 2^(1/2)): within the x error the
    # study estimates for this family's meshes (~1e-3 on the middle member)
    finest = float(_stored("family", "fem", 0.3, H0, "2")["q_star"])
    assert abs(q_ext / finest - 1.0) < 1e-3
    # a graded cover does not strain the rubber more than it is strained (max stretch
    # - 1 ~0.1 at L/R = 0.3, H0/R = -2e-3)
    assert all(0.05 < r.max_strain < 0.3 for r in small_family)


def test_stored_family_row_reproduces():
    """The coarsest member of the study's L/R = 0.3 family at H0/R = -2e-3."""
    row = _stored("family", "fem", 0.3, H0, "0")
    mesh = _mesh(int(row["n_x"]), int(row["n_y"]), int(row["n_r"]), float(row["radial_ratio"]))
    r = trace_nip([2e-3, H0], mesh=mesh, start_h0=4e-3, **GROUPS).results[-1]
    assert r.n_unknowns == int(row["unknowns"])
    for key in ("q_star", "load", "p_max"):
        assert getattr(r, key) == pytest.approx(float(row[key]), rel=RTOL_VALUE), key


def test_stored_layer_curve_row_reproduces():
    """The exact-layer lubrication cover beside the 2D curve at L/R = 0.3, -2e-3."""
    row = _stored("curve", "layer", 0.3, H0, "-")
    case = rollnip.Case(model="lubrication", cover="layer", es=1e-4, ratio=0.3, de=math.inf,
                        thickness=0.3, h0=5e-3, extent=0.3)
    r = rollnip.trace(case, "h0", [5e-3, 0.0, H0]).results[-1]
    for key in ("q_star", "load", "p_max"):
        assert getattr(r, key) == pytest.approx(float(row[key]), rel=RTOL_VALUE), key


@pytest.mark.slow
def test_study_family_reproduces_at_thick_cover():
    """The study's whole L/R = 0.3 family at -2e-3 (34k unknowns on the finest, ~1 min)."""
    q = []
    for level in ("0", "1", "2"):
        row = _stored("family", "fem", 0.3, H0, level)
        mesh = _mesh(int(row["n_x"]), int(row["n_y"]), int(row["n_r"]),
                     float(row["radial_ratio"]))
        r = trace_nip([2e-3, H0], mesh=mesh, start_h0=4e-3, **GROUPS).results[-1]
        assert r.q_star == pytest.approx(float(row["q_star"]), rel=RTOL_VALUE)
        q.append(r.q_star)
    assert (q[1] - q[0]) * (q[2] - q[1]) > 0.0
    assert abs(q[2] - q[1]) < abs(q[1] - q[0]) / 4.0


def test_the_presets_take_the_thick_cover_family_outside_the_uniform_range():
    """benchmarks/study_default_mesh.py: the uniform (80, 3, 3) misses by 1.2e-3 at L/R =
    0.3 and 1.6e-3 at 0.02 (-2e-3); the family's (80, 2, 4) graded mesh by 4.4e-5, 2.0e-4."""
    from rollnip.ehl import THICK_PRESETS

    for thickness in (0.05, 0.1, 0.15, 0.03):
        m = nip_mesh_spec("default", thickness=thickness)
        assert (m.n_y, m.n_r, m.radial_ratio) == (3, 3, 1.0)
    for name, member in (("coarse", 0), ("default", 1), ("fine", 2)):
        m = nip_mesh_spec(name, thickness=0.3)
        assert (m.n_x, m.n_y, m.n_r) == THICK_PRESETS[name]
        assert m.radial_ratio == pytest.approx(15.0 ** (0.5 ** (member + 1)))
    thin = nip_mesh_spec("default", thickness=0.02)
    assert (thin.n_r, thin.radial_ratio) == (4, 1.0)
    r = trace_nip([4e-3], mesh="coarse", **GROUPS).results[0]  # the model picks it
    assert r.mesh == THICK_PRESETS["coarse"] and r.summary()["radial_ratio"] == pytest.approx(
        15.0 ** 0.5)
