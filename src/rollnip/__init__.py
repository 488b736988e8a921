"""rollnip: deformable roll-coating nips, from lubrication theory to the 2D viscoelastic model.

Public names live here. Light-weight models (lubrication theory) are imported
eagerly; the FEM stack (JAX) is imported only when one of its names is used,
so that the CLI and the lubrication models start fast.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

from ._errors import ConvergenceError, InputError, RollnipError, StoreError
from ._newton import NewtonOptions, NewtonResult, convergence_orders, newton
from ._version import __version__

__all__ = [
    "ConvergenceError",
    "InputError",
    "NewtonOptions",
    "NewtonResult",
    "RollnipError",
    "StoreError",
    "__version__",
    "convergence_orders",
    "newton",
]

# name -> private module that defines it, imported on first use (heavy dependencies).
_LAZY: dict[str, str] = {}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'rollnip' has no attribute {name!r}")
    return getattr(import_module(module, __name__), name)
