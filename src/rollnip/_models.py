"""The model registry: the one seam between the user surface and the models.

The CLI, studies, figures and the demo call only :func:`solve`, :func:`trace` and
:func:`resume` (and read a model's description: its covers, defaults, numerics and
the groups each cover uses). Data flows one way::

    Case -> model -> residual/Jacobian -> Newton/continuation -> Result -> writers, plots

A model is an object with the attributes and methods of :class:`Model`; adding one
means writing such an object and listing it in :data:`MODELS`. The solvers are
imported only when a model runs, so reading the registry costs nothing.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from ._errors import ConvergenceError, InputError, RollnipError
from ._params import GROUP_NAMES
from ._result import Result, Trace

if TYPE_CHECKING:
    from ._case import Case

OnResult = Callable[[Result], None] | None

#: meshes of the 2D model (elements along x, across the gap, across the cover)
FEM_MESHES = ("coarse", "default", "fine")
#: the 2D model's sector ends before this (ehl.nip_mesh_spec's limit, checked up front)
FEM_EXTENT_MAX = 0.9
#: the outlet's results (a submerged nip: p_min and x_p_min only, the films None)
OUTLET_KEYS = ("outlet", "p_min", "x_p_min", "film_a", "film_b", "x_meniscus")


class Model(Protocol):
    """What the registry needs of a model."""

    name: str
    covers: tuple[str, ...]
    default_cover: str
    default_extent: float
    #: groups a trace may follow
    continuable: tuple[str, ...]
    @property
    def numerics_defaults(self) -> dict[str, Any]:
        """The numerics options a run's inputs record when the case does not give them."""

    def uses(self, cover: str) -> tuple[str, ...]: ...
    def continuable_for(self, case: Case) -> tuple[str, ...]: ...
    def takes_modes(self, cover: str) -> bool: ...
    def check_numerics(self, numerics: dict[str, Any]) -> dict[str, Any]: ...
    def check(self, case: Case) -> None: ...
    def solve(self, case: Case, load: float | None, start: Result | None) -> Result: ...
    def trace(self, case: Case, parameter: str, values: Sequence[float],
              start: Result | None, on_result: OnResult) -> Trace: ...
    def resume(self, case: Case, state: np.ndarray) -> Result | None: ...
    def independent_points(self, case: Case) -> bool: ...


def _check_load(load: float | None) -> None:
    if load is None:
        return
    if isinstance(load, bool) or not isinstance(load, (int, float)):
        raise InputError("load", f"expected a number, got {load!r}")
    if not (math.isfinite(load) and load > 0.0):
        raise InputError("load", f"the load per unit width W/(mu V) must be > 0 and finite "
                                 f"(the liquid pushes the rolls apart), got {load:g}")


#: a load above this many times :func:`load_capacity` is refused before any work
#: (measured: the largest load the continuation reached was 0.08-0.94 of it, for the
#: spring and sls covers at L/R = 0.02-0.2 and Es = 1e-6-1e-3, and 0.75 for the 2D
#: elastic cover at the base case)
LOAD_CAPACITY_MARGIN = 3.0


def load_capacity(case: Case) -> float | None:
    """About the largest load per unit width W/(mu V) a deformable cover carries: its
    softest (relaxed) stiffness pushed in by its whole thickness L over the nip width
    2 sqrt(2 L R): deflection Es p for the spring and sls covers (p = L/Es), a strain of
    order one for a rubber cover (p = 1/Es). None for covers it does not apply to."""
    p = case.params
    if case.cover not in ("spring", "sls", "elastic", "viscoelastic") or not p.es > 0.0:
        return None
    relaxed = 1.0 - p.ratio if case.cover in ("sls", "viscoelastic") else 1.0
    if case.modes is not None:
        relaxed = float(case.modes.beta0)
    if case.cover == "elastic":
        relaxed = 1.0 - p.ratio  # Christensen at De -> inf: beta0 carries the long term
    soft = p.es / max(relaxed, 1e-12)
    pressure = (p.thickness if case.cover in ("spring", "sls") else 1.0) / soft
    return 2.0 * math.sqrt(2.0 * p.thickness) * pressure


def _check_capacity(case: Case, load: float | None) -> None:
    capacity = None if load is None else load_capacity(case)
    if capacity is not None and load is not None and load > LOAD_CAPACITY_MARGIN * capacity:
        raise InputError("load", f"W/(mu V) = {load:g} is more than the {case.cover} cover can "
                                 f"carry: pressed in by its whole thickness L/R = "
                                 f"{case.thickness:g} over the width 2 sqrt(2 L R) it carries "
                                 f"at most about {capacity:.3g} at Es = {case.es:g} (a bound: "
                                 f"the solutions end below it); give a smaller load or a "
                                 "stiffer or thicker cover")


def _numeric_option(key: str, value: Any, kind: type) -> Any:
    if isinstance(value, bool) or not isinstance(value, kind if kind is not float
                                                  else (int, float)):
        want = {int: "an integer", float: "a number", str: "a string"}[kind]
        raise InputError(f"numerics.{key}", f"expected {want}, got {value!r}")
    return value


def _groups_of(case: Case, **solved: float) -> Case:
    """The case with the groups a solve changed (the gap under load, a traced group)."""
    changed = {k: float(v) for k, v in solved.items() if getattr(case, k) != v}
    return case.replace(**changed) if changed else case


# ----------------------------------------------------------------- lubrication
#: the lubrication models' largest H0/R (a thin film; see LubricationModel.check)
LUBRICATION_H0_MAX = 0.1
#: the smallest positive H0/R of rigid rolls and the thin layer
LUBRICATION_H0_MIN = 1e-12
#: peak memory of a lubrication solve per cell [bytes], by cover: the problem's arrays,
#: SuperLU's factors and, what grows most, the cache of cover operators and constant
#: Jacobian blocks (up to 65 sets of groups while a continuation in Es steps through
#: values). Measured per set of groups at 20,000 cells: 48 (rigid), 101 (spring), 289
#: (sls), 213 (thin-layer) bytes per cell; peak RSS of a thin-layer solve through that
#: continuation: 10.8 kB per cell at 80,000 and 100,000 cells (the direct sls solve:
#: 2.3 kB per cell at 300,000)
MEMORY_PER_CELL = {"rigid": 3.3e3, "spring": 6.8e3, "sls": 18.9e3, "thin-layer": 13.9e3}
#: the process before a solve (Python, numpy, scipy) [bytes]
MEMORY_BASE = 150e6


def available_memory() -> float | None:
    """Memory available to a new process [bytes]: MemAvailable of /proc/meminfo (Linux),
    else the free physical pages; None if unknown. Read at most once a second."""
    now = time.monotonic()
    if _MEMORY[1] is not None and now - _MEMORY[0] < 1.0:
        return _MEMORY[1]
    value: float | None = None
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    value = float(line.split()[1]) * 1024.0
                    break
    except (OSError, ValueError, IndexError):
        value = None
    if value is None:
        try:
            import os

            value = float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (AttributeError, OSError, ValueError):
            value = None
    _MEMORY[:] = [now, value]
    return value


_MEMORY: list[Any] = [0.0, None]


#: the layer cover's dense operators and Jacobian: about ten n x n float64 arrays
MEMORY_DENSE_PER_CELL2 = 100.0


def lubrication_memory(n_cells: int, cover: str) -> float:
    """Estimated peak memory of one lubrication solve or branch [bytes]."""
    if cover == "layer":
        return MEMORY_BASE + MEMORY_DENSE_PER_CELL2 * float(n_cells) ** 2
    return MEMORY_BASE + n_cells * MEMORY_PER_CELL.get(cover, max(MEMORY_PER_CELL.values()))


def check_memory(n_cells: int, cover: str, processes: int = 1) -> None:
    """Refuse, before any work, a grid whose solves (``processes`` of them at once)
    would need more memory than the machine has available (InputError naming
    ``n_cells``, with the largest size that fits)."""
    available = available_memory()
    if available is None:
        return
    need = processes * lubrication_memory(n_cells, cover)
    if need <= available:
        return
    budget = available / processes - MEMORY_BASE
    if cover == "layer":
        largest = int(math.sqrt(max(budget, 0.0) / MEMORY_DENSE_PER_CELL2))
        scale = "dense operators, 100 n^2 bytes"
    else:
        per = MEMORY_PER_CELL.get(cover, max(MEMORY_PER_CELL.values()))
        largest = int(budget // per)
        scale = f"{per / 1e3:.3g} kB per cell, measured"
    runs = f" in each of {processes} processes" if processes > 1 else ""
    advice = (f"the largest n_cells here is {largest}" if largest >= 8 else
              "there is not enough memory for any grid")
    raise InputError("n_cells", f"{n_cells} cells would need up to {need / 1e9:.3g} GB"
                                f"{runs} (the {cover} cover: {scale}), more than the "
                                f"{available / 1e9:.3g} GB available (MemAvailable); {advice}")


class _Described:
    """A model's description: the groups each cover uses, the covers a spectrum fits."""

    _uses: dict[str, tuple[str, ...]]
    _modes_covers: tuple[str, ...]
    #: the numerics options a run's inputs record when the case does not give them
    numerics_defaults: dict[str, Any] = {}

    def uses(self, cover: str) -> tuple[str, ...]:
        return self._uses[cover]

    def continuable_for(self, case: Case) -> tuple[str, ...]:
        """The groups a trace of ``case`` may follow (:attr:`continuable` by default)."""
        return tuple(getattr(self, "continuable", ()))

    def takes_modes(self, cover: str) -> bool:
        return cover in self._modes_covers


class LubricationModel(_Described):
    """Reynolds-equation models (:mod:`rollnip.lubrication`)."""

    name = "lubrication"
    covers: tuple[str, ...] = ("rigid", "spring", "sls", "thin-layer", "layer")
    default_cover = "sls"
    default_extent = 0.25
    continuable: tuple[str, ...] = ("h0", "es", "ratio", "de", "thickness", "speed_ratio",
                                    "ca")
    #: numerics options; memory .. geometry are the layer cover's (docs/physics.md 2.3.1)
    _numerics = {"n_cells": int, "grading": float, "gap_shape": str, "memory": str,
                 "shear_traction": bool, "surface_stretch": bool, "geometry": str,
                 "outlet": str}
    _uses = {
        "rigid": ("h0", "speed_ratio", "radius_ratio", "extent", "ca"),
        # ca with the film-split outlet only (Case.used_groups): lubrication.FINITE_CA_COVERS
        "spring": ("h0", "es", "thickness", "speed_ratio", "radius_ratio", "extent", "ca"),
        "sls": ("h0", "es", "ratio", "de", "thickness", "speed_ratio", "radius_ratio",
                "extent", "ca"),
        "thin-layer": ("h0", "es", "thickness", "speed_ratio", "radius_ratio", "extent"),
        # the 2D cover linearised: the 2D model's Es, ratio, De (or a spectrum) and L/R
        "layer": ("h0", "es", "ratio", "de", "thickness", "speed_ratio", "radius_ratio",
                  "extent"),
    }
    _modes_covers = ("layer",)

    @property
    def numerics_defaults(self) -> dict[str, Any]:  # type: ignore[override]
        """Every option's default (``grading``'s, automatic, left out: it depends on the
        nip): what a run's inputs record where the case does not give them."""
        from .lubrication import LubricationOptions

        defaults = LubricationOptions()
        return {k: getattr(defaults, k) for k in self._numerics
                if getattr(defaults, k) is not None}

    def check_numerics(self, numerics: dict[str, Any]) -> dict[str, Any]:
        for key, value in numerics.items():
            if key not in self._numerics:
                raise InputError(f"numerics.{key}", f"not an option of the lubrication model;"
                                                    f" known: {', '.join(self._numerics)}")
            if self._numerics[key] is bool:
                if not isinstance(value, bool):
                    raise InputError(f"numerics.{key}", f"expected true or false, got {value!r}")
            else:
                _numeric_option(key, value, self._numerics[key])
        self._options(numerics)  # validates the values
        return numerics

    def _case_options(self, case: Case) -> Any:
        """The options of a case: its numerics, and the layer cover's spectrum."""
        options = self._options(case.numerics)
        if case.cover == "layer" and case.modes is not None:
            from dataclasses import replace

            options = replace(options, modes=case.modes)
        return options

    @staticmethod
    def _options(numerics: Any) -> Any:
        from .lubrication import LubricationOptions

        try:
            return LubricationOptions(**dict(numerics))
        except InputError as exc:
            raise InputError(f"numerics.{exc.parameter}", str(exc).split(": ", 1)[-1]) from None

    def check(self, case: Case) -> None:
        from .lubrication import check_cover_can_absorb, check_outlet

        check_outlet(str(case.numerics.get("outlet", "submerged")), str(case.cover))
        p = case.params
        if math.isfinite(p.ca):
            from .lubrication._outlet import FINITE_CA_COVERS

            if case.numerics.get("outlet", "submerged") != "film-split":
                raise InputError("ca", "the capillary number sets the film-splitting "
                                       "meniscus; give --outlet film-split (a submerged nip "
                                       "has no free surface)")
            if case.cover not in FINITE_CA_COVERS:
                raise InputError("ca", f"the lubrication meniscus at finite Ca takes the "
                                       f"{', '.join(FINITE_CA_COVERS)} covers; the "
                                       f"{case.cover} cover splits its films at Ca -> inf "
                                       "(leave ca out)")
        if p.h0 > LUBRICATION_H0_MAX:
            raise InputError("h0", f"H0/R = {p.h0:g} > {LUBRICATION_H0_MAX:g}: the lubrication "
                                   "models need a film thin against the roll (measured: the 2D "
                                   "model's rigid q* differs by 0.5% at H0/R = 0.1 and 3.9% at "
                                   "0.2); use the 2D model (--model fem)")
        if case.cover in ("rigid", "thin-layer") and 0.0 < p.h0 < LUBRICATION_H0_MIN:
            raise InputError("h0", f"H0/R = {p.h0:g} < {LUBRICATION_H0_MIN:g}: a clearance "
                                   "smaller than an atom for any roll under 100 m (the grid "
                                   "resolves rigid rolls to q* 1e-13 down to H0/R = 1e-12)")
        check_cover_can_absorb(p, str(case.cover))
        check_memory(int(case.numerics.get("n_cells", 400)), str(case.cover))

    def _result(self, case: Case, res: Any, wall: float) -> Result:
        s = res.summary()
        solved = _groups_of(case, **{k: getattr(res.params, k) for k in self.continuable})
        return Result(case=solved, q_star=res.q_star, load=res.load, p_max=res.p_max,
                      x_p_max=res.x_p_max, h_min=res.h_min, x_h_min=res.x_h_min,
                      converged=res.converged, newton_iterations=res.newton.iterations,
                      residual_norm=res.newton.residual_norm, x=res.x, p=res.p, h=res.h,
                      deflection=res.d,
                      extras={k: s[k] for k in ("n_cells", "nip_half_width_over_thickness",
                                                "resolved", *OUTLET_KEYS)},
                      state=res.state, native=res, wall_time=wall)

    def solve(self, case: Case, load: float | None, start: Result | None) -> Result:
        from .lubrication import solve_for_load, solve_lubrication

        t0 = time.perf_counter()
        options = self._case_options(case)
        if load is not None:
            res = solve_for_load(case.params, str(case.cover), load, options=options)
        else:
            guess = start.native if start is not None else None
            res = solve_lubrication(case.params, str(case.cover), options, guess=guess)
        if not res.converged:
            raise ConvergenceError(f"Newton did not converge: {res.newton.message}")
        return self._result(case, res, time.perf_counter() - t0)

    def trace(self, case: Case, parameter: str, values: Sequence[float],
              start: Result | None, on_result: OnResult) -> Trace:
        from .lubrication import trace_lubrication

        found, collect = _collector(lambda res, wall: self._result(case, res, wall), on_result)

        guess = start.native if start is not None else None
        try:
            branch = trace_lubrication(case.params, str(case.cover), parameter, values,
                                       options=self._case_options(case), guess=guess,
                                       on_result=collect)
        except RollnipError as exc:  # stopped, or a point the model refuses
            return _partial(case, parameter, values, found, exc)
        cres = branch.continuation
        return Trace(case, parameter, tuple(values), tuple(found), cres.completed,
                     cres.message, _last_value(found, parameter), cres.folds)

    def resume(self, case: Case, state: np.ndarray) -> Result | None:
        from .lubrication import LubricationProblem, solve_state

        t0 = time.perf_counter()
        params = case.params
        problem = LubricationProblem.for_nip(params, str(case.cover),
                                             self._case_options(case))
        if state.size != problem.size:
            return None
        res = solve_state(problem, params, state)
        if not res.converged:
            return None
        return self._result(case, problem.result(res.x, params, res), time.perf_counter() - t0)

    def independent_points(self, case: Case) -> bool:
        return False


def _collector(wrap: Callable[[Any, float], Result], on_result: OnResult
               ) -> tuple[list[Result], Callable[[Any], None]]:
    """The list a trace fills and the callback that fills it: each model result wrapped
    as a :class:`Result` with the wall time since the previous one, passed on at once."""
    found: list[Result] = []
    clock = [time.perf_counter()]

    def collect(native: Any) -> None:
        now = time.perf_counter()
        found.append(wrap(native, now - clock[0]))
        clock[0] = now
        if on_result is not None:
            on_result(found[-1])

    return found, collect


def _last_value(found: Sequence[Result], parameter: str) -> float | None:
    return float(getattr(found[-1].case, parameter)) if found else None


def _partial(case: Case, parameter: str, values: Sequence[float], found: list[Result],
             exc: RollnipError) -> Trace:
    """The points a trace reached before it stopped, and why it stopped."""
    return Trace(case, parameter, tuple(values), tuple(found), False, str(exc),
                 _last_value(found, parameter))


# ------------------------------------------------------------------- 2D model
#: the 2D model's largest Re: measured, rigid rolls converge at Re = 3e3 on the coarse
#: and default meshes (H0/R = 1e-3 and 1e-2; the meshes' q* 0.4% apart) and fail on
#: one of them from 5e3 (where the other's q* moves by 3-5%); the coupled base case
#: converges at 1.5e3 (both meshes), 2e3 (default) and fails at 3e3
FEM_RE_MAX = 3e3
#: the 2D rigid rolls' smallest H0/R: q* against the exact lubrication limit, coarse /
#: default mesh: 7e-6 / 3e-7 at H0/R = 1e-6, 1.7e-4 / 1.1e-5 at 1e-7, 2% / 0.1% at 1e-8,
#: no convergence or 4-10% off below (spread up to 0.3) while reported converged
FEM_RIGID_H0_MIN = 1e-6
#: the smallest capillary number of the 2D film split (measured at H0/R = 1e-3: 0.01
#: solves in 8.5 s, 0.003 fails after 15 s of continuation)
FILM_SPLIT_CA_MIN = 0.01


class FemModel(_Described):
    """The 2D model: Navier-Stokes in the gap coupled with the Christensen cover
    (:mod:`rollnip.ehl`); rigid rolls solve Navier-Stokes alone (:mod:`rollnip.fem`)."""

    name = "fem"
    covers: tuple[str, ...] = ("rigid", "elastic", "viscoelastic")
    default_cover = "viscoelastic"
    default_extent = 0.45  # ehl.DEFAULT_EXTENT (ehl loads only when a 2D case runs)
    continuable: tuple[str, ...] = ("h0", "es", "ratio", "de", "ca")
    _uses = {
        "rigid": ("h0", "re", "speed_ratio", "radius_ratio", "extent", "ca"),
        "elastic": ("h0", "es", "ratio", "thickness", "re", "speed_ratio", "extent", "ca"),
        "viscoelastic": ("h0", "es", "ratio", "de", "thickness", "re", "speed_ratio",
                         "extent", "ca"),
    }
    _modes_covers = ("viscoelastic",)


    #: numerics options and their allowed values (docs/ehl.md: "Cover ends"; the
    #: film-split outlet: rigid rolls, docs/fem.md "The film-splitting meniscus")
    _numerics = {"mesh": FEM_MESHES, "cover_ends": ("clamped", "free"),
                 "outlet": ("submerged", "film-split")}
    default_cover_ends = "free"  # ehl.DEFAULT_COVER_ENDS
    numerics_defaults = {"cover_ends": default_cover_ends}

    def check_numerics(self, numerics: dict[str, Any]) -> dict[str, Any]:
        for key, value in numerics.items():
            if key not in self._numerics:
                raise InputError(f"numerics.{key}", "not an option of the 2D model; known: "
                                                    f"{', '.join(self._numerics)}")
            _numeric_option(key, value, str)
            if value not in self._numerics[key]:
                raise InputError(f"numerics.{key}", f"one of {', '.join(self._numerics[key])}"
                                                    f", got {value!r}")
        return numerics

    def check(self, case: Case) -> None:
        p = case.params
        if not p.extent < FEM_EXTENT_MAX:  # before the FEM stack is imported
            raise InputError("extent", f"must be in (0, {FEM_EXTENT_MAX:g}) for the 2D model "
                                       f"(lengths in R; its sector is meshed on the roll), "
                                       f"got {p.extent:g}")
        if p.re > FEM_RE_MAX:
            raise InputError("re", f"Re = {p.re:g} > {FEM_RE_MAX:g}: the 2D model is steady "
                                   "and laminar; measured, rigid rolls converge up to Re = 3e3 "
                                   "and fail (or move by 3-5% between meshes) from 5e3, the "
                                   "coupled base case fails at 3e3")
        if self._outlet(case) == "film-split":
            if not math.isfinite(p.ca):
                raise InputError("ca", "the 2D film split needs the capillary number mu V_B/"
                                       "sigma (--ca, or surface_tension in SI); its Ca -> inf "
                                       "limit is the lubrication model's film split")
            if p.ca < FILM_SPLIT_CA_MIN:
                raise InputError("ca", f"Ca = {p.ca:g} < {FILM_SPLIT_CA_MIN:g}: measured, the "
                                       "meniscus is followed down to Ca = 0.01 (H0/R = 1e-3; "
                                       "at 0.003 the continuation stops: the meniscus runs far "
                                       "from the nip)")
            if p.radius_ratio != 1.0:
                raise InputError("radius_ratio", "the 2D film split has equal radii")
            if not p.speed_ratio > 0.0:
                raise InputError("speed_ratio", "the 2D film split needs both rolls moving "
                                                f"(S = V_A/V_B > 0), got {p.speed_ratio:g}")
        elif math.isfinite(p.ca):
            raise InputError("ca", "the capillary number sets the film-splitting meniscus; "
                                   "give --outlet film-split (a submerged nip has no free "
                                   "surface)")
        if case.cover == "rigid":
            if p.h0 <= 0.0:
                raise InputError("h0", f"rigid rolls cannot interfere: H0/R = {p.h0:g} must "
                                       "be > 0 (choose a deformable cover)")
            if p.h0 < FEM_RIGID_H0_MIN:
                raise InputError("h0", f"H0/R = {p.h0:g} < {FEM_RIGID_H0_MIN:g}: the 2D mesh "
                                       "does not resolve a gap this thin (measured against "
                                       "the exact lubrication limit: q* within 7e-6 at H0/R = "
                                       "1e-6, 1.7e-4 at 1e-7 and 2% at 1e-8 on the coarse "
                                       "mesh); use the lubrication model (--model "
                                       "lubrication --cover rigid), exact there")
            return
        if p.radius_ratio != 1.0:
            raise InputError("radius_ratio", "the coupled 2D model has equal radii")
        if not p.thickness < 0.5:  # the cover's reference annulus is meshed on [1 - L, 1]
            raise InputError("thickness", f"the 2D cover takes L/R < 0.5, got {p.thickness:g}")
        from .lubrication import check_cover_can_absorb

        check_cover_can_absorb(p, str(case.cover))

    @staticmethod
    def _mesh(case: Case) -> str:
        return str(case.numerics.get("mesh", "default"))

    @staticmethod
    def _outlet(case: Case) -> str:
        return str(case.numerics.get("outlet", "submerged"))

    def _kwargs(self, case: Case) -> dict[str, Any]:
        p = case.params
        out = {"cover": case.cover, "extent": p.extent, "re": p.re,
               "speed_ratio": p.speed_ratio, "mesh": self._mesh(case), "modes": case.modes,
               "cover_ends": str(case.numerics.get("cover_ends", self.default_cover_ends))}
        if case.law is not None:
            out["law"] = case.law
        return out

    @staticmethod
    def _de(case: Case) -> float | None:
        return None if case.cover == "elastic" or case.modes is not None else case.de

    @staticmethod
    def _ratio(case: Case) -> float:
        """Christensen's ratio, or 0 beside another cover law."""
        return 0.0 if case.law is not None else case.ratio

    def continuable_for(self, case: Case) -> tuple[str, ...]:
        """The film split solves point by point in h0, ca (and es on a cover); rigid
        rolls are traced in h0 alone; the coupled nip in h0, es, ratio, de."""
        if self._outlet(case) == "film-split":
            return ("h0", "ca") if case.cover == "rigid" else ("h0", "es", "ca")
        return ("h0",) if case.cover == "rigid" else ("h0", "es", "ratio", "de")

    def _result(self, case: Case, nip: Any, wall: float) -> Result:
        result = self._result_of(case, nip, wall)
        # the sparse backend that solved it (inputs.json names the default; the film
        # split factorises with SuperLU, and a PARDISO solve that missed its tolerance
        # hands its solver over to SuperLU)
        solver = nip.newton.linear_solver
        if solver:
            result.extras["linear_solver"] = solver
        return result

    def _result_of(self, case: Case, nip: Any, wall: float) -> Result:
        if hasattr(nip, "film_a") and hasattr(nip, "es"):  # the film split on a cover
            extras = {"outlet": "film-split", "p_min": nip.p_min, "x_p_min": nip.x_p_min,
                      "film_a": nip.film_a, "film_b": nip.film_b,
                      "x_meniscus": nip.x_meniscus, "n_unknowns": nip.problem.n,
                      "remesh_change": nip.remesh_change,
                      "max_deflection": nip.max_deflection}
            return Result(case=_groups_of(case, h0=nip.h0, es=nip.es, ca=nip.ca),
                          q_star=nip.q_star, load=nip.load, p_max=nip.p_max,
                          x_p_max=nip.x_p_max, h_min=nip.h_min, x_h_min=nip.x_h_min,
                          converged=nip.converged, newton_iterations=nip.newton_iterations,
                          residual_norm=nip.newton.residual_norm, x=nip.x_wall, p=nip.p_wall,
                          h=nip.gap,
                          deflection=np.interp(nip.x_wall, nip.x_cover, nip.deflection),
                          extras=extras, state=nip.state, native=nip, wall_time=wall)
        if hasattr(nip, "film_a"):  # rigid rolls with the film-splitting meniscus
            from .lubrication import rigid_gap
            from .numerics.profiles import film_minimum

            x = nip.x_wall
            h = rigid_gap(x, nip.h0, 1.0)
            x_hk, h_mn = film_minimum(x, h)
            extras = {"outlet": "film-split", "p_min": nip.p_min, "x_p_min": nip.x_p_min,
                      "film_a": nip.film_a, "film_b": nip.film_b,
                      "x_meniscus": nip.x_meniscus, "n_unknowns": nip.n_unknowns,
                      "remesh_change": nip.remesh_change}
            return Result(case=_groups_of(case, h0=nip.h0, ca=nip.ca), q_star=nip.q_star,
                          load=nip.load, p_max=nip.p_max, x_p_max=nip.x_p_max, h_min=h_mn,
                          x_h_min=x_hk, converged=nip.converged,
                          newton_iterations=nip.newton_iterations,
                          residual_norm=nip.newton.residual_norm, x=x, p=nip.p_wall, h=h,
                          deflection=np.zeros_like(x), extras=extras, state=nip.state,
                          native=nip, wall_time=wall)
        if hasattr(nip, "p_wall"):  # Navier-Stokes alone (rigid rolls)
            from .lubrication import rigid_gap

            x = nip.x_wall
            h = rigid_gap(x, nip.h0, case.radius_ratio)
            s = nip.summary()
            extras = {k: s[k] for k in ("n_cells", "n_unknowns", "q_star_spread")}
            return Result(case=_groups_of(case, h0=nip.h0), q_star=nip.q_star, load=nip.load,
                          p_max=nip.p_max, x_p_max=nip.x_p_max, h_min=nip.h_min,
                          x_h_min=nip.x_h_min, converged=nip.converged,
                          newton_iterations=nip.newton_iterations,
                          residual_norm=nip.newton.residual_norm, x=x, p=nip.p_wall, h=h,
                          deflection=np.zeros_like(x), extras=extras, state=nip.state,
                          native=nip, wall_time=wall)
        s = nip.summary()
        solved: dict[str, float] = {"h0": nip.h0, "es": nip.es}
        if case.modes is None and case.law is None:
            solved["ratio"] = nip.material.ratio
            if case.cover == "viscoelastic":
                solved["de"] = nip.material.times[0]
        extras = {k: s[k] for k in ("nip_width", "mesh", "radial_ratio", "cover_ends",
                                    "n_unknowns", "q_star_spread", "surface_flux",
                                    "max_strain", "law")}
        deflection = -np.asarray(nip.surface_normal_displacement)
        extras["max_deflection"] = float(np.max(np.abs(deflection)))
        return Result(case=_groups_of(case, **solved), q_star=nip.q_star, load=nip.load,
                      p_max=nip.p_max, x_p_max=nip.x_p_max, h_min=nip.h_min,
                      x_h_min=nip.x_h_min, converged=nip.converged,
                      newton_iterations=nip.newton_iterations,
                      residual_norm=nip.newton.residual_norm, x=nip.x, p=nip.pressure,
                      h=nip.film, deflection=deflection, extras=extras, state=nip.state,
                      native=nip, wall_time=wall)

    def solve(self, case: Case, load: float | None, start: Result | None) -> Result:
        t0 = time.perf_counter()
        p = case.params
        if self._outlet(case) == "film-split":
            if load is not None:
                raise InputError("load", "the 2D film split solves at a given gap: give h0, "
                                         "not a load")
            return self._result(case, self._film_split(case, start), time.perf_counter() - t0)
        if case.cover == "rigid":
            if load is not None:
                raise InputError("load", "rigid rolls: the gap sets the load; give h0")
            from .fem import solve_rigid_fem

            rigid = solve_rigid_fem(p.h0, p.extent, re=p.re, speed_ratio=p.speed_ratio,
                                    radius_a=p.radius_ratio, mesh=self._mesh(case))
            return self._result(case, rigid, time.perf_counter() - t0)
        from . import ehl

        if load is not None:
            nip = ehl.solve_for_load(load, p.es, self._ratio(case), self._de(case),
                                     p.thickness, h0_guess=p.h0, **self._kwargs(case))
        else:
            guess = start.native if start is not None else None
            nip = ehl.solve_nip(p.h0, p.es, self._ratio(case), self._de(case), p.thickness,
                                guess=guess, **self._kwargs(case))
        return self._result(case, nip, time.perf_counter() - t0)

    def _film_split(self, case: Case, start: Result | None) -> Any:
        """The film split at ``case``, from ``start``'s meniscus if given (a deformable
        cover also from its state; else from the rigid rolls' meniscus at the same gap
        and Ca)."""
        from .fem import solve_film_split_fem

        p = case.params
        if case.cover != "rigid":
            from . import ehl

            law = ehl.make_law("elastic" if case.cover == "elastic" else "viscoelastic",
                               self._ratio(case), self._de(case), case.modes, case.law)
            near = start.native if start is not None else None
            return ehl.solve_film_split_nip(
                p.h0, p.ca, p.es, thickness=p.thickness, material=law,
                speed_ratio=p.speed_ratio, re=p.re, extent=p.extent, mesh=self._mesh(case),
                cover_ends=str(case.numerics.get("cover_ends", self.default_cover_ends)),
                start=near if isinstance(near, ehl.DeformableFilmSplitResult) else None)
        guess = getattr(start.native, "meniscus", None) if start is not None else None
        # from a nearby meniscus (or afresh, if Newton fails from it); the mesh is rebuilt
        # to the fixed point, so the result does not depend on the way there
        return solve_film_split_fem(p.h0, p.ca, speed_ratio=p.speed_ratio, re=p.re,
                                    extent=p.extent, mesh=self._mesh(case), guess=guess)

    def _trace_film_split(self, case: Case, parameter: str, values: Sequence[float],
                          start: Result | None, on_result: OnResult) -> Trace:
        """The film split through ``values`` of a group of :meth:`continuable_for` (checked
        by :func:`trace`), each point from the previous one."""
        found, collect = _collector(lambda nip, wall: self._result(case, nip, wall), on_result)
        previous = start
        try:
            for value in values:
                point = case.replace(**{parameter: float(value)})
                collect(self._film_split(point, previous))
                previous = found[-1]
        except RollnipError as exc:
            return _partial(case, parameter, values, found, exc)
        return Trace(case, parameter, tuple(values), tuple(found), True, "",
                     _last_value(found, parameter))

    def trace(self, case: Case, parameter: str, values: Sequence[float],
              start: Result | None, on_result: OnResult) -> Trace:
        from . import ehl

        if self._outlet(case) == "film-split":
            return self._trace_film_split(case, parameter, values, start, on_result)
        # the groups this case follows (continuable_for) are checked by trace()
        p = case.params
        found, collect = _collector(lambda nip, wall: self._result(case, nip, wall), on_result)
        try:
            if parameter == "h0":  # rigid rolls: the coupled system with Es = 0
                guess = start.native if start is not None and case.cover != "rigid" else None
                nt = ehl.trace_nip(values, p.es, self._ratio(case), self._de(case), p.thickness,
                                   guess=guess, on_result=collect, **self._kwargs(case))
            else:
                first = start if start is not None else self.solve(case, None, None)
                nt = ehl.trace_parameter(first.native, parameter, values, on_result=collect)
        except RollnipError as exc:  # stopped, or a point the model refuses
            return _partial(case, parameter, values, found, exc)
        return Trace(case, parameter, tuple(values), tuple(found), nt.completed, nt.message,
                     _last_value(found, parameter), nt.folds)

    def resume(self, case: Case, state: np.ndarray) -> Result | None:
        from .ehl import resume_nip

        if self._outlet(case) == "film-split":  # its mesh is built around each meniscus
            return None

        t0 = time.perf_counter()
        p = case.params
        nip = resume_nip(state, p.h0, p.es, self._ratio(case), self._de(case), p.thickness,
                         **self._kwargs(case))
        return None if nip is None else self._result(case, nip, time.perf_counter() - t0)


    def independent_points(self, case: Case) -> bool:
        """The film split's traces solve point by point (each from the previous
        meniscus, or afresh), so a failed point does not end its branch."""
        return self._outlet(case) == "film-split"

#: every model, by name (the one place a model is added)
MODELS: dict[str, Model] = {"lubrication": LubricationModel(), "fem": FemModel()}


def numerics_keys() -> tuple[str, ...]:
    """Every numerics option some model knows (a case file's typo is caught by name)."""
    keys: dict[str, None] = {}
    for model in MODELS.values():
        keys.update(dict.fromkeys(getattr(model, "_numerics", {})))
    return tuple(keys)


def numerics_keys_by_model() -> str:
    """The numerics options of each model, for a message: ``lubrication: a, b; fem: c``."""
    return "; ".join(f"{name}: {', '.join(getattr(model, '_numerics', {}))}"
                     for name, model in MODELS.items())


def get_model(name: Any) -> Model:
    """The model called ``name`` (InputError naming ``model`` otherwise)."""
    model = MODELS.get(name) if isinstance(name, str) else None
    if model is None:
        raise InputError("model", f"unknown model {name!r}; choose one of {', '.join(MODELS)}")
    return model


def resolved_numerics(model: str, numerics: Mapping[str, Any]) -> dict[str, Any]:
    """The numerics in force: the model's defaults, overridden by those given (what a
    run's ``inputs.json`` records)."""
    return {**get_model(model).numerics_defaults, **numerics}


def cover_hint(cover: str, model: str) -> str:
    """Where a cover that this model lacks lives."""
    for other in MODELS.values():
        if other.name != model and cover in other.covers:
            flag = "fem" if other.name == "fem" else "lubrication"
            return f" (the {cover} cover belongs to the {other.name} model: --model {flag})"
    return ""


def si_cover_kind(model: str, cover: str) -> str:
    """Which stiffness an SI case's cover needs (:meth:`DimensionalCase.to_parameters`)."""
    if model == "fem" or cover == "layer":  # the layer is the 2D cover's linear limit
        return "rigid" if cover == "rigid" else "christensen"
    return cover


# -------------------------------------------------------------- the interface
def solve(case: Case, load: float | None = None, *, start: Result | None = None) -> Result:
    """Solve one nip: ``case`` at its gap, or, with ``load`` (W/(mu V) > 0), the gap that
    carries that load per unit width.

    ``start``: a solved nip of the same model and cover to start Newton from.
    Raises :class:`rollnip.InputError` (bad input, before any work) or
    :class:`rollnip.ConvergenceError` (no solution found).

    >>> import rollnip
    >>> res = rollnip.solve(rollnip.Case(cover="rigid", h0=1e-3))
    >>> round(res.q_star / 1e-3, 2)  # about 4 H0/3 for rigid rolls at a small gap
    1.33
    """
    if load is not None and case.cover == "rigid":
        raise InputError("load", "rigid rolls: the gap sets the load (at equal speeds the "
                                 "pressure is antisymmetric and carries none); give h0")
    _check_load(load)
    _check_capacity(case, load)
    try:
        return get_model(case.model).solve(case, load, start)
    except ConvergenceError as exc:
        raise _named(exc, "case" if load is None else "load") from None


def trace(case: Case, parameter: str, values: Sequence[float] | np.ndarray, *,
          start: Result | None = None, on_result: OnResult = None,
          raise_on_failure: bool = True) -> Trace:
    """Follow ``case`` through ``values`` of one group by continuation (natural steps,
    pseudo-arclength through folds, landing on every value).

    The trace starts at ``case`` itself (from ``start`` if given). ``on_result``
    receives each point as soon as it is solved. If the continuation stops early
    it raises :class:`rollnip.ConvergenceError` carrying the points reached in its
    ``trace`` attribute, or, with ``raise_on_failure=False``, returns the partial
    :class:`Trace` (``completed`` False, ``message`` says why).
    """
    model = get_model(case.model)
    if parameter not in model.continuable:
        raise InputError("parameter", f"the {model.name} model follows one of "
                                      f"{', '.join(model.continuable)}, not {parameter!r}")
    if parameter not in model.continuable_for(case):
        outlet = case.numerics.get("outlet", "submerged")
        raise InputError(parameter, f"this case ({case.model} model, {case.cover} cover, "
                                    f"{outlet} outlet) is traced in "
                                    f"{', '.join(model.continuable_for(case))}")
    vals = [float(v) for v in np.atleast_1d(np.asarray(values, dtype=float))]
    if not vals:
        raise InputError(parameter, "needs at least one value")
    for v in vals:  # every point is valid before any work
        if not math.isfinite(v):
            raise InputError(parameter, f"needs finite values, got {v}")
        case.replace(**{parameter: v})
    out = model.trace(case, parameter, vals, start, on_result)
    if not out.completed and raise_on_failure:
        err = _named(ConvergenceError(out.message, out.last_converged), parameter)
        err.trace = out  # type: ignore[attr-defined]
        raise err
    return out


def _named(exc: ConvergenceError, parameter: str) -> ConvergenceError:
    """The failure with the input it concerns first (``case: ...``, ``load: ...``),
    unless its message names one already; it keeps the points reached (``trace``)."""
    text = str(exc)
    head = text.split(":", 1)[0]
    if head.strip() in (*GROUP_NAMES, "case", "load", "n_cells", "mesh", "extent"):
        return exc
    err = ConvergenceError(f"{parameter}: {text}", exc.last_converged)
    if hasattr(exc, "trace"):
        err.trace = exc.trace  # type: ignore[attr-defined]
    return err


def independent_points(case: Case) -> bool:
    """Whether ``case``'s model solves the points of a trace one by one (a study then
    goes on past a failed point) rather than by continuation."""
    return get_model(case.model).independent_points(case)


def resume(case: Case, state: np.ndarray) -> Result | None:
    """Newton from a stored state vector of the same case (a study resuming a branch);
    None if the state does not fit or Newton does not converge from it."""
    return get_model(case.model).resume(case, np.asarray(state, dtype=float))
