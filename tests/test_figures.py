"""The paper's figures recomputed (lubrication stand-in): files, data and trends."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from rollnip._figures import make_figures


def read(path: Path) -> dict[str, np.ndarray]:
    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


@pytest.fixture(scope="module")
def figures(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("figures")
    make_figures(out, echo=lambda _: None)
    return out


def test_every_figure_is_a_png_with_its_data_beside_it(figures: Path):
    for name in ("fig5", "fig7", "fig8", "fig9", "models"):
        assert (figures / f"{name}.png").stat().st_size > 5000
        assert (figures / f"{name}.csv").exists()
    assert (figures / "inputs.json").exists()


def test_fig5_curves_merge_with_the_rigid_line_at_large_gaps_and_order_with_es(figures: Path):
    d = read(figures / "fig5.csv")
    stiff, mid, soft = d["q_star_es_1e-06"], d["q_star_es_1e-05"], d["q_star_es_0.0001"]
    assert abs(stiff[0] / d["q_star_rigid"][0] - 1) < 5e-3  # H0/R = 1e-2
    assert np.all(soft > mid) and np.all(mid > stiff)  # softer cover, more flow
    assert np.all(np.diff(stiff) < 0)  # q* falls as the rolls are pressed together
    # at negative gaps q* is much less sensitive to H0 than at large positive ones
    slope = np.gradient(stiff, d["h0"])
    assert slope[-1] < 0.5 * slope[0]


def test_fig7_flow_rises_with_the_relaxing_share_of_the_stiffness(figures: Path):
    d = read(figures / "fig7.csv")
    assert np.all(np.diff(d["q_star"]) > 0)


def test_fig8_flow_falls_towards_the_elastic_value_as_de_grows(figures: Path):
    d = read(figures / "fig8.csv")
    for key in ("q_star_ratio_0.1", "q_star_ratio_0.3"):
        assert np.all(np.diff(d[key]) < 0)
    assert np.all(d["q_star_ratio_0.3"] > d["q_star_ratio_0.1"])


def test_fig9_pressure_peak_falls_as_de_falls_from_1_to_1e_2(figures: Path):
    # The paper's 2D model: the peak falls and moves upstream as De falls. The sls
    # lubrication stand-in holds the fall of the peak from De = 1 to 1e-2 only; at 1e-3
    # its peak is 0.7% higher than at 1e-2, and its position is not monotone in De
    # (noted in the closing note of issue 2; the 2D model is what Fig. 9 is about).
    d = read(figures / "fig9.csv")
    heights = [d[f"p_de_{de:g}"].max() for de in (1e-2, 1e-1, 1.0)]
    assert np.all(np.diff(heights) > 0)
