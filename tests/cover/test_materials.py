"""Relaxation spectra: construction, TOML, NNLS fit to dynamic data, hardness, plot."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rollnip import InputError
from rollnip.cover import PronySeries, fit_prony, plot_spectrum, prony_from_toml, shore_a_to_modulus


@pytest.mark.parametrize("kwargs", [
    {"beta0": -1.0},
    {"beta0": 1.0, "betas": (1.0,), "times": ()},
    {"beta0": 1.0, "betas": (-0.1,), "times": (1.0,)},
    {"beta0": 1.0, "betas": (0.1,), "times": (float("nan"),)},
    {"beta0": 0.0, "betas": (0.0,), "times": (1.0,)},
])
def test_invalid_spectra_are_rejected_with_the_parameter_named(kwargs: dict) -> None:
    with pytest.raises(InputError) as info:
        PronySeries(**kwargs)
    assert info.value.parameter in ("beta0", "betas", "times")


def test_spectrum_is_frozen_and_scales_to_paper_groups() -> None:
    s = PronySeries(0.7e6, (0.2e6, 0.1e6), (1e-4, 1e-2))
    with pytest.raises(AttributeError):
        s.beta0 = 1.0  # type: ignore[misc]
    d = s.dimensionless(speed=2.0, radius=0.1)
    assert d.total == pytest.approx(1.0)
    assert d.ratio == pytest.approx(0.3)
    assert d.times == pytest.approx((2e-3, 0.2))
    assert s.instantaneous_shear_modulus == pytest.approx(0.85e6)
    one = PronySeries.from_ratio(0.3, 0.01)
    assert (one.beta0, *one.betas, *one.times) == pytest.approx((0.7, 0.3, 0.01))


def test_dynamic_and_relaxation_moduli_agree_at_the_limits() -> None:
    s = PronySeries(1.0, (0.6, 0.4), (0.01, 1.0))
    g1, g2 = s.dynamic_moduli(np.array([1e-9, 1e9]))
    assert g1[0] == pytest.approx(float(s.relaxation_modulus(1e12)), rel=1e-8)
    assert g1[1] == pytest.approx(float(s.relaxation_modulus(0.0)), rel=1e-8)
    assert g2 == pytest.approx([0.0, 0.0], abs=1e-6)
    # G'' peaks near 1/lambda of a single mode, at beta/4
    one = PronySeries(1.0, (0.8,), (0.5,))
    w = np.logspace(-2, 3, 2001)
    _, loss = one.dynamic_moduli(w)
    assert w[np.argmax(loss)] == pytest.approx(2.0, rel=0.01)
    assert loss.max() == pytest.approx(0.2, rel=1e-4)


def test_toml_table_string_file_and_errors(tmp_path: Path) -> None:
    text = "[cover.material]\nbeta0 = 0.7e6\nbetas = [0.2e6, 0.1e6]\ntimes = [1e-4, 1e-2]\n"
    a = prony_from_toml(text, table="cover.material")
    f = tmp_path / "m.toml"
    f.write_text(text)
    b = prony_from_toml(f, table="cover.material")
    assert a == b == PronySeries(0.7e6, (0.2e6, 0.1e6), (1e-4, 1e-2))
    assert prony_from_toml({"beta0": 1.0, "betas": [1.0], "lambdas": [2.0]}).times == (2.0,)
    for bad in ("[x]\nbeta0 = 1\nbogus = 2\n", "beta0 = [", "[x]\nbetas = [1.0]\n",
                "[x]\nbeta0 = 'soft'\n", "[x]\nbeta0 = 1\nbetas = [1.0]\ntimes = ['a']\n"):
        with pytest.raises(InputError):
            prony_from_toml(bad, table="x")


def test_nnls_fit_recovers_a_spectrum_on_the_candidate_grid() -> None:
    true = PronySeries(1.0, (2.0, 0.5), (1e-3, 1e-1))
    w = np.logspace(0, 4, 30)
    g1, g2 = true.dynamic_moduli(w)
    fit = fit_prony(w, g1, g2, times=np.logspace(-4, 0, 9))
    assert fit.rms_relative_error < 1e-8
    assert fit.series.beta0 == pytest.approx(1.0, rel=1e-6)
    assert fit.series.times == pytest.approx((1e-3, 1e-1))
    assert fit.series.betas == pytest.approx((2.0, 0.5), rel=1e-6)


def test_nnls_fit_of_tensile_data_off_grid_reproduces_the_moduli() -> None:
    true = PronySeries(0.5, (1.0, 1.0, 0.3), (3e-4, 2e-2, 0.7))
    w = np.logspace(-1, 4, 40)
    g1, g2 = true.dynamic_moduli(w)
    fit = fit_prony(w, 3 * g1, 3 * g2, modulus="tensile")
    f1, f2 = fit.series.dynamic_moduli(w)
    assert fit.rms_relative_error < 0.02
    np.testing.assert_allclose(f1, g1, rtol=0.03)
    np.testing.assert_allclose(np.hypot(f1, f2), np.hypot(g1, g2), rtol=0.02)
    assert all(b > 0 for b in fit.series.betas)
    with pytest.raises(InputError):
        fit_prony(w, g1, -g2)


def test_shore_a_hardness_to_modulus_is_gents_monotone_relation() -> None:
    s = np.array([30.0, 50.0, 70.0, 90.0])
    e = shore_a_to_modulus(s)
    assert np.all(np.diff(e) > 0)
    assert 1.5 < e[1] < 4.0  # a 50 Shore A rubber is a few MPa
    assert shore_a_to_modulus(99.9) > 100 * e[1]  # diverges at S = 100
    for bad in (0.0, 100.0, float("nan")):
        with pytest.raises(InputError):
            shore_a_to_modulus(bad)


def test_spectrum_plot_is_written(tmp_path: Path) -> None:
    true = PronySeries(1.0, (2.0, 0.5), (1e-3, 1e-1))
    w = np.logspace(0, 4, 12)
    fit = fit_prony(w, *true.dynamic_moduli(w))
    out = tmp_path / "spectrum.png"
    fig = plot_spectrum(fit, path=out)
    assert out.stat().st_size > 1000 and len(fig.axes) == 2


def test_mooney_rivlin_and_elasticity_number_helpers() -> None:
    mr = PronySeries.mooney_rivlin(0.3, 0.1)
    assert (mr.beta0, mr.n_modes) == (pytest.approx(0.8), 0)
    with pytest.raises(InputError):
        PronySeries.mooney_rivlin(0.1, -0.2)
    s = PronySeries(0.7e6, (0.3e6,), (1e-3,))
    assert s.elasticity_number(0.1, 2.0, 0.1) == pytest.approx(0.1 * 2.0 / (1e6 * 0.1))
    with pytest.raises(InputError):
        s.elasticity_number(0.0, 1.0, 1.0)
