"""rollnip: deformable roll-coating nips, from lubrication theory to the 2D viscoelastic model.

Public names live here. Light-weight models (lubrication theory) are imported
eagerly; the FEM stack (JAX) is imported only when one of its names is used,
so that the CLI and the lubrication models start fast.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

from ._errors import ConvergenceError, InputError, RollnipError, StoreError
from ._params import DimensionalCase, NipParameters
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
    "trace_lubrication",
]

# name -> private module that defines it, imported on first use (heavy dependencies).
_LAZY: dict[str, str] = {
    name: ".cover"
    for name in ("PronySeries", "PronyFit", "fit_prony", "prony_from_toml", "shore_a_to_modulus",
                 "cover_mesh", "CoverMesh", "RollingCoverProblem", "RollingCoverResult",
                 "solve_rolling_cover")
}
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
