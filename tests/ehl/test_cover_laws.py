"""The coupled nip with a pluggable cover law (``law=``): Mooney-Rivlin and neo-Hookean."""

from __future__ import annotations

import json

import numpy as np
import pytest

from rollnip import InputError
from rollnip.cover import Christensen, MooneyRivlin, NeoHookean, PronySeries
from rollnip.ehl import (
    CoupledNipProblem,
    make_law,
    nip_mesh_spec,
    resume_nip,
    solve_nip,
    trace_parameter,
)

from .test_coupled import _fd_check

ES = 1e-4
MR = MooneyRivlin(0.3, 0.2)  # stress scale 2 (c10 + c01) = 1: the same Es as below


@pytest.fixture(scope="module")
def mooney_rivlin():
    """The paper's base case (H0/R = -2e-3, Es = 1e-4, L/R = 0.05) with a Mooney-Rivlin cover."""
    return solve_nip(-2e-3, ES, thickness=0.05, mesh="coarse", law=MR)


@pytest.fixture(scope="module")
def neo_hookean():
    return solve_nip(-2e-3, ES, thickness=0.05, mesh="coarse", law=NeoHookean(1.0))


def test_a_mooney_rivlin_cover_solves_the_base_case_through_the_library(mooney_rivlin,
                                                                        neo_hookean):
    r = mooney_rivlin
    assert r.converged and r.h0 == -2e-3 and r.cover == "elastic"
    assert r.law == MR and r.material is None and r.max_strain > 0.25
    s = r.summary()
    assert s["law"] == {"name": "mooney-rivlin", "c10": 0.3, "c01": 0.2}
    assert s["ratio"] is None and s["de"] is None
    json.dumps(s, allow_nan=False)
    # plane strain: the neo-Hookean cover of the same shear modulus 2 (c10 + c01), up to
    # MR's volumetric energy c01 (J^2 - 1) on the discrete (mean-per-element) constraint
    # (measured 5.8e-5 in q* on the coarse mesh; it falls with the mesh, tests/cover)
    assert abs(r.q_star / neo_hookean.q_star - 1) < 2e-4, (r.q_star, neo_hookean.q_star)
    assert abs(r.q_star / neo_hookean.q_star - 1) > 1e-7  # a different law, not an alias
    assert abs(r.p_max / neo_hookean.p_max - 1) < 1e-4  # measured 1e-5
    # locally the most at the exit constriction (x = 0.11, measured 0.9% of p_max)
    assert np.allclose(r.pressure, neo_hookean.pressure, rtol=0, atol=2e-2 * r.p_max)


def test_neo_hookean_law_is_christensens_law_at_ratio_zero(neo_hookean):
    chr0 = solve_nip(-2e-3, ES, ratio=0.0, thickness=0.05, mesh="coarse")
    assert abs(neo_hookean.q_star / chr0.q_star - 1) < 1e-10  # general vs fast Jacobian
    assert np.allclose(neo_hookean.surface_normal_displacement,
                       chr0.surface_normal_displacement, rtol=0, atol=1e-9)


def test_mooney_rivlin_without_c01_is_the_neo_hookean_nip_and_mu_only_sets_the_scale():
    a = solve_nip(2e-3, ES, mesh="coarse", law=MooneyRivlin(0.5, 0.0))
    b = solve_nip(2e-3, ES, mesh="coarse", law=NeoHookean(3.0))  # taken in its own scale
    assert b.law == NeoHookean(1.0)
    assert abs(a.q_star / b.q_star - 1) < 1e-13
    assert np.allclose(a.state, b.state, rtol=0, atol=1e-12 * np.abs(b.state).max())


def test_coupled_jacobian_with_a_mooney_rivlin_cover_matches_central_differences(mooney_rivlin):
    problem = mooney_rivlin.problem
    err_y, err_h = _fd_check(problem, mooney_rivlin.state, mooney_rivlin.h0)
    assert err_y < 1e-6 and err_h < 1e-5, (err_y, err_h)
    # a perturbed state with inertia and S != 1, and the one-pass pattern: no
    # upstream columns for a law without history
    small = CoupledNipProblem(nip_mesh_spec((12, 2, 2)), 0.05, MR, 3e-4, re=5.0,
                              speed_ratio=0.7)
    y = small.initial_state() + 1e-4 * np.random.default_rng(3).standard_normal(small.n)
    err_y, err_h = _fd_check(small, y, 1e-3)
    assert err_y < 1e-6 and err_h < 1e-5, (err_y, err_h)
    r1, J1 = small.residual_and_jacobian(y, 1e-3)
    r2, J2 = small.residual_and_jacobian_blocks(y, 1e-3)
    assert np.array_equal(r1, r2) and abs(J1 - J2).max() <= 1e-13 * abs(J2).max()


def test_a_stored_mooney_rivlin_state_resumes_and_writes_the_cover_fields(mooney_rivlin,
                                                                         tmp_path):
    r = resume_nip(mooney_rivlin.state, -2e-3, ES, mesh="coarse", law=MR)
    assert r is not None and r.newton_iterations <= 1
    assert abs(r.q_star / mooney_rivlin.q_star - 1) < 1e-12
    meshio = pytest.importorskip("meshio")
    _, f_c = r.write_vtu(str(tmp_path / "mr"))
    cells = meshio.read(f_c).cell_data
    assert sorted(cells) == ["cauchy_stress", "green_lagrange_strain", "solid_pressure"]
    s = cells["cauchy_stress"][0].reshape(-1, 3, 3)
    assert np.allclose(s, np.swapaxes(s, -1, -2), atol=1e-14)


def test_law_arguments_are_validated():
    with pytest.raises(InputError) as info:
        make_law("elastic", 0.0, 1e-2, law=MR)  # a law and Christensen's De
    assert info.value.parameter == "law"
    with pytest.raises(InputError) as info:
        make_law("elastic", 0.3, law=MR)  # ... or its ratio
    assert info.value.parameter == "law"
    with pytest.raises(InputError) as info:
        make_law("viscoelastic", law=NeoHookean(1.0))  # a hyperelastic law does not relax
    assert info.value.parameter == "cover"
    law = make_law("viscoelastic", law=PronySeries.from_ratio(0.3, 1e-2))
    assert law == Christensen(PronySeries.from_ratio(0.3, 1e-2))
    assert make_law("viscoelastic", 0.3, 1e-2) == law  # the default: from ratio and De


def test_parameter_traces_in_ratio_or_de_need_christensens_law(mooney_rivlin):
    for group in ("ratio", "de"):
        with pytest.raises(InputError, match="Christensen"):
            trace_parameter(mooney_rivlin, group, [0.1])
