"""Clamped against traction-free cover ends (benchmarks/study_cover_ends.py, docs/ehl.md
"Cover ends"): the end condition's effect on q* dies out with the sector's length, and
the stored study reproduces.

Base case (viscoelastic, Es = 1e-4, ratio 0.3, De = 1e-2, L/R = 0.05, H0/R = -2e-3),
the study's coarse meshes (the preset's n_x taken at X = 0.3), extents 0.3 and 0.5.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

from rollnip.ehl import nip_mesh_spec, trace_nip

CSV_PATH = Path(__file__).resolve().parents[2] / "docs" / "figures" / "cover_ends.csv"
BASE = {"es": 1e-4, "ratio": 0.3, "de": 1e-2, "thickness": 0.05}
H0 = -2e-3
EXTENTS = (0.3, 0.5)
#: the stored study against a recomputation (a converged Newton solution: q* to ~1e-10)
RTOL_VALUE = 1e-6
RTOL_ENDS = 1e-4


@pytest.fixture(scope="module")
def results():
    """(extent, cover_ends) -> NipResult at the base case, traced from 4e-3."""
    out = {}
    for extent in EXTENTS:
        for ends in ("clamped", "free"):
            mesh = nip_mesh_spec("coarse", extent, preset_extent=0.3)
            tr = trace_nip([4e-3, H0], extent=extent, cover_ends=ends, mesh=mesh, **BASE)
            out[extent, ends] = tr.results[-1]
    return out


def _stored() -> dict[tuple[float, str], dict[str, float]]:
    rows = {}
    with CSV_PATH.open() as f:
        for r in csv.DictReader(f):
            if (r["mesh"], r["case"]) == ("coarse", "viscoelastic") and float(r["h0"]) == H0:
                rows[float(r["extent"]), r["cover_ends"]] = {
                    k: float(r[k]) if r[k] else math.nan
                    for k in ("q_star", "load", "p_max", "dq_ends")}
    return rows


def _ends_effect(results, extent: float) -> float:
    return results[extent, "clamped"].q_star / results[extent, "free"].q_star - 1.0


def test_free_and_clamped_ends_converge_as_the_sector_grows(results):
    d_short, d_long = _ends_effect(results, 0.3), _ends_effect(results, 0.5)
    # the clamped sector is the stiffer one: less interference flattening, less flux
    assert -5e-3 < d_short < -1e-3
    assert d_long < 0.0
    # exponential decay, ~x18 per 0.1 R of sector (k L ~ 1.4): x300 from 0.3 to 0.5
    assert abs(d_long) < abs(d_short) / 50.0
    assert abs(d_long) < 1e-4  # the target: the end condition is negligible at 0.5
    for extent in EXTENTS:
        assert results[extent, "clamped"].converged and results[extent, "free"].converged
        assert results[extent, "clamped"].n_unknowns == results[extent, "free"].n_unknowns


def test_stored_study_rows_reproduce(results):
    stored = _stored()
    for key in ((0.3, "clamped"), (0.3, "free"), (0.5, "free")):
        r, s = results[key], stored[key]
        assert r.q_star == pytest.approx(s["q_star"], rel=RTOL_VALUE), key
        assert r.load == pytest.approx(s["load"], rel=RTOL_VALUE), key
        assert r.p_max == pytest.approx(s["p_max"], rel=RTOL_VALUE), key
    assert _ends_effect(results, 0.3) == pytest.approx(stored[0.3, "clamped"]["dq_ends"],
                                                       rel=RTOL_ENDS)
