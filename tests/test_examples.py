"""The examples compute at import; their numbers are checked here."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def load(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_viscoelastic_example_runs_between_its_elastic_limits():
    ex = load("viscoelastic_cover_vs_de")
    assert len(ex.q_star) == len(ex.DE)
    assert np.all(np.diff(ex.q_star) < 0)  # q* falls as De grows
    # the ends approach the two elastic limits
    assert abs(ex.q_star[0] / ex.q_relaxed - 1) < 5e-3
    assert abs(ex.q_star[-1] / ex.q_elastic - 1) < 5e-3


def test_dma_fit_example_recovers_the_rubber_and_solves_the_2d_nip():
    ex = load("fit_dma")
    # the fitted spectrum reproduces the noisy data to about the noise (2%)
    assert ex.fit.rms_relative_error < 0.03
    # and the rubber's relaxed and instantaneous shear moduli within a few per cent
    assert abs(ex.fit.series.beta0 / ex.TRUE.beta0 - 1) < 0.05
    g0_fit = ex.fit.series.instantaneous_shear_modulus
    assert abs(g0_fit / ex.TRUE.instantaneous_shear_modulus - 1) < 0.05
    assert ex.result.converged and ex.result.model == "fem"
    assert abs(sum(ex.modes.betas) + ex.modes.beta0 - 1) < 1e-12


def test_shipped_toml_files_are_valid_cases_and_studies():
    import rollnip
    from rollnip._case import read_case_file, read_modes

    si = rollnip.Case.from_toml(EXAMPLES / "case_si.toml")
    assert si.model == "fem" and si.dimensional is not None
    lub = rollnip.Case.from_toml(EXAMPLES / "case_lubrication_si.toml")
    assert lub.model == "lubrication" and lub.cover == "sls"
    assert read_modes(EXAMPLES / "spectrum.toml").n_modes == 2
    assert set(read_case_file(EXAMPLES / "study.toml")["grid"]) == {"h0", "es"}


def test_demo_runs_the_2d_model_prints_q_star_and_writes_the_plot(tmp_path: Path):
    from rollnip._demo import run_demo

    lines: list[str] = []
    results = run_demo(tmp_path, echo=lines.append, mesh="coarse")
    assert any("q* = " in line for line in lines)
    assert any("2D" in line for line in lines)
    assert (tmp_path / "pressure_gap.png").stat().st_size > 1000
    assert (tmp_path / "nip_cover.vtu").exists() and (tmp_path / "nip_liquid.vtu").exists()
    assert results["fem"].converged and results["fem"].q_star > 0
    q = results["sls"].q_star
    assert results["spring, De -> inf"].q_star < q < results["spring, De -> 0"].q_star


def test_lubrication_demo_without_the_fem_extra(tmp_path: Path):
    from rollnip._demo import _run_lubrication_demo

    lines: list[str] = []
    results = _run_lubrication_demo(tmp_path, lines.append)
    assert any("q* = " in line for line in lines)
    assert (tmp_path / "pressure_gap.png").stat().st_size > 1000
    q = results["sls"].q_star
    assert results["spring, De -> inf"].q_star < q < results["spring, De -> 0"].q_star
