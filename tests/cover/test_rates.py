"""Convergence rates of the cover (rollnip.cover) as a table: discretisation, family, rates.

Rows: the exact history update along a path (second order in the step), Christensen's
law approaching its elastic limit (first order in 1/De), the rolling cover's surface
displacement under mesh refinement, the discrete Mooney-Rivlin / neo-Hookean difference
(plane strain: the same cover where det F = 1), the viscoelastic asymmetry vanishing
in both Deborah limits, and the annulus approaching the flat layer (first order in
L/R). Add a case as one more row.
"""

from __future__ import annotations

import math
from functools import partial

import jax.numpy as jnp
import numpy as np
import pytest
from fem._rates import ANY, Rate, check_rate

from rollnip.cover import (
    MooneyRivlin,
    NeoHookean,
    PronySeries,
    christensen_stress,
    cover_mesh,
    elastic_stress,
    green_strain,
    history_along_path,
    solve_rolling_cover,
)

from .test_christensen import _strain_path
from .test_rolling import ELASTIC, _asymmetry, _gauss


def history_errors(dt: np.ndarray, lam: float = 0.4, T: float = 3.0) -> dict[str, np.ndarray]:
    """Max error of the history of ``lam H' + H = sin t`` (H(0) = 0) marched with step dt."""
    def exact(t: np.ndarray) -> np.ndarray:
        return (np.sin(t) - lam * np.cos(t) + lam * np.exp(-t / lam)) / (1 + lam**2)

    errs = []
    for n in np.rint(T / dt).astype(int):
        t = np.linspace(0, T, n + 1)[1:]
        E = np.zeros((n, 2, 2))
        E[:, 0, 1] = E[:, 1, 0] = np.sin(t)
        H = history_along_path(E, np.full(n, T / n), np.array([lam]))
        errs.append(np.max(np.abs(np.asarray(H)[:, 0, 0, 1] - exact(t))))
    return {"history": np.array(errs)}


def elastic_limit_errors(inverse_de: np.ndarray) -> dict[str, np.ndarray]:
    """Max |sigma(De) - sigma(De = inf)| along a strain path (beta0 0.6, beta1 0.4)."""
    F, dt = _strain_path(40)
    E = green_strain(F)
    beta0, betas = 0.6, np.array([0.4])
    pi = np.random.default_rng(1).standard_normal(40)
    ref = elastic_stress(F, pi, beta0, betas)
    errs = []
    for lam in 1.0 / inverse_de:
        s = christensen_stress(F, pi, history_along_path(E, dt, np.array([lam])), beta0, betas)
        errs.append(float(jnp.max(jnp.abs(s - ref))))
    return {"stress": np.array(errs)}


def surface_displacement_differences(h: np.ndarray) -> dict[str, np.ndarray]:
    """Max difference of the surface normal displacement between successive meshes
    (8 k x k elements, k = 1/h and one more level), at the coarse nodes, over its max."""
    load = _gauss(0.05, 0.1)
    mat = PronySeries.from_ratio(0.3, 0.2)
    ks = [int(round(1 / s)) for s in h] + [int(round(2 / h[-1]))]
    sols = []
    for k in ks:
        res = solve_rolling_cover(cover_mesh(0.05, 8 * k, k, extent=0.4), mat, load)
        assert res.converged
        sols.append(res.surface_normal_displacement[::k])
    scale = np.abs(sols[-1]).max()
    return {"surface displacement": np.array([np.abs(a - b).max() for a, b in
                                              zip(sols[:-1], sols[1:], strict=True)]) / scale}


def mooney_rivlin_differences(h: np.ndarray) -> dict[str, np.ndarray]:
    """max |w_MR(0.3, 0.2) - w_NH(1)| / max |w_NH| on 8 k x k elements (k = 1/h), 0.5% strain.

    MR's energy is NH's (mu = 2 (c10 + c01)) plus the purely volumetric c01 (J^2 - 1);
    the discrete incompressibility holds in the mean per element, so the term acts on
    the pointwise J - 1: a discretisation error (measured 2.5e-2, 6.5e-3, 1.1e-3).
    """
    load = _gauss(0.05, 0.1)
    out = []
    for k in (int(round(1 / s)) for s in h):
        mesh = cover_mesh(0.05, 8 * k, k, extent=0.4)
        w = solve_rolling_cover(mesh, NeoHookean(1.0), load).surface_normal_displacement
        mr = solve_rolling_cover(mesh, MooneyRivlin(0.3, 0.2), load)
        assert mr.converged
        out.append(np.abs(mr.surface_normal_displacement - w).max() / np.abs(w).max())
    return {"MR - NH": np.array(out)}


def asymmetry_in_the_limit(parameters: np.ndarray, large_de: bool) -> dict[str, np.ndarray]:
    """Antisymmetric part of the surface displacement (ratio 0.5) at De or 1/De = parameters."""
    mesh = cover_mesh(0.05, 30, 2, extent=0.5, nip_length=0.15)
    out = []
    for p in parameters:
        res = solve_rolling_cover(mesh, PronySeries.from_ratio(0.5, 1 / p if large_de else p),
                                  _gauss(0.02, 0.08))
        assert res.converged
        out.append(_asymmetry(res)[0])
    return {"asymmetry": np.array(out)}


def curvature_effect(thickness: np.ndarray) -> dict[str, np.ndarray]:
    """max |w_annulus - w_strip| / max |w_strip| of a short-wave load (width L), per L/R."""
    diffs = []
    for L in thickness:
        w = {}
        for geo in ("strip", "annulus"):
            mesh = cover_mesh(L, 80, 4, extent=10 * L, nip_length=2 * L, geometry=geo)
            w[geo] = solve_rolling_cover(mesh, ELASTIC, _gauss(1e-4 * L / 0.05, L))
        ws, wa = w["strip"].surface_normal_displacement, w["annulus"].surface_normal_displacement
        diffs.append(np.abs(wa - ws).max() / np.abs(ws).max())
    return {"curvature": np.array(diffs)}


def _below_6_percent_at_the_thickest(out: dict[str, np.ndarray]) -> None:
    assert out["curvature"][0] < 0.06  # measured 3.8% at L/R = 0.05


#: a ratio of 100 +- 5% over two decades
_TWO_DECADES = (math.log(95) / math.log(100), math.log(105) / math.log(100))

RATES = [
    Rate("history update, smooth strain, step dt", history_errors,
         tuple(3.0 / n for n in (10, 20, 40, 80, 160)), {"history": (1.9, 2.1)}),
    # error at De = 1e3 is 8-12x that at 1e4
    Rate("Christensen to its elastic limit, 1/De", elastic_limit_errors, (1e-3, 1e-4),
         {"stress": (math.log10(8.0), math.log10(12.0))}),
    # Q2 displacement, P1-disc pressure, second-order history march: the O(h^2) terms
    Rate("rolling cover, surface displacement, 8k x k elements", surface_displacement_differences,
         (1.0, 0.5, 0.25), {"surface displacement": (1.8, ANY)},
         finest={"surface displacement": 0.01}),
    Rate("Mooney-Rivlin against neo-Hookean, 8k x k elements", mooney_rivlin_differences,
         (1.0, 0.5, 0.25), {"MR - NH": (1.8, ANY)}, finest={"MR - NH": 2e-3}),
    # the viscoelastic asymmetry vanishes like De (relaxed) and like 1/De (elastic)
    Rate("viscoelastic asymmetry, De -> 0", partial(asymmetry_in_the_limit, large_de=False),
         (1e-5, 1e-7), {"asymmetry": _TWO_DECADES}),
    Rate("viscoelastic asymmetry, De -> inf", partial(asymmetry_in_the_limit, large_de=True),
         (1e-5, 1e-7), {"asymmetry": _TWO_DECADES}),
    # curvature changes a short-wave response at first order in L/R
    Rate("annulus against the flat layer, L/R", curvature_effect, (0.05, 0.025),
         {"curvature": (math.log2(1.6), math.log2(2.4))}, check=_below_6_percent_at_the_thickest,
         slow=True),
]


@pytest.mark.parametrize("row", [r.param() for r in RATES])
def test_convergence_rate(row: Rate) -> None:
    check_rate(row)
