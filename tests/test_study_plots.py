"""Study plots: labels with symbols and scales, log axes only for log-spaced grids,
failed points marked and counted in the legend."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rollnip import NipParameters, StudySpec, StudyStore, run_study
from rollnip.studies import _plots, collect
from rollnip.studies._plots import log_spaced

pytest.importorskip("matplotlib")


@pytest.mark.parametrize(("values", "log"), [
    ((1e-3, 1e-2, 1e-1, 1.0), True),
    ((1e-5, 3e-5, 1e-4, 3e-4), True),          # 1-3-10 steps: about geometric
    ((1.0, 1e-1, 1e-2), True),                 # any order
    ((1e-5, 1e-4), True),                      # two values a decade apart
    ((0.1, 0.2, 0.3, 0.4), False),             # evenly spaced
    ((1e-3, 2e-3), False),
    ((4e-3, 2e-3, 0.0, -2e-3), False),         # not all positive
    ((-1e-3, -1e-4, -1e-5), False),
    ((1e-2, 1e-1, 1.0, np.inf), False),        # De = inf: not a log axis
    ((1.0, 1.05, 1.1), False),                 # positive but nearly even and narrow
])
def test_a_log_axis_only_for_positive_roughly_geometric_grids(values, log):
    assert log_spaced(values) is log


@pytest.fixture
def figures(monkeypatch):
    """The figures plot_study draws, by file name (not written)."""
    drawn: dict[str, object] = {}

    def keep(fig, path: Path) -> Path:
        drawn[path.name] = fig
        return path

    monkeypatch.setattr(_plots, "_save", keep)
    return drawn


def legend_texts(fig) -> list[str]:
    legends = [*fig.legends, *(ax.get_legend() for ax in fig.axes)]
    return [t.get_text() for leg in legends if leg is not None for t in leg.get_texts()]


def test_curves_are_labelled_log_where_log_spaced_and_mark_the_failed_points(
        tmp_path: Path, figures):
    # thin-layer: the narrow nips at H0/R = 9e-4 and 8e-4 fail (the deflection oscillates)
    spec = StudySpec(cover="thin-layer", grid={"h0": (3e-3, 2e-3, 9e-4, 8e-4)},
                     base=NipParameters(es=1e-6))
    run_study(spec, tmp_path, engine="serial", progress=False, plot=False)
    spec_, data, _ = collect(StudyStore(tmp_path))
    _plots.plot_study(spec_, data, tmp_path)
    ax = figures["q_star.png"].axes[0]
    assert ax.get_xlabel() == "$H_0/R$"
    assert ax.get_ylabel() == r"flow rate $q^* = Q/(2VR)$"
    assert ax.get_xscale() == "linear"  # H0/R: not log-spaced
    assert "failed (2)" in legend_texts(figures["q_star.png"])
    marks = [line for line in ax.get_lines() if line.get_label() == "failed (2)"][0]
    np.testing.assert_array_equal(marks.get_xdata(), [9e-4, 8e-4])
    assert marks.get_marker() == "x" and marks.get_color() == "red"
    assert figures["load.png"].axes[0].get_ylabel() == r"load $W/(\mu V)$"
    assert figures["p_max.png"].axes[0].get_ylabel() == r"peak pressure $p_{\max}/(\mu V/R)$"
    assert "thin-layer cover" in ax.get_title()


def test_a_curve_along_a_log_spaced_group_has_a_log_axis(tmp_path: Path, figures):
    spec = StudySpec(cover="sls", grid={"h0": (-1e-3,), "es": (1e-5, 1e-4, 1e-3)},
                     base=NipParameters())
    run_study(spec, tmp_path, engine="serial", progress=False, plot=False)
    spec_, data, _ = collect(StudyStore(tmp_path))
    _plots.plot_study(spec_, data, tmp_path, ("q_star",))
    ax = figures["q_star.png"].axes[0]
    assert ax.get_xscale() == "log"
    assert ax.get_xlabel() == r"$E_s = \mu V/((K_0+K_1) R^2)$"
    assert "$H_0/R$ = -0.001" in ax.get_title()  # the fixed groups are named


def test_a_map_has_labels_log_axes_where_log_spaced_and_marks_failed_and_missing_points(
        tmp_path: Path, figures):
    spec = StudySpec(cover="sls", grid={"h0": (4e-3, 2e-3, 0.0, -2e-3),
                                        "de": (1e-3, 1e-2, 1e-1, 1.0),
                                        "ratio": (0.3,)},
                     base=NipParameters(es=1e-4))
    run_study(spec, tmp_path, engine="serial", progress=False, plot=False)
    store = StudyStore(tmp_path)
    store.point_path(5).unlink()                   # not computed
    failed = store.read_point(6)                   # failed, with a reason
    store.write_point({"index": 6, "status": "failed", "reason": "test",
                       "params": failed["params"], "rollnip_version": "test",
                       "run_id": "test", "wall_time": 0.0})
    spec_, data, _ = collect(store)
    _plots.plot_study(spec_, data, tmp_path, ("q_star",))
    fig = figures["q_star.png"]
    ax = fig.axes[0]
    assert ax.get_xlabel() == r"$De = \lambda V/R$" and ax.get_xscale() == "log"
    assert ax.get_ylabel() == "$H_0/R$" and ax.get_yscale() == "linear"
    assert fig.axes[1].get_ylabel() == r"flow rate $q^* = Q/(2VR)$"  # the colour bar
    assert set(legend_texts(fig)) == {"failed (1)", "not computed (1)"}
    marks = {line.get_label(): line for line in ax.get_lines()}
    # point 5: row 1 (H0/R = 2e-3), column 1 (De = 1e-2); point 6: column 2
    assert (marks["not computed (1)"].get_xdata()[0], marks["not computed (1)"].get_ydata()[0]
            ) == (1e-2, 2e-3)
    assert (marks["failed (1)"].get_xdata()[0], marks["failed (1)"].get_ydata()[0]
            ) == (1e-1, 2e-3)


def test_rollnip_plot_writes_pngs_of_a_partial_study(tmp_path: Path, capsys):
    from rollnip._cli import main

    spec = StudySpec(cover="sls", grid={"h0": (2e-3, 1e-3, 0.0, -1e-3),
                                        "de": (1e-2, 1e-1, 1.0, np.inf)}, base=NipParameters())
    run_study(spec, tmp_path, engine="serial", progress=False, plot=False)
    StudyStore(tmp_path).point_path(0).unlink()
    main(["plot", str(tmp_path)])
    out = capsys.readouterr().out.split()
    assert {Path(p).name for p in out} == {"q_star.png", "load.png", "p_max.png"}
    assert all(Path(p).stat().st_size > 1000 for p in out)
