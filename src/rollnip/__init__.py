"""rollnip: deformable roll-coating nips, from lubrication theory to the 2D viscoelastic model.

One interface for every model::

    import rollnip
    case = rollnip.Case(model="lubrication", cover="sls", h0=-2e-3, es=1e-4)
    result = rollnip.solve(case)            # a rollnip.Result
    branch = rollnip.trace(case, "h0", [4e-3, 0.0, -2e-3])   # a rollnip.Trace

Public names live here. Light-weight models (lubrication theory) are imported
eagerly; the FEM stack (JAX) is imported only when one of its names is used,
so that the CLI and the lubrication models start fast.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

from ._case import Case
from ._errors import ConvergenceError, InputError, RollnipError, StoreError
from ._models import MODELS, resume, solve, trace
from ._params import DimensionalCase, NipParameters
from ._result import Result, Trace
from ._version import __version__
from .lubrication import (
    COVERS,
    Branch,
    LubricationOptions,
    LubricationProblem,
    LubricationResult,
    graded_nodes,
    rigid_flow_rate_closed_form,
    rigid_flow_rate_quadrature,
    rigid_gap,
    solve_for_load,
    solve_lubrication,
    thin_layer_softness,
    trace_lubrication,
)
from .numerics.continuation import (
    ContinuationOptions,
    ContinuationPoint,
    ContinuationResult,
    continuation,
)
from .numerics.newton import NewtonOptions, NewtonResult, convergence_orders, newton
from .studies import (
    StudyResult,
    StudySpec,
    StudyStore,
    open_study,
    parse_values,
    run_study,
)

__all__ = [
    "COVERS",
    "MODELS",
    "Case",
    "Result",
    "Trace",
    "resume",
    "solve",
    "trace",
    "Branch",
    "ContinuationOptions",
    "ContinuationPoint",
    "ContinuationResult",
    "ConvergenceError",
    "DimensionalCase",
    "InputError",
    "LubricationOptions",
    "LubricationProblem",
    "LubricationResult",
    "NewtonOptions",
    "NewtonResult",
    "NipParameters",
    "RollnipError",
    "StoreError",
    "StudyResult",
    "StudySpec",
    "StudyStore",
    "__version__",
    "continuation",
    "convergence_orders",
    "graded_nodes",
    "newton",
    "parse_values",
    "rigid_flow_rate_closed_form",
    "rigid_flow_rate_quadrature",
    "rigid_gap",
    "open_study",
    "run_study",
    "solve_for_load",
    "solve_lubrication",
    "thin_layer_softness",
    "trace_lubrication",
]

# name -> private module that defines it, imported on first use (heavy dependencies).
_LAZY: dict[str, str] = {
    name: ".materials"
    for name in ("PronySeries", "PronyFit", "fit_prony", "prony_from_toml", "shore_a_to_modulus")
}
_LAZY.update({name: ".cover" for name in ("cover_mesh", "CoverMesh", "RollingCoverProblem",
                                          "RollingCoverResult", "solve_rolling_cover")})
_LAZY.update({name: ".fem" for name in ("solve_rigid_fem", "FemResult")})
_LAZY.update({name: ".ehl" for name in ("solve_nip", "trace_nip", "trace_parameter",
                                        "NipResult", "NipTrace")})


def __dir__() -> list[str]:
    return sorted(set(__all__) | set(_LAZY))


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'rollnip' has no attribute {name!r}")
    return getattr(import_module(module, __name__), name)
