"""The rolling viscoelastic roll cover: constitutive laws, materials, rolling FEM.

* :mod:`._christensen`: Christensen's law, its limits (elastic, neo-Hookean),
  Mooney-Rivlin and the exact history update, as pure JAX-traceable functions.
* :mod:`._laws`: the laws the solver takes (:class:`CoverLaw`: pure stress and
  history functions, strain and history in, stress and history out):
  :class:`Christensen`, :class:`NeoHookean`, :class:`MooneyRivlin`, or your own;
  :func:`law_from_name`.
* :mod:`rollnip.materials`: :class:`PronySeries` (from parameters, TOML, or fitted to
  dynamic data by NNLS), Shore A to modulus (Gent 1958), spectrum plot.
* :mod:`._rolling`: the steady rolling cover on its reference sector
  (:func:`cover_mesh`, :class:`RollingCoverProblem`, :func:`solve_rolling_cover`,
  :func:`element_surface_kinematics` for the liquid interface).

Importing this package enables JAX float64 and the persistent compilation
cache (``~/.cache/rollnip/jax``); the package root never imports JAX.
See ``docs/cover.md``.
"""

from __future__ import annotations

from ..materials import (
    PronyFit,
    PronySeries,
    fit_prony,
    plot_spectrum,
    prony_from_toml,
    shore_a_to_modulus,
)
from . import _jax  # noqa: F401  (first: float64 and the compilation cache)
from ._christensen import (
    christensen_extra_stress,
    christensen_step,
    christensen_stress,
    cofactor,
    elastic_stress,
    from_polar,
    green_strain,
    history_along_path,
    history_coefficients,
    left_cauchy_green,
    mooney_rivlin_stress,
    neo_hookean_stress,
    piola_stress,
    polar_basis,
    to_polar,
    update_history,
)
from ._laws import (
    LAWS,
    Christensen,
    CoverLaw,
    HyperelasticLaw,
    MooneyRivlin,
    NeoHookean,
    as_law,
    law_from_name,
)
from ._rolling import (
    COVER_ENDS,
    CoverLoading,
    CoverMesh,
    RollingCoverProblem,
    RollingCoverResult,
    cover_mesh,
    element_surface_kinematics,
    law_kernel,
    rigid_velocity,
    solve_rolling_cover,
)

__all__ = [
    "LAWS",
    "law_from_name",
    "Christensen",
    "CoverLaw",
    "HyperelasticLaw",
    "MooneyRivlin",
    "NeoHookean",
    "as_law",
    "law_kernel",
    "CoverMesh",
    "COVER_ENDS",
    "CoverLoading",
    "RollingCoverProblem",
    "RollingCoverResult",
    "cover_mesh",
    "element_surface_kinematics",
    "rigid_velocity",
    "solve_rolling_cover",
    "PronyFit",
    "PronySeries",
    "fit_prony",
    "plot_spectrum",
    "prony_from_toml",
    "shore_a_to_modulus",
    "christensen_extra_stress",
    "christensen_step",
    "christensen_stress",
    "cofactor",
    "elastic_stress",
    "from_polar",
    "green_strain",
    "history_along_path",
    "history_coefficients",
    "left_cauchy_green",
    "mooney_rivlin_stress",
    "neo_hookean_stress",
    "piola_stress",
    "polar_basis",
    "to_polar",
    "update_history",
]
