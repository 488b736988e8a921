"""VTU output of a liquid solution via meshio (Q2 cells as VTK quad9; opens in ParaView)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._errors import InputError
from ._element import VTK_QUAD9


def write_vtu(path: str, problem: Any, u: np.ndarray, bottom: np.ndarray | None = None) -> None:
    """Write nodes, quad9 cells, velocity and pressure (nodal average of P1-disc) to ``path``.

    ``problem`` a :class:`NavierStokesProblem`, ``u`` its state; ``bottom`` moves roll
    B's boundary nodes (the deformed cover), as in the residual. Point data
    ``velocity`` (V, z = 0) and ``pressure`` (mu V / R), cell data ``pressure_centre``.
    Raises :class:`InputError` naming ``vtu`` without meshio or if ``path`` cannot be
    written.
    """
    mesh = problem.mesh
    nodes = mesh.nodes if bottom is None else mesh.nodes_for(np.asarray(bottom))
    write_liquid_vtu(path, nodes, mesh.elements, problem.velocity(u),
                     problem.nodal_pressure(u, bottom), problem.pressure_coefficients(u)[:, 0])


def write_liquid_vtu(path: str, nodes: np.ndarray, elements: np.ndarray, velocity: np.ndarray,
                     pressure: np.ndarray, pressure_centre: np.ndarray) -> None:
    """A liquid's fields as a VTU: ``nodes (n, 2)``, Q2 ``elements (ne, 9)`` in the local
    order of :mod:`._element`, nodal ``velocity (n, 2)`` and ``pressure (n,)``, the
    elements' centre pressures (cell data ``pressure_centre``)."""
    try:
        import meshio
    except ImportError as exc:  # pragma: no cover - optional dependency
        raise InputError("vtu", "writing VTU needs meshio (pip install rollnip[fem])") from exc
    n = nodes.shape[0]
    out = meshio.Mesh(
        np.column_stack([nodes, np.zeros(n)]), [("quad9", elements[:, VTK_QUAD9])],
        point_data={"velocity": np.column_stack([velocity, np.zeros(n)]),
                    "pressure": pressure},
        cell_data={"pressure_centre": [pressure_centre]})
    try:
        out.write(path)
    except OSError as exc:
        raise InputError("vtu", f"cannot write {path}: {exc}") from exc
