"""rollnip.lubrication: Reynolds-equation models of the nip (milliseconds per case).

* :mod:`._reynolds`: the discrete equations (:class:`LubricationProblem`, one per cover
  and grid), :func:`solve_lubrication` for one nip.
* :mod:`._trace`: :func:`trace_lubrication` (continuation in any group) and
  :func:`solve_for_load` (prescribed load, H0 an unknown).
* :mod:`._outlet`: the film-splitting outlet (``LubricationOptions(outlet="film-split")``:
  a meniscus at Reynolds' separation point, the films on both rolls).

Equations and limits: ``docs/physics.md``; decisions: ``docs/architecture.md``.
"""

from __future__ import annotations

from ._outlet import FILM_SPLIT_COVERS, OUTLETS, check_outlet, films
from ._reynolds import (
    COVERS,
    RESOLUTION_TOL,
    THIN_LAYER_SOFTNESS_MAX,
    THIN_LAYER_SOFTNESS_ONSET,
    LubricationOptions,
    LubricationProblem,
    LubricationResult,
    check_cover_can_absorb,
    check_model_range,
    check_resolution,
    check_result_is_physical,
    check_thin_layer_range,
    graded_nodes,
    nip_film_scale,
    nip_half_width,
    resolution_error,
    rigid_flow_rate_closed_form,
    rigid_flow_rate_quadrature,
    rigid_gap,
    solve_direct,
    solve_state,
    thin_layer_softness,
)
from ._trace import CONTINUABLE, Branch, solve_for_load, solve_lubrication, trace_lubrication

__all__ = ["CONTINUABLE", "COVERS", "FILM_SPLIT_COVERS", "OUTLETS", "check_outlet", "films",
           "RESOLUTION_TOL", "THIN_LAYER_SOFTNESS_MAX",
           "THIN_LAYER_SOFTNESS_ONSET", "Branch", "LubricationOptions", "LubricationProblem",
           "LubricationResult", "check_cover_can_absorb", "check_model_range",
           "check_resolution", "check_result_is_physical", "check_thin_layer_range",
           "graded_nodes", "nip_film_scale", "nip_half_width", "resolution_error",
           "rigid_flow_rate_closed_form", "rigid_flow_rate_quadrature", "rigid_gap",
           "solve_direct", "solve_for_load", "solve_lubrication", "solve_state",
           "thin_layer_softness", "trace_lubrication"]
