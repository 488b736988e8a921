"""rollnip.ehl: the coupled elastohydrodynamic nip, the paper's model end to end.

* :mod:`._coupled`: :class:`CoupledNipProblem`, the monolithic liquid + cover
  system (residual, exact Jacobian, dF/dH0 at the groups :class:`NipGroups`: H0/R,
  Es, the cover's law), the shared x-stations
  (:class:`NipMesh`, :func:`nip_mesh_spec`).
* :mod:`._liquid`: the liquid with roll-A nodes sliding above the cover's nodes.
* :mod:`._solve`: :func:`solve_nip`, :func:`trace_nip` (continuation in H0),
  :func:`trace_parameter` (in Es, ratio, De), :func:`resume_nip`, the cover law
  (:func:`make_law`: Christensen's from ratio/De/modes, or any
  :class:`rollnip.cover.CoverLaw` through ``law=``), the frozen
  :class:`NipResult` / :class:`NipTrace`.
* :mod:`._load`: :func:`solve_for_load` (prescribed load, H0 an extra unknown).
* :mod:`._film_split`: :func:`solve_film_split_nip`, the film-splitting meniscus on a
  deformable cover (:class:`DeformableFilmSplitProblem`, :class:`DeformableFilmSplitResult`).

Importing this package imports JAX (through :mod:`rollnip.fem` and
:mod:`rollnip.cover`); the package root never imports it eagerly.
See ``docs/ehl.md``.
"""

from __future__ import annotations

from ._coupled import (
    DEFAULT_COVER_ENDS,
    DEFAULT_EXTENT,
    MESH_PRESETS,
    THICK_PRESETS,
    CoupledNipProblem,
    NipGroups,
    NipMesh,
    nip_mesh_spec,
)
from ._film_split import (
    DeformableFilmSplitProblem,
    DeformableFilmSplitResult,
    solve_film_split_nip,
)
from ._load import LoadedNip, load_and_gradient, solve_for_load
from ._solve import (
    DEFAULT_NEWTON,
    PARAMETER_GROUPS,
    NipResult,
    NipTrace,
    groups_of,
    make_law,
    make_material,
    newton_at,
    resume_nip,
    solve_nip,
    trace_nip,
    trace_parameter,
)

__all__ = ["DEFAULT_COVER_ENDS", "DEFAULT_EXTENT", "DEFAULT_NEWTON", "MESH_PRESETS",
           "THICK_PRESETS", "CoupledNipProblem", "DeformableFilmSplitProblem",
           "DeformableFilmSplitResult", "LoadedNip", "NipGroups",
           "NipMesh", "NipResult", "NipTrace", "groups_of", "load_and_gradient", "make_law",
           "make_material", "newton_at", "nip_mesh_spec", "resume_nip", "solve_for_load",
           "solve_film_split_nip", "solve_nip", "trace_nip", "trace_parameter",
           "PARAMETER_GROUPS"]
