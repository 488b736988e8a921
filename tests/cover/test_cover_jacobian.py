"""The structured element residual-and-Jacobian of the rolling cover against ``jacfwd``."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rollnip.cover import CoverMesh, PronySeries, RollingCoverProblem, cover_mesh
from rollnip.cover import _rolling as rolling

TWO_MODES = PronySeries(0.5, (0.3, 0.2), (0.05, 0.4))
MATERIALS = {
    "one mode": PronySeries.from_ratio(0.3, 0.02),
    "two modes": TWO_MODES,
    "elastic (De = inf)": PronySeries(0.6, (0.4,), (np.inf,)),
    "relaxed (De = 0), two modes": PronySeries(0.5, (0.3, 0.2), (0.0, 0.0)),
    "neo-Hookean (no modes)": PronySeries(1.0),
}


def _pressure(s: np.ndarray) -> np.ndarray:
    return 0.3 * np.exp(-((s / 0.1) ** 2))


def _shear(s: np.ndarray) -> np.ndarray:
    return 0.1 * np.cos(3 * s)


def _distorted(mesh: CoverMesh, amount: float) -> CoverMesh:
    """Every node moved by up to ``amount`` of the smallest node spacing (fixed draw)."""
    ds = np.min(np.diff(mesh.stations))
    dr = np.min(np.diff(mesh.radii))
    shift = np.random.default_rng(3).uniform(-1, 1, mesh.nodes.shape)
    nodes = mesh.nodes + amount * shift * [ds, dr]
    return dataclasses.replace(mesh, nodes=nodes)


def _problem(geometry: str, material: PronySeries, distort: float = 0.0
             ) -> RollingCoverProblem:
    mesh = cover_mesh(0.1, 5, 3, extent=0.3, nip_length=0.1, geometry=geometry,
                      radial_ratio=0.7)
    if distort:
        mesh = _distorted(mesh, distort)
    prob = RollingCoverProblem(mesh, material, _pressure, _shear)
    prob.load = 0.7
    return prob


def _random_state(prob: RollingCoverProblem, amplitude: float, seed: int = 7) -> np.ndarray:
    """Displacements ~ amplitude L, pi ~ beta0 + O(0.3), histories ~ the strains.

    Random nodal values on the graded test mesh: amplitude 1e-2 gives principal
    strains ~7% (median element), up to ~40%.
    """
    rng = np.random.default_rng(seed)
    x = prob.initial_guess()
    free = np.flatnonzero(~prob.dofmap.is_prescribed)  # the supports keep their values
    is_u = np.zeros(prob.n, dtype=bool)
    is_u[free[free < prob.n_u]] = True
    is_p = np.zeros(prob.n, dtype=bool)
    is_p[prob.n_u: prob.n_u + prob.n_p] = True
    is_h = np.zeros(prob.n, dtype=bool)
    is_h[prob.n_u + prob.n_p:] = True
    strain = amplitude * prob.mesh.n_r  # displacement over the element thickness
    x[is_u] = amplitude * prob.mesh.thickness * rng.standard_normal(int(is_u.sum()))
    x[is_p] += 0.3 * rng.standard_normal(int(is_p.sum()))
    x[is_h] = strain * rng.standard_normal(int(is_h.sum()))
    return x


def _element_arrays(prob: RollingCoverProblem, x: np.ndarray, ad: bool
                    ) -> tuple[np.ndarray, np.ndarray]:
    kernel = rolling._KERNEL
    f = kernel.residual_and_jacobian_ad if ad else kernel.residual_and_jacobian
    return f(x, prob._jdofs, prob._data, prob.params())


def _assert_equal_to_jacfwd(prob: RollingCoverProblem, x: np.ndarray) -> np.ndarray:
    r1, k1 = _element_arrays(prob, x, ad=False)
    r2, k2 = _element_arrays(prob, x, ad=True)
    r0 = rolling._KERNEL.residual(x, prob._jdofs, prob._data,
                                  params=prob.params())
    K = prob.n_modes
    assert k1.shape == (prob.mesh.n_elements, 21 + 9 * K, 39 + 18 * K)
    np.testing.assert_allclose(r1, r0, rtol=1e-13, atol=1e-13 * np.abs(r0).max())
    np.testing.assert_allclose(r2, r0, rtol=1e-13, atol=1e-13 * np.abs(r0).max())
    err = np.abs(k1 - k2).max() / np.abs(k2).max()
    assert err < 1e-12, err
    np.testing.assert_allclose(k1, k2, rtol=1e-11, atol=1e-13 * np.abs(k2).max())
    return k2


@pytest.mark.parametrize("geometry", ["annulus", "strip"])
@pytest.mark.parametrize("name", list(MATERIALS))
def test_structured_element_jacobian_equals_jacfwd_with_surface_loads(geometry: str,
                                                                      name: str) -> None:
    prob = _problem(geometry, MATERIALS[name])
    x = _random_state(prob, 1e-2)
    k = _assert_equal_to_jacfwd(prob, x)
    # the comparison covers every block: entry elements (first column) and the others,
    # whose momentum rows depend on the upstream displacements and histories
    entry = prob.entry > 0
    assert entry.any() and (~entry).any()
    o = 21 + 9 * prob.n_modes
    se = prob.mesh.surface_elements
    assert np.abs(prob.p_edge[se]).max() > 0 and np.abs(prob.t_edge[se]).max() > 0
    times = np.array(prob.material.times)
    if times.size == 0:  # no history unknowns at all
        assert k.shape[2] == 39
        return
    k_uup = np.abs(k[~entry][:, :18, o:o + 18]).max() / np.abs(k).max()
    k_hup = np.abs(k[~entry][:, :18, o + 18:]).max() / np.abs(k).max()
    if np.all(times == 0):  # relaxed: H = E, no memory of the upstream element
        assert k_uup == 0.0 and k_hup == 0.0
    elif np.all(np.isinf(times)):  # frozen history: only Hup acts (a = 1, w - a = 0)
        assert k_uup == 0.0 and k_hup > 1e-3
    else:
        assert k_uup > 1e-6 and k_hup > 1e-6


@pytest.mark.parametrize("geometry", ["annulus", "strip"])
def test_structured_element_jacobian_equals_jacfwd_at_large_strain_on_a_distorted_mesh(
        geometry: str) -> None:
    prob = _problem(geometry, TWO_MODES, distort=0.2)
    x = _random_state(prob, 0.015)  # principal strains ~10% (median element), up to ~85%
    assert prob.admissible(x)
    _assert_equal_to_jacfwd(prob, x)


def test_entry_elements_do_not_depend_on_their_upstream_columns() -> None:
    # an entry element's "upstream" is itself (relaxed, undeformed entry state):
    # its upstream columns must be exactly zero, or they would double its own dofs
    prob = _problem("annulus", TWO_MODES)
    x = _random_state(prob, 1e-2)
    _, k = _element_arrays(prob, x, ad=False)
    entry = prob.entry > 0
    o = 21 + 9 * prob.n_modes
    assert np.all(k[entry][:, :, o:] == 0.0)
    assert np.abs(k[~entry][:, :, o:]).max() > 0


def test_elastic_cover_without_load_has_a_symmetric_saddle_point_jacobian() -> None:
    # De = inf: the history is frozen (H = Hup), P derives from a potential for
    # fixed H, so the momentum-displacement block is symmetric at any state (the
    # follower pressure would break it: no load here) and K_up = K_pu^T
    prob = RollingCoverProblem(cover_mesh(0.1, 4, 2, extent=0.3), MATERIALS["elastic (De = inf)"])
    _, k = _element_arrays(prob, _random_state(prob, 0.05), ad=False)
    kuu = k[:, :18, :18]
    assert np.abs(kuu - np.swapaxes(kuu, 1, 2)).max() < 1e-13 * np.abs(kuu).max()
    np.testing.assert_allclose(k[:, :18, 18:21], np.swapaxes(k[:, 18:21, :18], 1, 2),
                               atol=1e-14 * np.abs(kuu).max())
