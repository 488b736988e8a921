"""The paper's figures recomputed (lubrication stand-in; Fig. 7 by the 2D model): files,
data and trends; the legend of a curve that stopped early; the figure names."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from rollnip import Case, InputError, Trace
from rollnip._figures import VALUES, figure_case, make_figures, reached_label, select_figures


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
    for name in ("fig5", "fig7", "fig8", "fig9", "models", "films"):
        assert (figures / f"{name}.png").stat().st_size > 5000
        assert (figures / f"{name}.csv").exists()
    assert (figures / "inputs.json").exists()


def test_the_films_follow_the_rigid_separation_flux_and_soften_with_the_cover(figures: Path):
    d = read(figures / "films.csv")
    rigid, stiff, soft = d["film_a_rigid_rolls"], d["film_a_es_1e-07"], d["film_a_es_1e-05"]
    h0 = d["h0"]
    pos = np.isfinite(rigid)
    # rigid rolls, S = 1: each film is q* -> 1.2257 H0 as the inlet recedes (X = 0.25:
    # 0.9895 of it at H0/R = 4e-3, 0.9994 at 5e-4; circle gap)
    ratio = rigid[pos] / (1.2257 * h0[pos])
    assert np.all(np.abs(ratio - 1.0) < 1.2e-2) and abs(ratio[-1] - 1.0) < 1e-3
    assert np.all(np.diff(ratio) > 0)
    assert np.all(stiff[pos] >= rigid[pos]) and np.all(soft > stiff)
    assert np.array_equal(d["film_a_es_1e-06"], d["film_b_es_1e-06"])  # S = 1
    # at interference the films hardly follow the gap (the inlet meters them)
    slope = np.gradient(stiff, h0)
    assert slope[-1] < 0.1 * slope[0]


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
    # (the 2D model is what Fig. 9 is about).
    d = read(figures / "fig9.csv")
    heights = [d[f"p_de_{de:g}"].max() for de in (1e-2, 1e-1, 1.0)]
    assert np.all(np.diff(heights) > 0)


def _trace(values, reached_h0, **kw) -> Trace:
    """A Trace-like branch in H0 that reached the gaps ``reached_h0`` (no solve)."""
    results = tuple(SimpleNamespace(case=SimpleNamespace(h0=h)) for h in reached_h0)
    return Trace(Case(), "h0", tuple(values), results, **kw)  # type: ignore[arg-type]


def test_a_curve_that_stopped_early_is_labelled_with_the_deepest_gap_it_reached():
    gaps = (5e-3, 0.0, -4e-3, -5e-3)
    # the 2D Es = 1e-5 curve: the branch turned back at -4.46e-3, and the last converged
    # continuation value lies on the way back (8.3e-5): the label names -4e-3
    folded = _trace(gaps, gaps[:3], completed=False, last_converged=8.27571e-5,
                    folds=(-4.459e-3,))
    assert reached_label("Es = 1e-05", folded) == "Es = 1e-05 (to H0/R = -0.004)"
    assert reached_label("Es = 1e-05", _trace(gaps, gaps)) == "Es = 1e-05"
    assert reached_label("sls", _trace(gaps, (), completed=False)) == (
        "sls: no solution in range")


def test_figure_names_are_checked_and_fig6_needs_the_2d_model():
    assert select_figures("fem", None) == ("fig5", "fig6", "fig7", "fig8", "fig9", "models",
                                         "films", "meniscus")
    assert "fig6" not in select_figures("lubrication", None)
    assert "meniscus" not in select_figures("lubrication", None)
    assert select_figures("fem", "models, fig7") == ("fig7", "models")
    for model, only in (("fem", ""), ("lubrication", " "), ("fem", "fig5,,fig7"),
                        ("fem", "fig10"), ("lubrication", "fig6")):
        with pytest.raises(InputError) as err:
            select_figures(model, only)
        assert err.value.parameter == "only"


def test_the_2d_model_draws_the_free_meniscus_against_ca_and_the_gap(tmp_path):
    """The film thins as Ca grows, stays above the lubrication film split (Ca -> inf),
    and grows with the gap; the shapes' tips move towards the nip as Ca grows; an
    elastic cover thickens the film, the more the narrower the gap, and its films level
    off at the interference (Carvalho & Scriven's trend) where rigid rolls' close."""
    import csv

    pytest.importorskip("matplotlib")
    paths = make_figures(tmp_path, figure_case("fem", "coarse"), which=("meniscus",),
                         echo=lambda line: None)
    assert paths["meniscus"].exists()
    rows = list(csv.DictReader((tmp_path / "meniscus.csv").open()))
    col = {k: [float(r[k]) for r in rows if r[k] not in ("", "nan")] for k in rows[0]}
    film = col["film_a_over_h0"]
    assert len(film) == 5 and all(a > b for a, b in zip(film, film[1:], strict=False))
    assert min(film) > max(col["film_a_lubrication"][1:2]) / 1e-3
    assert all(a < b for a, b in zip(col["film_a_2d"], col["film_a_2d"][1:], strict=False))
    tips = [min(col[f"x_surface_ca_{ca:g}"]) for ca in (0.1, 1.0, 10.0)]
    assert tips[0] > tips[1] > tips[2]
    # on the elastic cover (Es = 1e-4): thicker than rigid rolls' films, the more the
    # narrower the gap (the cover opens it); from H0/R = 4e-3 to the interference -2e-3
    # the films fall ever more slowly (measured slopes 0.94, 0.65, 0.49, 0.37, 0.28
    # against 1.30 for rigid rolls)
    cover = dict(zip(col["h0_elastic_cover"], col["film_a_elastic_cover"], strict=True))
    rigid = dict(zip(col["h0"], col["film_a_2d"], strict=False))
    excess = [cover[h] / rigid[h] - 1.0 for h in (1e-3, 2e-3, 4e-3)]
    assert excess[0] > excess[1] > excess[2] > 0.0, excess
    gaps = sorted(cover, reverse=True)
    assert len(gaps) == 6 and gaps[-1] == -2e-3
    slopes = [(cover[a] - cover[b]) / (a - b) for a, b in zip(gaps, gaps[1:], strict=False)]
    assert all(s > 0.0 for s in slopes) and slopes[-1] < 0.5 * slopes[0] < 1.3, slopes


def test_the_2d_model_draws_fig7_from_its_base_case_with_progress_and_inputs(tmp_path):
    pytest.importorskip("matplotlib")
    lines: list[str] = []
    paths = make_figures(tmp_path, figure_case("fem", "coarse"), which=("fig7",),
                         echo=lines.append)
    assert paths["fig7"].exists() and paths["fig7"].stat().st_size > 5000
    # progress: the base case, the ratio trace and the written file, with elapsed times
    assert len(lines) == 3 and all(line.startswith("[") for line in lines)
    assert "base case" in lines[0] and "fig7" in lines[1] and str(paths["fig7"]) in lines[2]
    d = read(tmp_path / "fig7.csv")
    assert np.all(np.diff(d["ratio"]) > 0) and np.all(np.diff(d["q_star"]) > 0)
    inputs = json.loads((tmp_path / "inputs.json").read_text())
    assert inputs["figures"] == ["fig7"] and inputs["mesh"] == "coarse"
    (fig7,) = inputs["cases"]["fig7"]
    assert fig7["case"]["model"] == "fem" and fig7["case"]["numerics"] == {"mesh": "coarse",
                                                                     "cover_ends": "free"}
    assert fig7["parameter"] == "ratio" and fig7["case"]["groups"]["extent"] == 0.45


def test_the_cross_model_view_adds_springs_with_the_layers_stiffness_at_the_nip(tmp_path):
    import math

    from rollnip._figures import _Figures, figure_case
    from rollnip.lubrication._layer import layer_compliance

    view = _Figures(figure_case("lubrication"), tmp_path, lambda _: None)
    entries = {column: case for case, _, column in view.model_cases()}
    spring, sls = entries["q_star_lubrication_spring_k"], entries["q_star_lubrication_sls_k"]
    base = view.lubrication()
    k_star = math.pi / (4 * math.sqrt(2 * abs(base.h0)))
    # a spring of the layer's compliance at k*, with the instantaneous modulus 1 - ratio/2
    assert spring.es == pytest.approx(base.es * float(layer_compliance(k_star, 0.05))
                                      / (1 - base.ratio / 2))
    # the sls cover relaxes to the rubber's relaxed modulus: (1 - ratio_K) = (1 - r)/(1 - r/2)
    assert 1 - sls.ratio == pytest.approx((1 - base.ratio) / (1 - base.ratio / 2))
    assert "layer" in {case.cover for case in entries.values()}


def test_working_ahead_in_a_second_thread_gives_the_same_figures(figures: Path, tmp_path):
    # the module fixture ran with the default jobs (2 on two cores); one thread here
    one = tmp_path / "one"
    make_figures(one, echo=lambda _: None, jobs=1, which=("fig5", "fig8", "fig9"))
    for name in ("fig5", "fig8", "fig9"):
        assert (one / f"{name}.csv").read_text() == (figures / f"{name}.csv").read_text()


def test_an_error_in_a_curve_worked_ahead_reaches_the_caller(tmp_path, monkeypatch):
    from rollnip._figures import _Figures

    real = _Figures.fig5_trace

    def failing(self, es):
        if es == VALUES["lubrication"].fig5_es[-1]:  # a curve the second thread traces
            raise RuntimeError("a curve failed")
        return real(self, es)

    monkeypatch.setattr(_Figures, "fig5_trace", failing)
    with pytest.raises(RuntimeError, match="a curve failed"):
        make_figures(tmp_path, echo=lambda _: None, jobs=2, which=("fig5",))


def test_the_second_thread_takes_the_last_curve_first_and_leaves_the_rest_to_the_figures():
    import threading

    from rollnip._figures import _Ahead

    before = set(threading.enumerate())
    pool = _Ahead()
    (worker,) = set(threading.enumerate()) - before
    hold, ran = threading.Event(), []

    def job(name):
        def run():
            ran.append((name, threading.current_thread().name))
            if name == "blocker":
                hold.wait(10)
            return name
        return run

    blocker = pool.submit(job("blocker"))
    while not ran:  # the second thread is busy with it
        threading.Event().wait(0.01)
    futures = {name: pool.submit(job(name)) for name in ("first", "second", "third")}
    # a curve not started yet is the main thread's as soon as a figure needs it
    assert futures["first"].cancel()
    hold.set()
    assert [futures[n].result(10) for n in ("third", "second")] == ["third", "second"]
    assert blocker.result(10) == "blocker"
    # the last submitted first; the cancelled one never ran there
    assert [name for name, _ in ran] == ["blocker", "third", "second"]
    assert {thread for _, thread in ran} == {"rollnip-figures-ahead"}
    # closed, the thread ends once its calls are done
    pool.close()
    worker.join(10)
    assert not worker.is_alive()


def test_a_figure_that_fails_leaves_no_curve_to_trace_behind(tmp_path, monkeypatch):
    import threading

    from rollnip._figures import _Figures

    runs, started, failed = [], threading.Event(), threading.Event()
    real = _Figures.work_ahead

    def spy(self, which, pool):
        runs.append(self)
        real(self, which, pool)

    def fig5_fails(self):
        started.wait(10)  # once the second thread holds its first curve
        raise RuntimeError("a figure failed")

    def slow_de_curve(self, ratio, fig):  # the second thread's first curve: held
        started.set()
        failed.wait(10)
        return {}

    monkeypatch.setattr(_Figures, "work_ahead", spy)
    monkeypatch.setattr(_Figures, "fig5", fig5_fails)
    monkeypatch.setattr(_Figures, "_de_curve", slow_de_curve)
    with pytest.raises(RuntimeError, match="a figure failed"):
        make_figures(tmp_path, echo=lambda _: None, jobs=2, which=("fig5", "fig8"))
    failed.set()
    futures = list(runs[0].ahead.values())
    # the Fig. 5 curves were still queued behind the held one: cancelled, never traced
    assert len(futures) == 4 and sum(f.cancelled() for f in futures) == 3
