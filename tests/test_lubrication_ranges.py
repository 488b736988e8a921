"""Lubrication models: how a nip is started, and the range where each model is refused.

* a stiff Winkler cover at an interference starts from its indentation state (Newton, a
  few iterations) instead of a continuation of thousands of steps;
* the thin layer is refused, before any work, where its equations have no smooth
  solution (an interference; softness above its range);
* a prescribed load must be a finite positive number;
* a converged q* at a tiny gap is right: the grid is graded to the nip, or the gap is
  refused with the range the grid resolves.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from rollnip import (
    ConvergenceError,
    InputError,
    LubricationOptions,
    NipParameters,
    rigid_flow_rate_quadrature,
    solve_for_load,
    solve_lubrication,
    trace_lubrication,
)
from rollnip.lubrication import _reynolds, solve_direct

#: q* of the lead's TOML case (SI: mu 0.05 Pa s, V 1 m/s, R 0.1 m, gap -4e-4 m, L 5 mm,
#: K = 5e9 Pa/m, ratio 0.3, lambda 1e-3 s) by the former start: continuation from
#: Es = 1e-15 at H0/R = 2e-3 in log(Es), then 2475 steps in H0 (24 s)
STIFF_SLS_Q_STAR = 6.88821140296068e-05


@pytest.fixture
def no_newton(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fail if any Newton iteration runs (the refusal must come before any work)."""
    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("Newton ran: the input was not refused before any work")

    monkeypatch.setattr(_reynolds, "newton", refuse)


# ------------------------------------------------------------------ stiff covers
def test_stiff_sls_cover_at_an_interference_is_solved_by_newton_from_its_indentation():
    params = NipParameters(h0=-2e-3, es=1e-9, ratio=0.3, de=1e-2, thickness=0.05)
    direct = solve_direct(params, "sls")  # None before: Newton could not start there
    assert direct is not None and direct.converged
    assert direct.newton.iterations <= 15
    assert direct.q_star == pytest.approx(STIFF_SLS_Q_STAR, rel=1e-8)
    assert solve_lubrication(params, "sls").q_star == pytest.approx(STIFF_SLS_Q_STAR, rel=1e-8)


@pytest.mark.parametrize("cover", ["spring", "sls"])
@pytest.mark.parametrize("es", [1e-8, 1e-6, 1e-4])
def test_indentation_start_lands_on_the_branch_continued_from_a_positive_gap(cover: str,
                                                                             es: float):
    params = NipParameters(h0=-2e-3, es=es, ratio=0.3, de=1e-2)
    direct = solve_direct(params, cover)
    assert direct is not None
    branch = trace_lubrication(params.replace(h0=2e-3), cover, "h0", [-2e-3],
                               raise_on_failure=True)
    assert direct.q_star == pytest.approx(branch.results[-1].q_star, rel=1e-8)


def test_h0_trace_of_a_stiff_cover_measures_the_state_by_its_current_size():
    # the pressures grow ~ -H0/Es: measured by the start's size the steps were tiny
    branch = trace_lubrication(NipParameters(h0=2e-3, es=1e-8), "spring", "h0", [-2e-3])
    assert branch.completed
    assert branch.continuation.steps < 100  # 378 before


def test_unresolved_inlet_of_a_stiff_cover_is_refused_naming_n_cells(no_newton: None):
    params = NipParameters(h0=-2e-2, es=1e-9)
    with pytest.raises(InputError, match="does not resolve the inlet") as err:
        solve_lubrication(params, "spring")
    assert err.value.parameter == "n_cells"
    assert "n_cells >= ~1700" in str(err.value)


# ------------------------------------------------------------------ thin layer
@pytest.mark.parametrize("thickness", [0.05, 0.01, 0.005])
@pytest.mark.parametrize("h0", [-2e-3, -5e-4, 0.0])
def test_thin_layer_refuses_an_interference_before_any_work(no_newton: None, thickness: float,
                                                            h0: float):
    with pytest.raises(InputError, match="cannot take an interference") as err:
        solve_lubrication(NipParameters(h0=h0, es=1e-4, thickness=thickness), "thin-layer")
    assert err.value.parameter == "h0"
    assert f"H0/R = {h0:g}" in str(err.value) and "--model fem" in str(err.value)
    assert "spring/sls" in str(err.value)


def test_thin_layer_refuses_a_softness_above_its_range_naming_es(no_newton: None):
    # softness 12 U kappa / (2 H0)^3.5 = 12.4 (it took 10 s to fail before)
    with pytest.raises(InputError, match="too soft for this gap") as err:
        solve_lubrication(NipParameters(h0=2e-3, es=1e-4, thickness=0.05), "thin-layer")
    assert err.value.parameter == "es"
    assert "Es <= 4.05e-06 at this gap" in str(err.value)
    assert "H0/R >= 0.005 at this Es" in str(err.value)


def test_thin_layer_depends_on_thickness_and_es_only_through_kappa():
    a = solve_lubrication(NipParameters(h0=2e-3, es=1e-6, thickness=0.05), "thin-layer")
    b = solve_lubrication(NipParameters(h0=2e-3, es=1e-3, thickness=0.005), "thin-layer")
    assert a.q_star == pytest.approx(b.q_star, rel=1e-9)


@pytest.mark.parametrize("h0", [5e-3, 2e-3, 5e-4])
def test_thin_layer_runs_below_the_measured_softness_onset(h0: float):
    from rollnip.lubrication import thin_layer_softness

    base = NipParameters(h0=h0, es=1.0, thickness=0.05)
    params = base.replace(es=0.4 / thin_layer_softness(base))  # softness 0.4
    res = solve_lubrication(params, "thin-layer")
    assert res.converged and res.resolved


def test_thin_layer_failure_names_the_requested_nip():
    # softness 1.6: tried, the branch meets the node-to-node oscillation
    with pytest.raises(ConvergenceError, match="oscillates from node to node") as err:
        solve_lubrication(NipParameters(h0=5e-4, es=1e-4, thickness=0.005), "thin-layer")
    assert "H0/R = 0.0005, Es = 0.0001 (requested)" in str(err.value)


def test_trace_stops_before_a_value_out_of_range():
    params = NipParameters(h0=5e-3, es=1e-6)
    branch = trace_lubrication(params, "thin-layer", "h0", [5e-3, 4e-3, 1e-4])
    assert branch.values == (5e-3, 4e-3) and not branch.completed
    assert "stopped before h0 = 0.0001" in branch.continuation.message
    with pytest.raises(InputError, match="too soft"):
        trace_lubrication(params, "thin-layer", "h0", [5e-3, 4e-3, 1e-4], raise_on_failure=True)


# ------------------------------------------------------------------ load
@pytest.mark.parametrize("load", [0.0, -5.0, math.nan, math.inf])
def test_solve_for_load_refuses_a_load_that_is_not_positive_before_any_work(no_newton: None,
                                                                            load: float):
    with pytest.raises(InputError, match="must be a finite number > 0") as err:
        solve_for_load(NipParameters(), "sls", load)
    assert err.value.parameter == "load"


# ------------------------------------------------------------------ tiny gaps
def _quadrature(params: NipParameters) -> float:
    with warnings.catch_warnings():  # quad warns about round-off at H0/R = 1e-12
        warnings.simplefilter("ignore")
        return rigid_flow_rate_quadrature(params)


@pytest.mark.parametrize("h0", [1e-2, 1e-4, 1e-6, 1e-7, 1e-8, 1e-10, 1e-12])
def test_rigid_flow_rate_matches_quadrature_down_to_tiny_gaps(h0: float):
    # with c = 0.03 fixed: 7.5e-4 wrong at 1e-7, 850x at 1e-12
    params = NipParameters(h0=h0, es=0.0)
    res = solve_lubrication(params, "rigid")
    assert res.converged
    assert abs(res.q_star / _quadrature(params) - 1.0) < 1e-9


def test_a_fixed_grading_refuses_gaps_it_cannot_resolve(no_newton: None):
    options = LubricationOptions(grading=0.03)
    with pytest.raises(InputError, match="below what the grid resolves") as err:
        solve_lubrication(NipParameters(h0=1e-8, es=0.0), "rigid", options)
    assert err.value.parameter == "h0"
    assert "this grid resolves |H0/R| >= 5.1e-07" in str(err.value)


@pytest.mark.parametrize("n_cells", [16, 50, 400])
@pytest.mark.parametrize("grading", [None, 0.03])
def test_every_converged_rigid_flow_rate_is_right(n_cells: int, grading: float | None):
    options = LubricationOptions(n_cells=n_cells, grading=grading)
    solved = 0
    for h0 in 10.0 ** np.arange(-2.0, -12.5, -1.0):
        params = NipParameters(h0=h0, es=0.0)
        try:
            res = solve_lubrication(params, "rigid", options)
        except InputError as exc:
            assert exc.parameter == "h0"
            continue
        solved += 1
        assert abs(res.q_star / _quadrature(params) - 1.0) < 10 * _reynolds.RESOLUTION_TOL, h0
    assert solved >= 2


@pytest.mark.parametrize("cover, params", [
    ("rigid", NipParameters(h0=3.3e-6, es=0.0)),
    ("rigid", NipParameters(h0=-2e-3, es=0.0)),  # (the scale of an interference)
    ("spring", NipParameters(h0=0.0, es=1e-12)),
    ("sls", NipParameters(h0=0.0, es=1e-12)),
    ("thin-layer", NipParameters(h0=5e-3, es=1e-6)),
])
def test_automatic_grading_keeps_the_default_grid_for_ordinary_nips(cover: str,
                                                                    params: NipParameters):
    from rollnip.lubrication import LubricationProblem, nip_half_width

    problem = LubricationProblem(cover, params.extent, scale_h0=params.h0,
                                 half_width=nip_half_width(params, cover))
    assert problem.grading == 0.03
