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
    try:
        import meshio
    except ImportError as exc:  # pragma: no cover - optional dependency
        raise InputError("vtu", "writing VTU needs meshio (pip install rollnip[fem])") from exc
    mesh = problem.mesh
    nodes = mesh.nodes if bottom is None else mesh.nodes_for(np.asarray(bottom))
    pts = np.column_stack([nodes, np.zeros(mesh.n_nodes)])
    vel = problem.velocity(u)
    pc = problem.pressure_coefficients(u)
    out = meshio.Mesh(
        pts, [("quad9", mesh.elements[:, VTK_QUAD9])],
        point_data={"velocity": np.column_stack([vel, np.zeros(mesh.n_nodes)]),
                    "pressure": problem.nodal_pressure(u, bottom)},
        cell_data={"pressure_centre": [pc[:, 0]]})
    try:
        out.write(path)
    except OSError as exc:
        raise InputError("vtu", f"cannot write {path}: {exc}") from exc
