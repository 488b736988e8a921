"""rollnip.fem: the 2D finite-element core (JAX), shared by the liquid, cover and coupled models.

Importing this package enables float64 in JAX and the persistent compilation
cache (``~/.cache/rollnip/jax``); the package root never imports it eagerly.

Modules: :mod:`._element` (Q2 / P1-disc reference element), :mod:`._assembly`
(vectorized assembly, JAX element kernels), :mod:`._mesh` (graded spine mesh of
the gap), :mod:`._navier_stokes` (the liquid), :mod:`._linear` (the checked sparse
direct solvers of :mod:`rollnip.numerics.linear`, shared by every FEM model),
:mod:`._rigid` (rigid-roll solve), :mod:`._io` (VTU).
"""

from __future__ import annotations

from . import _jax  # noqa: F401  (must come first: float64 + compilation cache)
from ._assembly import CHUNK, ElementKernel, ScatterMap, assemble_vector, build_scatter, padded_size
from ._element import (
    EDGE_NODES,
    NODE_COORDS,
    Q2,
    VTK_QUAD9,
    ReferenceElement,
    centre_frame,
    gauss_2d,
    gauss_legendre,
    lagrange_1d,
    map_to_physical,
    pressure_basis_physical,
    pressure_basis_reference,
    shape_q2,
    shape_q2_grad,
)
from ._film_split import (
    FILM_SPLIT_MESHES,
    FilmSplitMesh,
    FilmSplitProblem,
    FilmSplitResult,
    Meniscus,
    film_split_mesh,
    solve_film_split_fem,
)
from ._io import write_vtu
from ._linear import SOLVERS, Factor, LinearSolver, factorizer, make_linear_solver
from ._mesh import (
    GapMesh,
    channel_mesh,
    check_mesh_quality,
    element_connectivity,
    mesh_is_valid,
    nip_mesh,
    nip_stations,
    roll_a_surface,
    roll_b_surface,
    spine_positions,
)
from ._navier_stokes import (
    FlowOptions,
    NavierStokesProblem,
    edge_element_residual,
    ns_element_residual,
    ns_element_residual_and_jacobian,
    rigid_roll_velocities,
    rigid_rotation,
)
from ._rigid import MESHES, FemResult, solve_flow, solve_rigid_fem

__all__ = [
    "CHUNK", "EDGE_NODES", "FILM_SPLIT_MESHES", "MESHES", "NODE_COORDS", "Q2", "SOLVERS",
    "VTK_QUAD9", "ElementKernel", "Factor", "FilmSplitMesh", "FilmSplitProblem",
    "FilmSplitResult", "LinearSolver", "Meniscus",
    "FemResult", "FlowOptions", "GapMesh", "NavierStokesProblem", "ReferenceElement", "ScatterMap",
    "assemble_vector", "build_scatter", "centre_frame", "channel_mesh", "check_mesh_quality",
    "edge_element_residual", "element_connectivity", "factorizer", "film_split_mesh",
    "gauss_2d", "gauss_legendre",
    "lagrange_1d", "make_linear_solver", "map_to_physical", "mesh_is_valid", "nip_mesh",
    "nip_stations", "ns_element_residual", "ns_element_residual_and_jacobian", "padded_size",
    "pressure_basis_physical", "pressure_basis_reference", "rigid_roll_velocities",
    "rigid_rotation", "roll_a_surface", "roll_b_surface", "shape_q2", "shape_q2_grad",
    "solve_film_split_fem", "solve_flow", "solve_rigid_fem", "spine_positions", "write_vtu",
]
