"""The command line: JSON output, TOML cases, sweeps, and one-line errors with exit code 2."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import run

import rollnip
from rollnip import NipParameters, solve_lubrication


def test_solve_json_has_the_documented_keys_and_matches_the_library(capsys):
    code, out, _ = run(["solve", "--model", "lubrication", "--cover", "sls", "--h0", "-2e-3",
                        "--es", "1e-4", "--ratio", "0.3", "--de", "1e-2", "--thickness", "0.05",
                        "--speed-ratio", "1", "--extent", "0.25", "--json"], capsys)
    assert code == 0
    data = json.loads(out)
    for key in ("q_star", "load", "p_max", "x_p_max", "h_min", "h0", "converged",
                "newton_iterations"):
        assert key in data
    assert data["converged"] is True
    assert data["q_star"] == pytest.approx(solve_lubrication(NipParameters(), "sls").q_star)


def test_solve_with_prescribed_load_returns_that_load(capsys):
    code, out, _ = run(["solve", "--cover", "spring", "--load", "80", "--json"], capsys)
    assert code == 0
    assert json.loads(out)["load"] == pytest.approx(80.0, rel=1e-8)


def test_solve_reads_a_toml_case_and_flags_override_it(tmp_path: Path, capsys):
    case = tmp_path / "case.toml"
    case.write_text('[model]\nname = "lubrication"\ncover = "rigid"\n'
                    "[groups]\nh0 = 1e-3\nextent = 0.2\n[numerics]\nn_cells = 200\n")
    code, out, _ = run(["solve", str(case), "--json"], capsys)
    assert code == 0
    a = json.loads(out)
    assert a["h0"] == 1e-3 and a["n_cells"] == 200
    code, out, _ = run(["solve", str(case), "--h0", "2e-3", "--json"], capsys)
    assert json.loads(out)["h0"] == 2e-3


def test_dimensional_case_prints_both_si_inputs_and_groups(tmp_path: Path, capsys):
    case = tmp_path / "dim.toml"
    case.write_text('[model]\ncover = "spring"\n[dimensional]\nviscosity = 0.05\nspeed_b = 1.0\n'
                    "radius_b = 0.1\ngap = -2e-4\ncover_thickness = 0.005\n"
                    "spring_stiffness = 5e9\n")
    code, out, _ = run(["solve", str(case)], capsys)
    assert code == 0, out
    assert "inputs (SI):" in out and "groups:" in out
    # Es = mu V / (K R^2) = 0.05 / (5e9 * 0.01) = 1e-9; H0/R = -1e-4 / 0.1
    assert "1e-09" in out and "-0.001" in out


def test_solve_writes_results_and_resolved_inputs(tmp_path: Path, capsys):
    code, _, _ = run(["solve", "--cover", "sls", "--out", str(tmp_path / "r")], capsys)
    assert code == 0
    inputs = json.loads((tmp_path / "r" / "inputs.json").read_text())
    assert inputs["rollnip_version"] and inputs["groups"]["h0"] == -2e-3
    assert inputs["linear_solver"] in ("pardiso", "superlu")
    # the numerics in force, defaults included (none was given)
    assert inputs["numerics"]["n_cells"] == 400 and inputs["numerics"]["outlet"] == "submerged"
    assert (tmp_path / "r" / "pressure_gap.png").stat().st_size > 1000
    assert json.loads((tmp_path / "r" / "result.json").read_text())["converged"]


def test_sweep_writes_csv_netcdf_and_plot(tmp_path: Path, capsys):
    out = tmp_path / "study"
    code, stdout, err = run(["sweep", "--cover", "sls", "--h0", "4e-3:-4e-3:9", "--out",
                             str(out), "--no-progress"], capsys)
    assert code == 0, stdout
    with (out / "sweep.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 9
    h0 = np.array([float(r["h0"]) for r in rows])
    q = np.array([float(r["q_star"]) for r in rows])
    np.testing.assert_allclose(h0, np.linspace(4e-3, -4e-3, 9))
    assert np.all(np.diff(q) < 0)  # q* falls as the rolls are pressed together
    # the pressure the synthetic inlet cuts off, per point, as `solve` reports it
    share = np.array([float(r["inlet_pressure_share"]) for r in rows])
    one = rollnip.solve(rollnip.Case(cover="sls", h0=float(h0[-1])))
    assert share[-1] == pytest.approx(one.inlet_pressure_share, rel=1e-9) and share.max() > 0.01
    # ... and the sweep's note names the point with the largest share
    k = int(np.argmax(share))
    assert f"note: at point {k} (h0 = {h0[k]:g}), the largest share" in err
    assert f"{share[k]:.1%} of p_max" in err
    from scipy.io import netcdf_file

    with netcdf_file(out / "sweep.nc", "r", mmap=False) as nc:
        np.testing.assert_allclose(nc.variables["q_star"][:], q)
    assert (out / "q_star.png").stat().st_size > 1000
    inputs = json.loads((out / "inputs.json").read_text())
    assert inputs["grid"]["h0"][0] == 4e-3 and inputs["numerics"]["n_cells"] == 400


def test_sweep_csv_leaves_the_groups_a_cover_does_not_use_empty(tmp_path: Path, capsys):
    out = tmp_path / "rigid"
    code, stdout, _ = run(["sweep", "--cover", "rigid", "--h0", "4e-3:1e-3:4", "--out",
                           str(out), "--no-progress"], capsys)
    assert code == 0, stdout
    with (out / "sweep.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 4
    for name in ("es", "ratio", "de", "thickness", "re"):  # no cover, no inertia here
        assert {r[name] for r in rows} == {""}, name
    assert {float(r["extent"]) for r in rows} == {0.25}  # the groups it uses are there
    np.testing.assert_allclose([float(r["h0"]) for r in rows], [4e-3, 3e-3, 2e-3, 1e-3])
    # a group swept although it has no effect (a note says so) keeps its grid values
    code, _, err = run(["sweep", "--cover", "rigid", "--h0", "4e-3:3e-3:2", "--de",
                        "1e-3,1e-2", "--out", str(tmp_path / "de"), "--no-progress"], capsys)
    assert code == 0 and "de has no effect" in err
    with (tmp_path / "de" / "sweep.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert {float(r["de"]) for r in rows} == {1e-3, 1e-2} and {r["es"] for r in rows} == {""}
    # Ca: empty in a submerged nip, given (and no note) with the film-split outlet
    assert {r["ca"] for r in rows} == {""}
    code, _, err = run(["sweep", "--cover", "sls", "--h0", "4e-3:3e-3:2", "--outlet",
                        "film-split", "--ca", "1", "--extent", "0.5", "--out",
                        str(tmp_path / "ca"), "--no-progress"], capsys)
    assert code == 0 and "no effect" not in err, err
    with (tmp_path / "ca" / "sweep.csv").open() as fh:
        assert {float(r["ca"]) for r in csv.DictReader(fh)} == {1.0}


def test_sweep_over_a_grid_of_two_groups(tmp_path: Path, capsys):
    out = tmp_path / "grid"
    code, _, _ = run(["sweep", "--cover", "sls", "--h0", "1e-3:-1e-3:3", "--de", "1e-3,1e-1",
                      "--out", str(out), "--no-progress"], capsys)
    assert code == 0
    with (out / "sweep.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 6
    assert {float(r["de"]) for r in rows} == {1e-3, 1e-1}


def test_failing_sweep_keeps_every_point_it_finished(tmp_path: Path, capsys):
    out = tmp_path / "fails"
    # the thin-layer cover at a large Es_G has no solution beyond small gaps
    code, summary, err = run(["sweep", "--cover", "thin-layer", "--es", "1e-6", "--h0",
                              "5e-3:1e-4:25", "--out", str(out), "--no-progress"], capsys)
    assert code == 2
    # one error line, last (after the notes on what was stored: here the inlet's share)
    lines = err.splitlines()
    assert lines[-1].startswith("rollnip: error: ") and err.count("rollnip: error") == 1
    assert all(line.startswith("rollnip: note: ") for line in lines[:-1])
    assert "failed (each point stored in" in lines[-1]
    with (out / "sweep.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 25
    done = [r for r in rows if r["status"] == "done"]
    assert 0 < len(done) < 25
    # the summary counts the solved and the failed points apart
    assert (f"{len(done)} of 25 points done ({len(done)} solved now, {25 - len(done)} "
            "failed now, 0 already stored)") in summary
    assert all(float(r["converged"]) == 1.0 for r in done)
    assert all(r["reason"] for r in rows if r["status"] == "failed")


@pytest.mark.parametrize("args, parameter", [
    (["solve", "--es", "-1e-4"], "es"),
    (["solve", "--ratio", "1.2"], "ratio"),
    (["solve", "--de", "0"], "de"),
    (["solve", "--thickness", "0"], "thickness"),
    (["solve", "--extent", "2"], "extent"),
    (["solve", "--h0", "abc"], "h0"),
    (["solve", "--cover", "sls", "--h0", "-0.03"], "h0"),  # 2 H0 exceeds L/R = 0.05
    (["solve", "--cover", "rigid", "--h0", "-1e-3"], "h0"),
    (["solve", "--model", "fem", "--cover", "elastic", "--h0", "-0.03"], "h0"),
    (["solve", "--cover", "elastic"], "cover"),
    (["solve", "--h0", "1e-3,2e-3"], "h0"),
    (["sweep", "--h0", "1:2", "--out", "x"], "h0"),
])
def test_bad_input_ends_with_one_line_naming_the_parameter_and_exit_code_2(args, parameter,
                                                                         capsys):
    code, out, err = run(args, capsys)
    assert code == 2
    assert out == ""
    assert err.count("\n") == 1, err
    assert err.startswith(f"rollnip: error: {parameter}:"), err


def test_a_word_for_one_value_is_asked_for_a_number_and_a_study_offers_its_ranges(capsys):
    err = run(["solve", "--h0", "abc"], capsys)[2]
    assert err == "rollnip: error: h0: give a number; got 'abc'\n"
    code, _, err = run(["sweep", "--h0", "abc", "--out", "x"], capsys)
    assert code == 2 and "a range START:STOP:N" in err


@pytest.mark.parametrize("content, fragment", [
    ("[groups\nh0 = 1", "not valid TOML"),
    ("[groups]\nh00 = 1e-3\n", "groups.h00"),
    ("[mystery]\n", "unknown section"),
])
def test_unreadable_toml_case_is_a_one_line_error(tmp_path: Path, capsys, content, fragment):
    case = tmp_path / "bad.toml"
    case.write_text(content)
    code, _, err = run(["solve", str(case)], capsys)
    assert code == 2 and fragment in err and err.count("\n") == 1


def test_missing_case_file_is_a_one_line_error(capsys):
    code, _, err = run(["solve", "/nonexistent/case.toml"], capsys)
    assert code == 2 and "no such file" in err


def test_a_case_that_does_not_converge_is_a_one_line_error(capsys):
    code, _, err = run(["solve", "--cover", "thin-layer", "--es", "1e-4", "--h0", "2e-3"],
                       capsys)
    assert code == 2
    assert err.startswith("rollnip: error: ") and err.count("\n") == 1
    assert "thin-layer" in err and "oscillates from node to node" in err


def test_installed_command_prints_no_traceback():
    proc = subprocess.run([sys.executable, "-m", "rollnip", "solve", "--es", "-1"],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip() == ("rollnip: error: es: the elasticity number must be >= 0 "
                                   "and finite, got -1.0")


def test_fem_rigid_solve_json_matches_lubrication_within_half_a_percent(capsys):
    pytest.importorskip("jax")
    from rollnip import rigid_flow_rate_quadrature

    code, out, _ = run(["solve", "--model", "fem", "--cover", "rigid", "--h0", "1e-3",
                        "--extent", "0.25", "--mesh", "coarse", "--json"], capsys)
    assert code == 0
    data = json.loads(out)
    for key in ("q_star", "load", "p_max", "x_p_max", "h_min", "h0", "converged",
                "newton_iterations"):
        assert key in data
    lub = rigid_flow_rate_quadrature(NipParameters(h0=1e-3, es=0.0, extent=0.25))
    assert abs(data["q_star"] / lub - 1) < 5e-3


def test_fem_with_a_lubrication_cover_is_a_clear_error(capsys):
    code, _, err = run(["solve", "--model", "fem", "--cover", "sls"], capsys)
    assert code == 2 and err.startswith("rollnip: error: cover:")


FEM_BASE = ["solve", "--model", "fem", "--h0", "-2e-3", "--es", "1e-4", "--ratio", "0.3",
            "--thickness", "0.05", "--mesh", "coarse", "--json"]


def test_fem_viscoelastic_base_case_json_and_elastic_limit_ordering(capsys, tmp_path: Path):
    pytest.importorskip("jax")
    code, out, err = run(FEM_BASE + ["--cover", "viscoelastic", "--de", "1e-2", "--out",
                                     str(tmp_path)], capsys)
    assert code == 0, err
    ve = json.loads(out)
    for key in ("q_star", "load", "p_max", "x_p_max", "h_min", "film_min", "nip_width", "h0",
                "converged", "newton_iterations"):
        assert key in ve
    assert ve["converged"] and ve["h0"] == -2e-3
    from rollnip.numerics.linear import default_solver

    # the backend that solved it, beside inputs.json's default (the same here)
    assert ve["linear_solver"] == default_solver()
    for name in ("inputs.json", "result.json", "profile.csv", "nip_liquid.vtu",
                 "nip_cover.vtu", "pressure_gap.png"):
        assert (tmp_path / name).exists(), name
    # the largest deflection, as the demo prints it, is the profile's largest magnitude
    with (tmp_path / "profile.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert ve["max_deflection"] == max(abs(float(r["deflection"])) for r in rows) > 0
    code, out, _ = run(FEM_BASE + ["--cover", "elastic"], capsys)
    el = json.loads(out)
    # a cover that relaxes in the nip lets more liquid through (paper, Fig. 8)
    assert el["q_star"] < ve["q_star"]


def test_fem_prescribed_load_and_a_prony_table(capsys, tmp_path: Path):
    pytest.importorskip("jax")
    modes = tmp_path / "modes.toml"
    modes.write_text("[cover.material]\nbeta0 = 0.7\nbetas = [0.3]\ntimes = [1e-2]\n")
    code, out, err = run(FEM_BASE + ["--cover", "viscoelastic", "--modes", str(modes)], capsys)
    assert code == 0, err
    with_modes = json.loads(out)
    code, out, _ = run(FEM_BASE + ["--cover", "viscoelastic", "--de", "1e-2"], capsys)
    assert json.loads(out)["q_star"] == pytest.approx(with_modes["q_star"], rel=1e-9)
    code, out, err = run(["solve", "--model", "fem", "--cover", "elastic", "--es", "1e-4",
                          "--ratio", "0.3", "--mesh", "coarse", "--h0", "-1e-3", "--load",
                          "1500", "--json"], capsys)
    assert code == 0, err
    assert json.loads(out)["load"] == pytest.approx(1500.0, rel=1e-6)


def test_figures_only_must_name_known_figures_for_either_model(capsys, tmp_path: Path):
    for model, only in (("fem", ""), ("lubrication", ""), ("fem", "fig10"),
                        ("lubrication", "fig6")):
        code, out, err = run(["figures", "--model", model, "--only", only, "--out",
                              str(tmp_path)], capsys)
        assert code == 2 and out == ""
        assert err.count("\n") == 1 and err.startswith("rollnip: error: only: "), err
    assert not list(tmp_path.iterdir())  # refused before any work


@pytest.mark.slow
def test_fem_figures_write_every_png_with_data_progress_and_resolved_inputs(capsys,
                                                                          tmp_path: Path):
    pytest.importorskip("matplotlib")
    code, out, _ = run(["figures", "--model", "fem", "--mesh", "coarse", "--out",
                        str(tmp_path)], capsys)
    assert code == 0
    for name in ("fig5", "fig6", "fig7", "fig8", "fig9", "models"):
        assert (tmp_path / f"{name}.png").stat().st_size > 5000
        assert (tmp_path / f"{name}.csv").exists()
    assert "fig5: Es = 1e-05, 31 gaps" in out and "base case at ratio 0.3" in out
    inputs = json.loads((tmp_path / "inputs.json").read_text())
    assert inputs["base"]["extent"] == 0.3 and inputs["fig5_es"] == [1e-5, 1e-4, 1e-3]


def test_a_refused_sweep_is_one_line_and_a_resume_estimates_only_what_is_left(
        tmp_path: Path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("")
    for extra in (["--out", str(afile)], ["--workers", "0", "--out", str(tmp_path / "w")]):
        code, _, err = run(["sweep", "--cover", "sls", "--h0", "1e-3:2e-3:3", *extra],
                           capsys)
        assert code == 2 and err.count("\n") == 1 and "rollnip: error: " in err, err
    out = str(tmp_path / "s")
    code, _, err = run(["sweep", "--cover", "sls", "--h0", "1e-3:2e-3:3", "--out", out],
                       capsys)
    assert code == 0 and "rollnip: 3 points in 1 branch, about" in err
    code, summary, err = run(["sweep", "--cover", "sls", "--h0", "1e-3:2e-3:3", "--out", out],
                             capsys)
    assert code == 0 and "all stored already: nothing to solve" in err
    assert "(0 solved now, 3 already stored)" in summary


def test_solve_notes_a_meniscus_mesh_that_did_not_settle(capsys, monkeypatch):
    """A 2D film split whose last mesh rebuild still moved the films or the tip by more
    than REMESH_NOTE gets a note on stderr naming the change (measured 6.5e-2 at Es =
    1e-6, H0/R = 0 on the coarse mesh); a settled one gets none."""
    import dataclasses

    from rollnip import _models

    real = _models.solve

    def unsettled(case, **kwargs):
        res = real(case, **kwargs)
        return dataclasses.replace(res, extras={**res.extras, "remesh_change": 6.5e-2})

    args = ["solve", "--cover", "rigid", "--h0", "1e-3", "--outlet", "film-split", "--json"]
    code, _, err = run(args, capsys)
    assert code == 0 and "mesh rebuilt" not in err
    monkeypatch.setattr(_models, "solve", unsettled)
    code, _, err = run(args, capsys)
    assert code == 0 and "note: the mesh rebuilt around the meniscus" in err and "6.5e-02" in err
