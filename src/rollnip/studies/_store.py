"""Parameter studies: a grid of groups, solved branch by branch, stored point by point.

A study is a grid (the product of the values of each group) for one model and
cover. Its points are solved in **branches**: all points that differ only in the
branch axis (``h0`` when it is swept, else the first swept group the model follows), in
order, by
continuation. Branches are independent, so they run in parallel: in this process
(``serial``), in local worker processes (``processes``, the default), or on a Dask
cluster (``dask``: a local cluster of N workers, or an existing scheduler).

The **store** is a directory:

* ``study.json``: the study (model, cover, base groups, grid, numerics, branch axis)
  and the rollnip version that created it. A rerun must describe the same study.
* ``points/NNNNNN.npz``: one file per finished grid point (flat index in C order over
  the grid's groups), written atomically (temporary file + rename) as soon as the
  point is solved: status ``done`` or ``failed`` (with its reason), every scalar
  result, the fully resolved groups, the package version, the Newton statistics,
  the wall time, the profiles (x, p, h, d) and the solver state (to resume a branch).
* ``sweep.nc`` (netCDF, ``xarray.open_dataset`` reads it), ``sweep.csv`` and
  ``q_star.png``: derived from the point files at the end of a run, and again by
  ``rollnip plot``.

A rerun skips the points that are done, resumes each branch from its last finished
point, and retries failed points only when asked. A point file that cannot be read
stops the run with an error naming it; it is never overwritten silently.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import math
import os
import signal
import sys
import threading
import time
import uuid
import zipfile
from collections.abc import Callable, Generator, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._case import Case
from .._errors import InputError, RollnipError, StoreError
from .._io import (
    atomic_write_bytes,
    atomic_write_text,
    csv_text,
    jsonable,
    to_json,
    write_inputs,
    write_netcdf_grid,
)
from .._models import (
    available_memory,
    get_model,
    independent_points,
    resolved_numerics,
    resume,
    trace,
)
from .._params import GROUP_NAMES, NipParameters
from .._result import PROFILES, Result
from .._version import __version__
from ..numerics import progress, threads

SCALARS = ("q_star", "load", "p_max", "x_p_max", "h_min", "x_h_min", "residual_norm",
           "newton_iterations", "converged", "wall_time")
#: scalars written as integers in sweep.csv (True/False as 1/0)
INTEGER_SCALARS = ("newton_iterations", "converged")
#: scalars a model reports for some cases only (the outlet's: docs/guide.md, "Outputs"),
#: or that older stores lack (the inlet's pressure share): stored where present,
#: collected (NaN elsewhere) when any point has them
OPTIONAL_SCALARS = ("p_min", "x_p_min", "film_a", "film_b", "x_meniscus",
                    "inlet_pressure_share")
#: ``long_name`` and ``units`` of each variable of ``sweep.nc``: lengths in R, pressures
#: in mu V/R, the load in mu V, time in seconds; "1" is a pure number (docs/guide.md,
#: "Outputs")
NETCDF_VARIABLES = {
    "h0": ("H0/R: half the rolls' clearance (negative: an interference)", "1"),
    "es": ("elasticity number Es", "1"), "ratio": ("beta1/(beta0+beta1)", "1"),
    "de": ("Deborah number lambda V/R", "1"), "thickness": ("cover thickness L/R", "1"),
    "speed_ratio": ("speed ratio S = V_A/V_B", "1"),
    "re": ("Reynolds number rho V R/mu", "1"), "radius_ratio": ("R_A/R_B", "1"),
    "extent": ("inlet and outlet at x/R = -/+ extent", "1"),
    "ca": ("capillary number mu V/sigma", "1"),
    "status": ("0: not solved yet, 1: done, 2: failed", "1"),
    "q_star": ("flow q* = Q/(2 V R)", "1"), "load": ("load per unit width W/(mu V)", "1"),
    "p_max": ("peak pressure p R/(mu V)", "1"), "x_p_max": ("x/R of the peak pressure", "1"),
    "h_min": ("thinnest film h/R", "1"), "x_h_min": ("x/R of the thinnest film", "1"),
    "residual_norm": ("Newton's last residual norm", "1"),
    "newton_iterations": ("Newton iterations", "1"), "converged": ("1: converged", "1"),
    "wall_time": ("solve time", "s"),
    "p_min": ("smallest pressure p R/(mu V)", "1"), "x_p_min": ("x/R of p_min", "1"),
    "film_a": ("film on roll A far downstream, h/R", "1"),
    "film_b": ("film on roll B far downstream, h/R", "1"),
    "x_meniscus": ("x/R of the meniscus", "1"),
    "inlet_pressure_share": ("pressure at x = -0.9 extent over p_max", "1"),
    "x": ("x/R along the nip", "1"), "p": ("pressure on roll A, p R/(mu V)", "1"),
    "h": ("film thickness h/R", "1"), "deflection": ("cover deflection / R", "1"),
}
ENGINES = ("serial", "processes", "dask")
STATUS_CODES = {"missing": 0, "done": 1, "failed": 2}


# --------------------------------------------------------------------------- study
def parse_values(name: str, text: str | float | Sequence[float],
                 max_values: int | None = None, *, one: bool = False) -> list[float]:
    """The values of one group: a number ``a``, a list ``a,b,c``, a range ``START:STOP:N``
    (N evenly spaced values, ends included) or ``START:STOP:N:log`` (N log-spaced values,
    ends included; both ends > 0, or both < 0).

    Anything else (no value, NaN, a range with an infinite end or N < 1) is an
    :class:`InputError` naming ``name``. Infinity in a list is left to the group's own
    check (``de = inf`` is an elastic cover). More than ``max_values`` values is an
    :class:`InputError` too, found before any list is built (a range's N is read first).
    ``one``: the group takes one value (a solve), so a message asks for a number only.
    """
    usage = "give a number" if one else _USAGE
    items = text if isinstance(text, (list, tuple)) else [text]
    for v in items:
        if isinstance(v, bool):  # TOML's true / false are no numbers here
            raise InputError(name, f"expected a number, got {v!r}")
    if isinstance(text, (int, float)):
        values = [float(text)]
    elif isinstance(text, str):
        values = _parse_text(name, text, max_values, usage)
    else:
        try:
            values = [float(v) for v in text]
        except (TypeError, ValueError):
            raise InputError(name, f"expected a list of numbers, got {text!r}") from None
    if not values:
        raise InputError(name, f"has no value; {usage}")
    if any(math.isnan(v) for v in values):
        raise InputError(name, f"NaN is not a value; got {text!r}")
    _check_count(name, len(values), max_values)
    return values


def _check_count(name: str, n: int, max_values: int | None) -> None:
    if max_values is not None and n > max_values:
        raise InputError(name, f"{n} values are more than the {max_values} points a study "
                               "may have here; give fewer values or --max-points N")
    if max_values is None and n > MAX_VALUES:
        raise InputError(name, f"{n} values are more than {MAX_VALUES} (a range START:STOP:N "
                               "of a study)")


#: the most values :func:`parse_values` makes when no limit is given
MAX_VALUES = 10_000_000
#: the largest study of each model unless ``--max-points`` says otherwise (on 2 cores at
#: the measured cost per point, :data:`COSTS`: a few minutes of the submerged 2D nip on
#: its coarse mesh, half an hour of the film split on a cover)
MAX_POINTS = {"lubrication": 100_000, "fem": 2_000}
#: measured cost of a study on this project's 2-core machine (shared, so +-2x), per
#: process [s]: start (imports, loading the kept kernels, tables and plot), each
#: branch's first point (a continuation from a start gap), each further point, and
#: writing the tables per point. Lubrication: 5-17 ms per point along a branch (164 to
#: 10,000 sls points), 0.2 s per branch start, 3.5 s of tables for 10,000
#: points. 2D model, coarse mesh, ``rollnip sweep`` after its first line (the kernels'
#: executables kept): the coupled nip over 31 gaps 3.3-4.6 s (elastic), rigid rolls over
#: 5 gaps 2.3 s, the film split over 4 gaps 5.3 s (rigid rolls) and 7.1 s (elastic
#: cover); the first 2D run compiles the kernels (:data:`FEM_COMPILE`). The default mesh
#: costs ~2.5x, the fine ~10x
COSTS = {"lubrication": (1.5, 0.2, 0.008, 3.5e-4), "fem": (2.0, 1.0, 0.05, 1e-3),
         "fem-rigid": (2.0, 0.3, 0.05, 1e-3), "fem-film-split": (2.0, 2.0, 0.5, 1e-3),
         "fem-film-split-cover": (2.0, 3.5, 0.8, 1e-3)}
FEM_MESH_COST = {"coarse": 1.0, "default": 2.5, "fine": 10.0}
#: compiling the 2D model's kernels where the kernel cache keeps none (the first 2D run
#: on a machine, or with another cache) [s]; each process compiles them at once.
#: Measured with the COSTS above (coarse mesh, whole sweeps after the first line, kept
#: executables): the elastic Fig. 5 curve (31 points) 12.9 s with an empty cache against
#: 3.3 s, rigid rolls (5 points) 15.7 s against 2.3 s; the rigid and the elastic film
#: split (4 points) 5.3 and 7.1 s warm
FEM_COMPILE = 12.0
#: starting a local Dask cluster of 2 workers [s] (measured: the 63-point sls study took
#: 4.4 s with ``--workers 2`` against 2.0 s in local processes)
DASK_LOCAL_START = 2.5
#: profile nodes of a stored point of the 2D model, by mesh (at most)
FEM_PROFILE_NODES = {"coarse": 161, "default": 321, "fine": 641}


def branch_axis(grid: Mapping[str, Sequence[float]],
                continuable: Sequence[str] = ("h0",)) -> str:
    """The branch axis of a grid: ``h0`` when it is swept, else the first swept group a
    model can follow (``continuable``), else the first swept group (which the study
    then refuses, naming it)."""
    swept = [k for k, v in grid.items() if len(v) > 1]
    if "h0" in swept:
        return "h0"
    followed = [k for k in swept if k in continuable]
    return (followed or swept or list(grid) or ["h0"])[0]


def grid_shape(grid: Mapping[str, Sequence[float]], continuable: Sequence[str] = ("h0",)
               ) -> tuple[int, int, str]:
    """(points, branches, branch axis) of a grid, without building it."""
    sizes = {k: len(v) for k, v in grid.items()}
    points = math.prod(sizes.values())
    axis = branch_axis(grid, continuable)
    return points, points // max(sizes.get(axis, 1), 1), axis


def estimate_seconds(model: str, cover: str, numerics: Mapping[str, Any], points: int,
                     branches: int, processes: int = 1) -> float:
    """Wall time of a study from the measured costs (:data:`COSTS`), ``processes`` at once."""
    key = model
    if model == "fem":
        split = numerics.get("outlet", "submerged") == "film-split"
        key = {(False, True): "fem-rigid", (False, False): "fem",
               (True, True): "fem-film-split",
               (True, False): "fem-film-split-cover"}[split, cover == "rigid"]
    start, per_branch, per_point, tables = COSTS.get(key, COSTS["fem"])
    factor = FEM_MESH_COST.get(str(numerics.get("mesh", "coarse")), 1.0) if model == "fem" \
        else max(1.0, float(numerics.get("n_cells", 400)) / 400.0)
    work = factor * (branches * per_branch + max(points - branches, 0) * per_point)
    return start + work / max(1, min(processes, branches)) + points * tables


def describe_seconds(seconds: float) -> str:
    """``about 40 s``, ``about 12 min``, ``about 3.5 h``, ``about 2 days``."""
    if seconds < 60.0:
        return f"about {max(1, round(seconds))} s"
    if seconds < 3600.0:
        return f"about {round(seconds / 60.0)} min"
    if seconds < 2 * 86400.0:
        return f"about {seconds / 3600.0:.2g} h"
    return f"about {seconds / 86400.0:.3g} days"


def check_grid(model: str, cover: str, numerics: Mapping[str, Any],
               grid: Mapping[str, Sequence[float]], processes: int,
               max_points: int | None = None) -> None:
    """Refuse, before any work, a grid with more points than the model's limit
    (:data:`MAX_POINTS`, or ``max_points``) or whose tables would not fit in memory
    (InputError naming ``grid``). What it costs is :func:`cost_line`'s, once the store
    says which points are left."""
    points, branches, _ = grid_shape(grid, get_model(model).continuable)
    limit = MAX_POINTS.get(model, min(MAX_POINTS.values())) if max_points is None \
        else max_points
    seconds = estimate_seconds(model, cover, numerics, points, branches, processes)
    sizes = " x ".join(f"{k} {len(v)}" for k, v in grid.items() if len(v) > 1) or "one point"
    if points > limit:
        flag = "a larger --max-points" if max_points is not None else "--max-points N"
        raise InputError("grid", f"{points} points ({sizes}) are more than the {limit} a "
                                 f"{model} study may have ({describe_seconds(seconds)} on "
                                 f"{processes} process{'es' if processes > 1 else ''}); "
                                 f"give fewer values, or {flag} to run it anyway")
    nodes = FEM_PROFILE_NODES.get(str(numerics.get("mesh", "coarse")), 641) \
        if model == "fem" else int(numerics.get("n_cells", 400)) + 1
    need = 2.0 * points * nodes * len(PROFILES) * 8.0  # the tables' profiles, and a copy
    available = available_memory()
    if available is not None and need > available:
        raise InputError("grid", f"the tables of {points} points of {nodes} profile nodes "
                                 f"would need {need / 1e9:.3g} GB, more than the "
                                 f"{available / 1e9:.3g} GB available; give fewer values "
                                 "(or fewer n_cells)")


def cost_line(model: str, cover: str, numerics: Mapping[str, Any], points: int,
              branches: int, todo: int, todo_branches: int, processes: int = 1,
              start: float = 0.0, compiling: float = 0.0) -> str:
    """What a study costs, e.g. ``51 points in 3 branches, about 2 s``: the estimate for
    the ``todo`` points (in ``todo_branches`` branches) still to solve, plus ``start``
    seconds (a local Dask cluster's, :data:`DASK_LOCAL_START`) and ``compiling`` seconds
    (the 2D kernels', :data:`FEM_COMPILE`, said so), and how many of the ``points`` are
    stored already."""
    head = (f"{points} point{'s' if points != 1 else ''} in {branches} "
            f"branch{'es' if branches != 1 else ''}")
    if todo == 0:
        return f"{head}, all stored already: nothing to solve"
    if todo < points:
        head += f", {points - todo} stored already"
    seconds = start + compiling + estimate_seconds(model, cover, numerics, todo,
                                                   todo_branches, processes)
    compile_time = describe_seconds(compiling).removeprefix("about ")
    first = f" ({compile_time} of it compiling the 2D kernels, once)" if compiling > 0.0 \
        else ""
    return f"{head}, {describe_seconds(seconds)}{first}"


_USAGE = "give a number, a list a,b,c or a range START:STOP:N (START:STOP:N:log)"


def _parse_text(name: str, text: str, max_values: int | None = None,
                usage: str = _USAGE) -> list[float]:
    s = text.strip()
    if not s:
        raise InputError(name, f"is empty; {usage}")
    if ":" not in s:
        entries = [v.strip() for v in s.split(",")]
        if "" in entries:
            raise InputError(name, f"a list has an empty entry (two commas, or one at an "
                                   f"end); got {text!r}")
        try:
            return [float(v) for v in entries]
        except ValueError:
            raise InputError(name, f"{usage}; got {text!r}") from None
    parts = [p.strip() for p in s.split(":")]
    if len(parts) not in (3, 4) or (len(parts) == 4 and parts[3].lower() != "log"):
        raise InputError(name, f"a range is START:STOP:N or START:STOP:N:log; got {text!r}")
    try:
        start, stop = float(parts[0]), float(parts[1])
    except ValueError:
        raise InputError(name, f"the ends of a range START:STOP:N are numbers; "
                               f"got {text!r}") from None
    try:
        n_value = float(parts[2])
    except ValueError:
        n_value = math.nan
    if not n_value.is_integer():
        raise InputError(name, f"N in START:STOP:N is a whole number of values; got "
                               f"{parts[2]!r} in {text!r}")
    n = int(n_value)
    if n < 1:
        raise InputError(name, f"a range needs N >= 1 values, got N = {n} in {text!r}")
    _check_count(name, n, max_values)  # before the values are made
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise InputError(name, f"the ends of a range must be finite numbers; got {text!r}")
    if len(parts) == 4:
        if not ((start > 0 and stop > 0) or (start < 0 and stop < 0)):
            raise InputError(name, f"a log range needs both ends > 0 (or both < 0); "
                                   f"got {text!r}")
        grid = np.geomspace(start, stop, n)
    else:
        grid = np.linspace(start, stop, n)
    grid[0] = start
    if n > 1:
        grid[-1] = stop
    # 12 significant digits: -5e-4, not -0.0005000000000000004 (so .sel(h0=-5e-4) finds it)
    return [float(f"{v:.12g}") for v in grid]


def check_scheduler(address: str) -> str:
    """A Dask scheduler address, checked before any work: ``tcp://HOST:PORT`` (also
    ``tls``, ``ws``, ``wss``, ``ucx``; ``HOST:PORT`` means tcp). Anything else is an
    :class:`InputError` naming ``scheduler``. Returns the address with its scheme."""
    hint = "expected tcp://HOST:PORT, e.g. tcp://127.0.0.1:8786"
    text = address.strip()
    if not text:
        raise InputError("scheduler", f"is empty; {hint}")
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "tcp", text
    scheme = scheme.lower()
    if scheme not in ("tcp", "tls", "ws", "wss", "ucx"):
        raise InputError("scheduler", f"{hint} (the schemes are tcp, tls, ws, wss, ucx); "
                                      f"got {address!r}")
    from urllib.parse import urlsplit

    try:
        url = urlsplit(f"{scheme}://{rest}")
        host, port = url.hostname, url.port
    except ValueError:
        host, port = None, None
    if not host or port is None or port == 0 or url.path or url.query or url.fragment:
        raise InputError("scheduler", f"{hint}; got {address!r}")
    return f"{scheme}://{rest}"


@dataclass(frozen=True)
class StudySpec:
    """What a study computes: model, cover, base groups, the grid and numerics."""

    cover: str
    grid: dict[str, tuple[float, ...]]
    #: None (the default): the base case in the model's own domain (extent 0.25, 2D 0.3)
    base: NipParameters = None  # type: ignore[assignment]
    model: str = "lubrication"
    numerics: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        model = get_model(self.model)
        if self.base is None:
            object.__setattr__(self, "base", NipParameters(extent=model.default_extent))
        grid = {}
        for name, values in self.grid.items():
            if name not in GROUP_NAMES:
                raise InputError(name, f"is not a group; known: {', '.join(GROUP_NAMES)}")
            vals = tuple(float(v) for v in values)
            if not vals:
                raise InputError(name, "has no values")
            if len(set(vals)) != len(vals):
                twice = next(v for i, v in enumerate(vals) if v in vals[:i])
                raise InputError(name, f"lists the value {twice:g} twice")
            grid[name] = vals
        object.__setattr__(self, "grid", grid)
        first = self.case(0)
        followed = model.continuable_for(first)
        if self.axis not in followed:
            raise InputError(self.axis, f"cannot be the branch axis of the {model.name} "
                                        f"model's {first.cover} cover with the "
                                        f"{first.numerics.get('outlet', 'submerged')} outlet; "
                                        f"sweep one of {', '.join(followed)}")
        for i in range(self.size):  # every point is a valid case before any work
            self.case(i)

    @property
    def dims(self) -> tuple[str, ...]:
        return tuple(self.grid)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for v in self.grid.values())

    @property
    def size(self) -> int:
        return int(np.prod(self.shape)) if self.grid else 1

    @property
    def axis(self) -> str:
        return branch_axis(self.grid, get_model(self.model).continuable)

    def coords(self, index: int) -> dict[str, float]:
        if not self.grid:
            return {}
        idx = np.unravel_index(index, self.shape)
        return {n: self.grid[n][int(i)] for n, i in zip(self.dims, idx, strict=True)}

    def params(self, index: int) -> NipParameters:
        return self.base.replace(**self.coords(index))

    def case(self, index: int) -> Case:
        """The :class:`rollnip.Case` of one grid point (validated)."""
        p = self.params(index)
        groups: dict[str, Any] = p.as_dict()
        return Case(model=self.model, cover=self.cover, numerics=self.numerics, **groups)

    def branches(self) -> list[list[int]]:
        """Flat indices of each branch, in the order the axis values are given."""
        if self.axis not in self.grid:
            return [[i] for i in range(self.size)]
        k = self.dims.index(self.axis)
        others = [range(n) for j, n in enumerate(self.shape) if j != k]
        out = []
        for combo in itertools.product(*others):
            idx = list(combo)
            branch = []
            for a in range(self.shape[k]):
                full = idx[:k] + [a] + idx[k:]
                branch.append(int(np.ravel_multi_index(full, self.shape)))
            out.append(branch)
        return out

    def to_dict(self) -> dict[str, Any]:
        return {"model": self.model, "cover": self.cover, "base": self.base.as_dict(),
                "grid": {k: list(v) for k, v in self.grid.items()}, "axis": self.axis,
                "numerics": dict(self.numerics)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> StudySpec:
        return cls(cover=data["cover"], grid={k: tuple(v) for k, v in data["grid"].items()},
                   base=NipParameters(**data["base"]), model=data["model"],
                   numerics=dict(data.get("numerics", {})))


# --------------------------------------------------------------------------- store
class StudyStore:
    """The study directory: ``study.json`` and one ``points/NNNNNN.npz`` per point.

    ``parameter`` is what the user called the directory (``out`` for ``rollnip sweep``,
    ``study`` for ``rollnip plot``): every error about the store starts with it."""

    def __init__(self, directory: Path | str, parameter: str = "study") -> None:
        self.directory = Path(directory)
        self.points_dir = self.directory / "points"
        self.parameter = parameter
        self._lock_fd: int | None = None

    def error(self, message: str) -> StoreError:
        """A :class:`StoreError` about this store, naming its parameter."""
        return StoreError(f"{self.parameter}: {message}")

    # -- the study description
    def create_or_check(self, spec: StudySpec) -> None:
        """Write ``study.json`` for a new store, or check that the store holds ``spec``.
        Call it with the store locked (:meth:`lock`): two runs never both create it."""
        path = self.directory / "study.json"
        if self.points_dir.exists() and not self.points_dir.is_dir():
            raise self.error(f"{self.points_dir} is not a directory: not a rollnip study "
                             "store, or a damaged one; refusing to overwrite")
        if path.exists() or path.is_symlink():
            existing = self.spec()
            if existing.to_dict() != spec.to_dict():
                raise self.error(f"{self.directory} holds a different study (see its "
                                 "study.json); choose another --out directory or remove it")
            return
        if self.points_dir.exists() and any(self.points_dir.iterdir()):
            raise self.error(f"{self.directory} has point files but no study.json: not a "
                             "rollnip study store, or a damaged one; refusing to overwrite")
        try:
            self.points_dir.mkdir(parents=True, exist_ok=True)
            atomic_write_text(path, to_json({"rollnip_version": __version__,
                                             "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                                             "study": spec.to_dict()}) + "\n")
        except OSError as exc:
            raise self.error(f"cannot write into {self.directory}: "
                             f"{exc.strerror or type(exc).__name__}") from None

    def spec(self) -> StudySpec:
        path = self.directory / "study.json"
        if not path.exists():
            raise self.error(f"{self.directory} is not a rollnip study (no study.json)")
        try:
            data = json.loads(path.read_text())
            return StudySpec.from_dict(data["study"])
        except (json.JSONDecodeError, KeyError, TypeError, UnicodeDecodeError) as exc:
            raise self.error(f"{path} is corrupt ({type(exc).__name__}: {exc}); "
                             "it is left as it is") from None
        except OSError as exc:
            raise self.error(f"cannot read {path}: "
                             f"{exc.strerror or type(exc).__name__}") from None
        except InputError as exc:
            raise self.error(f"{path} describes an invalid study: {exc}") from None

    # -- one run at a time
    def prepare(self) -> None:
        """Create the directory if needed, checked (:func:`rollnip._io.prepare_directory`:
        not a file, not under a file, writable), before the lock and any work."""
        from .._io import prepare_directory

        prepare_directory(self.directory, self.parameter)

    def lock(self) -> None:
        """Take the store for this process, atomically, before anything in it is created
        or checked: an exclusive ``flock`` on ``study.lock`` (which also holds the pid),
        kept until :meth:`unlock` (the kernel drops it if the process dies). A second run
        is refused at once (:class:`InputError` naming the parameter, with the pid of the
        run that holds it); it never waits. A lock file left by a process that no longer
        runs holds no lock: it is taken over, and the temporary files of that run, never
        valid data, are removed."""
        import fcntl

        if self._lock_fd is not None:
            return
        path = self.directory / "study.lock"
        for _ in range(20):
            try:
                fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            except IsADirectoryError:
                raise InputError(self.parameter, f"{path} is a directory, not the lock file "
                                                 "of a study run; remove it") from None
            except OSError as exc:
                raise InputError(self.parameter, f"cannot open the lock file {path}: "
                                                 f"{exc.strerror or type(exc).__name__}"
                                 ) from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                pid = _lock_owner(fd)
                os.close(fd)
                raise InputError(self.parameter, f"{self.directory} is in use by another run "
                                                 f"(pid {pid}); wait for it or stop it"
                                 ) from None
            except OSError as exc:  # e.g. a file system without locks
                os.close(fd)
                raise InputError(self.parameter, f"cannot lock {path}: "
                                                 f"{exc.strerror or type(exc).__name__}"
                                 ) from None
            try:  # the run that held it may have removed it meanwhile: lock the new one
                here = os.stat(path)
                mine = os.fstat(fd)
                same = (here.st_ino, here.st_dev) == (mine.st_ino, mine.st_dev)
            except OSError:
                same = False
            if not same:
                os.close(fd)
                continue
            try:
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
            except OSError as exc:
                os.close(fd)
                raise InputError(self.parameter, f"cannot write the lock file {path}: "
                                                 f"{exc.strerror or type(exc).__name__}"
                                 ) from None
            self._lock_fd = fd
            break
        else:
            raise InputError(self.parameter, f"cannot lock {path}: it keeps changing")
        if self.points_dir.is_dir():
            for tmp in self.points_dir.glob(".*.tmp"):
                tmp.unlink(missing_ok=True)

    def unlock(self) -> None:
        """Release the store: remove ``study.lock`` while still holding it, then unlock
        (a run waiting on the removed file sees that and locks the new one)."""
        import fcntl

        fd, self._lock_fd = self._lock_fd, None
        if fd is None:
            return
        with contextlib.suppress(OSError):
            (self.directory / "study.lock").unlink(missing_ok=True)
        with contextlib.suppress(OSError):
            fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)

    # -- points
    def point_path(self, index: int) -> Path:
        return self.points_dir / f"{index:06d}.npz"

    def write_point(self, record: dict[str, Any]) -> None:
        import io

        arrays = {k: np.asarray(v) for k, v in record.items()
                  if isinstance(v, np.ndarray)}
        meta = {k: v for k, v in record.items() if not isinstance(v, np.ndarray)}
        buf = io.BytesIO()
        arrays["meta"] = np.array(json.dumps(jsonable(meta)))
        np.savez(buf, **arrays)  # type: ignore[arg-type]
        atomic_write_bytes(self.point_path(int(record["index"])), buf.getvalue())
        for observer in _WRITTEN:
            observer(record)

    def read_point(self, index: int, arrays: bool = True) -> dict[str, Any]:
        path = self.point_path(index)
        try:
            with np.load(path, allow_pickle=False) as data:
                rec: dict[str, Any] = json.loads(str(data["meta"]))
                if arrays:
                    for k in data.files:
                        if k != "meta":
                            rec[k] = data[k]
        except FileNotFoundError:
            raise
        except (OSError, ValueError, KeyError, TypeError, zipfile.BadZipFile, EOFError,
                json.JSONDecodeError) as exc:
            raise self.error(f"{path} is corrupt or truncated ({type(exc).__name__}); it is "
                             "left as it is: move it away to recompute that point") from None
        if (not isinstance(rec, dict) or rec.get("index") != index
                or rec.get("status") not in ("done", "failed")):
            raise self.error(f"{path} does not hold point {index} of this study; it is left "
                             "as it is: move it away to recompute that point")
        if isinstance(rec.get("params"), dict):  # JSON spells inf (De, Ca) as a string
            rec["params"] = {k: float(v) if v in ("inf", "-inf", "nan") else v
                             for k, v in rec["params"].items()}
        return rec

    def indices(self) -> list[int]:
        """Flat indices of the stored point files, in order."""
        if not self.points_dir.exists():
            return []
        return sorted(int(p.stem) for p in self.points_dir.glob("*.npz") if p.stem.isdigit())

    def statuses(self) -> dict[int, str]:
        """Status of every stored point (reads the small metadata of each file)."""
        return {i: self.read_point(i, arrays=False)["status"] for i in self.indices()}


def _lock_owner(fd: int) -> str:
    """The pid written in a lock file another run holds (it writes it just after taking
    the lock: a moment's wait for it), or "unknown"."""
    for _ in range(20):
        try:
            text = os.pread(fd, 64, 0).decode(errors="replace").strip()
        except OSError:
            break
        if text.isdigit():
            return text
        time.sleep(0.01)
    return "unknown"


# --------------------------------------------------------------------------- solving
def solve_branch(spec_dict: dict[str, Any], indices: Sequence[int],
                 start: tuple[int, np.ndarray] | None = None,
                 directory: str | None = None, run_id: str = "") -> list[dict[str, Any]]:
    """Solve the points ``indices`` of one branch in order, by continuation along the
    study's axis (:func:`rollnip.trace`, the same for every model).

    ``start``: (index, state) of an already finished point of the branch to continue
    from (one Newton solve confirms it). With ``directory`` each point is written to
    the store as soon as it is solved. Returns the records (also of failed points).
    Runs in a worker: plain arguments, no shared state. In a worker process (local or
    Dask) its solves take one core (:func:`rollnip.numerics.threads.limited`):
    the other workers have the others.
    """
    import multiprocessing

    with threads.limited(1 if multiprocessing.parent_process() is not None else None):
        return _solve_branch(spec_dict, indices, start, directory, run_id)


def _solve_branch(spec_dict: dict[str, Any], indices: Sequence[int],
                  start: tuple[int, np.ndarray] | None, directory: str | None,
                  run_id: str) -> list[dict[str, Any]]:
    spec = StudySpec.from_dict(spec_dict)
    store = StudyStore(directory) if directory else None
    records: list[dict[str, Any]] = []
    todo = list(indices)

    def emit(rec: dict[str, Any]) -> None:
        records.append(rec)
        if store is not None:
            store.write_point(rec)

    def on_result(res: Result) -> None:
        emit(_record(spec, todo[len(records)], res, run_id))

    pending = list(todo)
    while pending:
        message, before = "", len(records)
        try:
            first, guess = spec.case(pending[0]), None
            if start is not None and before == 0:
                resumed = resume(spec.case(start[0]), start[1])
                if resumed is not None:
                    first, guess = resumed.case, resumed
            values = [getattr(spec.params(i), spec.axis) for i in pending]
            branch = trace(first, spec.axis, values, start=guess, on_result=on_result,
                           raise_on_failure=False)
            message = "" if branch.completed else branch.message
        except RollnipError as exc:
            message = str(exc)
        pending = pending[len(records) - before:]
        if not pending:
            break
        if not independent_points(spec.case(pending[0])):
            # a continuation: the first point missed has the reason, the points beyond
            # were not reached
            stop = pending[0]
            emit(_failed_record(spec, stop, message, run_id))
            for index in pending[1:]:
                emit(_failed_record(spec, index, f"not reached: the branch stopped at "
                                                 f"point {stop}", run_id))
            break
        # points solved one by one: this one failed, the branch goes on from the next
        emit(_failed_record(spec, pending[0], message, run_id))
        pending = pending[1:]
    return records


def _failed_record(spec: StudySpec, index: int, message: str, run_id: str) -> dict[str, Any]:
    """A point its branch did not reach (or could not solve), with the reason."""
    return {"index": index, "status": "failed", "reason": message or "not reached",
            "params": spec.params(index).as_dict(), "rollnip_version": __version__,
            "run_id": run_id, "wall_time": 0.0}


def _record(spec: StudySpec, index: int, res: Result, run_id: str) -> dict[str, Any]:
    """A solved point: its groups, every scalar, the profiles and the solver state."""
    s = res.summary()
    record = {"index": index, "status": "done", "reason": "",
              "params": spec.params(index).as_dict(), "rollnip_version": __version__,
              "run_id": run_id, "wall_time": res.wall_time,
              **{k: s[k] for k in SCALARS if k in s},
              **{k: s[k] for k in OPTIONAL_SCALARS if s.get(k) is not None},
              **{k: np.asarray(getattr(res, k)) for k in PROFILES}}
    if res.state is not None:
        record["state"] = res.state
    return record


@dataclass(frozen=True)
class StudyResult:
    """How a run of a study ended."""

    directory: Path
    total: int
    done: int
    failed: int
    skipped: int
    #: points attempted by this run (solved or failed now)
    computed: int
    wall_time: float
    files: dict[str, Path]
    failures: dict[int, str]
    #: points this run solved (``computed`` less those that failed now)
    solved: int = 0
    #: of the ``skipped`` points, those stored as failed (not retried)
    skipped_failed: int = 0
    #: the largest inlet pressure share of the stored points (``Result.
    #: inlet_pressure_share``) and its point index; None where no point reports one
    inlet_share: tuple[float, int] | None = None

    @property
    def completed(self) -> bool:
        return self.done == self.total


POLL = 0.25            # s between two looks at points/ while the workers solve
CONNECT_TIMEOUT = 5.0  # s to reach a Dask scheduler
STOP_TIMEOUT = 1.0     # s a stopped worker gets to exit before SIGKILL


class StudyInterrupted(KeyboardInterrupt):
    """A run stopped by Ctrl-C (SIGINT) or SIGTERM. By the time it is raised the workers
    are stopped and the store released: the finished points are kept, and the same run
    again resumes. ``exit_code`` is 128 + the signal number: 130 (SIGINT), 143 (SIGTERM).
    """

    def __init__(self, signum: int, directory: Path, stored: int, total: int) -> None:
        self.signum = int(signum)
        self.directory = directory
        self.stored = stored
        name = signal.Signals(self.signum).name
        super().__init__(f"interrupted ({name}); {stored} of {total} points stored in "
                         f"{directory}: run again to resume")

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


class _Stop(KeyboardInterrupt):
    """Raised in the main thread by the signal handlers of :class:`_Signals`."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class _Signals:
    """While a study runs (main thread only): SIGINT and SIGTERM raise :class:`_Stop`
    once; later ones are ignored while the run stops its workers and releases the store.
    A signal ignored on entry (``nohup``, a background job) stays ignored."""

    def __init__(self) -> None:
        self.old: dict[int, Any] = {}
        self.signum: int | None = None

    def __enter__(self) -> _Signals:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                old = signal.getsignal(sig)
                if old is not signal.SIG_IGN:
                    self.old[sig] = old
                    signal.signal(sig, self._handle)
        return self

    def _handle(self, signum: int, frame: Any) -> None:
        if self.signum is None:
            self.signum = signum
            # if this exception is swallowed (raised inside a native callback), the
            # continuation raises it again at its next step
            progress.stop_at_next_step(_Stop(signum))
            raise _Stop(signum)

    def __exit__(self, *exc: object) -> None:
        progress.clear_stop()
        for sig, old in self.old.items():
            signal.signal(sig, old if old is not None else signal.SIG_DFL)


def run_study(spec: StudySpec, directory: Path | str, *, engine: str = "processes",
              workers: int | None = None, scheduler: str | None = None,
              retry_failed: bool = False, progress: bool = True, plot: bool = True,
              on_branch: Callable[[list[dict[str, Any]]], None] | None = None,
              on_start: Callable[[int, int], None] | None = None) -> StudyResult:
    """Run (or resume) a study into ``directory``; see the module docstring.

    ``progress``: points done on stderr (a bar on a terminal, else a line per ~10%).
    ``on_start(points, branches)``: called once the store is locked and checked, before
    any work, with the points (and their branches) this run will solve.
    Ctrl-C (SIGINT) or SIGTERM stops the workers (within about a second), keeps the
    finished points, releases the store and raises :class:`StudyInterrupted` (a
    ``KeyboardInterrupt``; exit code 130 or 143). Worker processes also end if this
    process dies.
    """
    if engine not in ENGINES:
        raise InputError("engine", f"must be one of {', '.join(ENGINES)}, got {engine!r}")
    if workers is not None and workers < 1:
        raise InputError("workers", f"must be >= 1, got {workers}")
    if scheduler is not None:
        scheduler = check_scheduler(scheduler)
        if engine != "dask":
            raise InputError("scheduler", f"needs the dask engine, not {engine}")
    t0 = time.perf_counter()
    store = StudyStore(directory, "out")
    with _Signals() as signals:
        client = None
        try:
            if scheduler is not None:  # reachable before anything is written
                client = _connect(scheduler)
            store.prepare()
            store.lock()  # before anything in the directory is created or checked
            try:
                store.create_or_check(spec)
                result = _run_locked(spec, store, engine, workers, scheduler, client,
                                     retry_failed, progress, plot, on_branch, on_start, t0,
                                     signals)
            finally:
                store.unlock()
            if signals.signum is not None:  # its exception was swallowed (a GC callback)
                raise _Stop(signals.signum)
            return result
        except StudyInterrupted:
            raise
        except KeyboardInterrupt as exc:
            raise StudyInterrupted(getattr(exc, "signum", signal.SIGINT), store.directory,
                                   len(store.indices()), spec.size) from None
        finally:
            if client is not None:  # a remote scheduler's: its errors are no news
                _close(client, quietly=True)


def _connect(scheduler: str) -> Any:
    try:
        from dask.distributed import Client
    except ImportError:
        raise InputError("engine", "the dask engine needs dask.distributed: "
                                   "pip install 'rollnip[dask]'") from None
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError, ValueError) as exc:
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise InputError("scheduler", f"cannot reach the Dask scheduler at {scheduler}: "
                                      f"{reason}") from None


def _run_locked(spec: StudySpec, store: StudyStore, engine: str, workers: int | None,
                scheduler: str | None, client: Any, retry_failed: bool, progress: bool, plot: bool,
                on_branch: Callable[[list[dict[str, Any]]], None] | None,
                on_start: Callable[[int, int], None] | None, t0: float,
                signals: _Signals) -> StudyResult:
    status = store.statuses()
    skip = {i for i, s in status.items() if s == "done" or (s == "failed" and not retry_failed)}
    tasks = []
    for branch in spec.branches():
        todo = [i for i in branch if i not in skip]
        if not todo:
            continue
        before = [i for i in branch[: branch.index(todo[0])] if status.get(i) == "done"]
        start = None
        if before:
            rec = store.read_point(before[-1])
            start = (before[-1], rec["state"])
        tasks.append((todo, start))
    n_todo = sum(len(t[0]) for t in tasks)
    if on_start is not None:
        on_start(n_todo, len(tasks))
    # the store is readable: this run's inputs (a refused run leaves those of the last)
    try:
        spec_inputs = {**spec.to_dict(),
                       "numerics": resolved_numerics(spec.model, spec.numerics)}
        write_inputs(store.directory, {"command": "sweep", **spec_inputs, "engine": engine,
                                       "workers": workers, "scheduler": scheduler,
                                       "retry_failed": retry_failed})
    except OSError as exc:
        raise store.error(f"cannot write into {store.directory}: "
                          f"{exc.strerror or type(exc).__name__}") from None
    run_id = uuid.uuid4().hex[:12]
    bar = _Progress(n_todo, progress)
    watch = _Watch(store, [i for t in tasks for i in t[0]], bar)
    computed = solved = 0
    failed = True
    try:
        with contextlib.closing(_execute(spec, tasks, store, engine, workers, client, run_id,
                                         watch)) as events:
            for records in events:
                if signals.signum is not None:  # its exception was swallowed
                    raise _Stop(signals.signum)
                if not records:  # a tick while the workers solve
                    watch.poll()
                    continue
                computed += len(records)
                solved += sum(r.get("status") == "done" for r in records)
                watch.add(records)
                if on_branch is not None:
                    on_branch(records)
        failed = False
    except KeyboardInterrupt:  # a signal: out at once (rollnip plot draws what is stored)
        failed = False
        raise
    finally:
        bar.close()
        if failed:  # an error: the tables of what is stored, no plots
            with contextlib.suppress(RollnipError):
                write_tables(store, plot=False)
    collected = collect(store)
    files = write_tables(store, plot=plot, collected=collected)
    _, data, reasons = collected
    shares = data.get("inlet_pressure_share")
    inlet_share = None
    if shares is not None and np.any(np.isfinite(shares)):
        k = int(np.nanargmax(shares))
        inlet_share = (float(shares.flat[k]), k)
    return StudyResult(
        directory=store.directory, total=spec.size,
        done=int(np.sum(data["status"] == STATUS_CODES["done"])),
        failed=int(np.sum(data["status"] == STATUS_CODES["failed"])),
        skipped=len(skip), computed=computed, wall_time=time.perf_counter() - t0,
        files=files, failures=reasons, solved=solved,
        skipped_failed=sum(status.get(i) == "failed" for i in skip), inlet_share=inlet_share)


# called with each record this process writes (the serial engine reports per point)
_WRITTEN: list[Callable[[dict[str, Any]], None]] = []


def _execute(spec: StudySpec, tasks: list[tuple[list[int], Any]], store: StudyStore,
             engine: str, workers: int | None, client: Any, run_id: str, watch: _Watch
             ) -> Generator[list[dict[str, Any]], None, None]:
    """Run the branch tasks on the engine: yield each branch's records as it finishes,
    and an empty list every :data:`POLL` seconds while waiting (the caller then counts
    the point files the workers wrote). Closing the generator before the end (an error,
    Ctrl-C, SIGTERM) stops the workers."""
    spec_dict = spec.to_dict()
    directory = str(store.directory)
    if not tasks:
        return
    if engine == "serial" or (engine == "processes" and (len(tasks) == 1 or workers == 1)):
        observer = watch.add_one
        _WRITTEN.append(observer)
        try:
            for todo, start in tasks:
                yield solve_branch(spec_dict, todo, start, directory, run_id)
        finally:
            _WRITTEN.remove(observer)
        return
    args = [(spec_dict, todo, start, directory, run_id) for todo, start in tasks]
    if engine == "processes":
        yield from _run_pool(args, workers)
    else:
        yield from _run_dask(args, store, workers, client)


def _run_pool(args: list[tuple[Any, ...]], workers: int | None
              ) -> Generator[list[dict[str, Any]], None, None]:
    """Branches on local worker processes (``ProcessPoolExecutor``)."""
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    n = workers or os.cpu_count() or 1
    # fork is fast, but not after JAX (multithreaded) was imported in this process
    fork_ok = sys.platform.startswith("linux") and "jax" not in sys.modules
    ctx = mp.get_context("fork" if fork_ok else "spawn")
    pool = ProcessPoolExecutor(max_workers=min(n, len(args)), mp_context=ctx,
                               initializer=_worker_init, initargs=(os.getpid(),))
    finished = False
    try:
        pending = {pool.submit(solve_branch, *a) for a in args}
        while pending:
            done, pending = wait(pending, timeout=POLL, return_when=FIRST_COMPLETED)
            if not done:
                yield []
            for fut in done:
                try:
                    records = fut.result()
                except BrokenProcessPool:
                    raise RollnipError("a worker process died (killed, or out of memory?); "
                                       "the points it finished are stored: the same command "
                                       "again resumes") from None
                yield records
        finished = True
    finally:
        if finished:
            pool.shutdown(wait=True)
        else:
            _stop_pool(pool)


def _stop_pool(pool: Any) -> None:
    """Stop a process pool now: drop the branches not started, SIGTERM the workers (they
    die at once: atomic point files), SIGKILL any left after :data:`STOP_TIMEOUT`."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        with contextlib.suppress(OSError, ValueError):
            p.terminate()
    deadline = time.monotonic() + STOP_TIMEOUT
    for p in procs:
        with contextlib.suppress(OSError, ValueError, AssertionError):
            p.join(max(0.0, deadline - time.monotonic()))
    for p in procs:
        with contextlib.suppress(OSError, ValueError, AssertionError):
            if p.is_alive():
                p.kill()
                p.join(STOP_TIMEOUT)


def _worker_init(parent: int | None = None) -> None:
    """In each worker process: Ctrl-C is for the main process (which stops the workers),
    SIGTERM ends the worker, and the worker dies with its parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if parent is not None:
        _die_with_parent(parent)


def _die_with_parent(parent: int) -> None:
    """SIGKILL this process when ``parent`` dies: ``prctl(PR_SET_PDEATHSIG)`` on Linux,
    else a thread that watches ``os.getppid()``."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            if libc.prctl(1, int(signal.SIGKILL), 0, 0, 0) == 0:  # 1: PR_SET_PDEATHSIG
                if os.getppid() != parent:  # it died before prctl
                    os._exit(1)
                return
        except (OSError, AttributeError):
            pass

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, name="rollnip-parent-watch", daemon=True).start()


def _run_dask(args: list[tuple[Any, ...]], store: StudyStore, workers: int | None,
              client: Any) -> Generator[list[dict[str, Any]], None, None]:
    """Branches on Dask: the connected ``client`` of a remote scheduler (the client
    writes the points: the workers may not share our file system), or a local cluster
    of ``workers`` processes (default 2) that write them."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise InputError("engine", "the dask engine needs dask.distributed: "
                                   "pip install 'rollnip[dask]'") from None
    remote = client is not None
    cluster = None
    finished = False
    pending: list[Any] = []
    try:
        if not remote:
            # the worker processes start with Ctrl-C ignored (inherited through exec):
            # only this process sees it, and stops them. A Ctrl-C while the cluster
            # starts (~1-2 s) is lost; SIGTERM is not
            with _sigint_ignored():
                cluster = LocalCluster(n_workers=workers or 2, threads_per_worker=1,
                                       processes=True, dashboard_address=None)
                client = Client(cluster)
                client.run(_worker_init)
        else:
            args = [(*a[:3], None, *a[4:]) for a in args]
        pending = [client.submit(solve_branch, *a, pure=False) for a in args]
        while pending:
            done = [f for f in pending if f.done()]
            if not done:
                time.sleep(POLL)
                yield []
                continue
            finished_now = {id(f) for f in done}
            pending = [f for f in pending if id(f) not in finished_now]
            for fut in done:
                records = fut.result()
                if remote:
                    for rec in records:
                        store.write_point(rec)
                yield records
        finished = True
    finally:
        if not finished:
            _quiet_dask()
            if remote and pending:
                with contextlib.suppress(Exception):
                    client.cancel(pending, force=True)
            if cluster is not None:
                _kill_local_workers(cluster)
        if cluster is not None:
            _close(client, quietly=not finished)
            _close(cluster, quietly=not finished)


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old if old is not None else signal.SIG_DFL)


def _quiet_dask() -> None:
    """No more Dask log lines: a stopped run's closing comms are not news."""
    import logging

    for name in ("distributed", "tornado", "asyncio"):
        logging.getLogger(name).setLevel(logging.CRITICAL)


def _kill_local_workers(cluster: Any) -> None:
    """SIGKILL the worker processes of a local Dask cluster (their nannies, in this
    process, are told first not to restart them)."""
    for nanny in list(getattr(cluster, "workers", {}).values()):
        with contextlib.suppress(Exception):
            nanny.close_gracefully()
        pid = getattr(nanny, "pid", None)
        if pid:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)


def _close(thing: Any, quietly: bool = False) -> None:
    """Close a Dask client or cluster; after an interruption, fast and silently."""
    if not quietly:
        thing.close()
        return
    with contextlib.suppress(Exception):
        thing.close(timeout=2 * STOP_TIMEOUT)


class _Watch:
    """Counts the points of this run on the progress bar as they are stored: from the
    files that appear in ``points/`` (the workers write each point as it is solved;
    a file replaced by this run, as a retried failure, has a new inode), from the
    records this process writes, and from the records each branch returns."""

    def __init__(self, store: StudyStore, todo: Sequence[int], bar: _Progress) -> None:
        self.store, self.todo, self.bar = store, set(todo), bar
        self.counted: set[int] = set()
        self.before = {i: inode for i, inode in self._files() if i in self.todo}
        self.last = 0.0
        self.interval = 0.8 * POLL  # grows with the cost of a look (huge studies)

    def _files(self) -> list[tuple[int, int]]:
        try:
            with os.scandir(self.store.points_dir) as entries:
                return [(int(e.name[:-4]), e.inode()) for e in entries
                        if e.name.endswith(".npz") and e.name[:-4].isdigit()]
        except OSError:
            return []

    def add(self, records: Sequence[dict[str, Any]]) -> None:
        new = [r for r in records if r["index"] in self.todo and r["index"] not in self.counted]
        self.counted.update(r["index"] for r in new)
        if new:
            self.bar.update(len(new), sum(r["status"] == "failed" for r in new))

    def add_one(self, record: dict[str, Any]) -> None:
        self.add([record])

    def poll(self) -> None:
        now = time.perf_counter()
        if now - self.last < self.interval:
            return
        files = self._files()
        self.last = time.perf_counter()
        self.interval = max(0.8 * POLL, 10.0 * (self.last - now))  # <= 10% of a core
        n = failed = 0
        for index, inode in files:
            if (index not in self.todo or index in self.counted
                    or self.before.get(index) == inode):
                continue
            try:
                status = self.store.read_point(index, arrays=False)["status"]
            except (OSError, StoreError):  # counted when its branch returns
                continue
            self.counted.add(index)
            n += 1
            failed += status == "failed"
        if n:
            self.bar.update(n, failed)


class _Progress:
    """Points done on stderr: a tqdm bar on a terminal; otherwise (a log file, a pipe)
    a plain line each ~10% of the points, e.g. ``points: 40/400 (10%), 0 failed, 12 s``."""

    def __init__(self, total: int, enabled: bool, stream: Any = None) -> None:
        self.total, self.done, self.failed = total, 0, 0
        self.stream = stream if stream is not None else sys.stderr
        self.t0 = time.perf_counter()
        self.bar: Any = None
        self.plain = False
        self.tenth = 0      # plain lines: the last tenth of the total shown
        self.shown = -1     # plain lines: the count last shown
        if not (enabled and total):
            return
        try:
            tty = bool(self.stream.isatty())
        except (AttributeError, ValueError, OSError):
            tty = False
        if tty:
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, unit="pt", file=self.stream, dynamic_ncols=True,
                                desc="points", disable=False)
                self.bar.set_postfix(failed=0, refresh=False)
                return
            except ImportError:  # pragma: no cover
                pass
        self.plain = True

    def update(self, n: int, failed: int) -> None:
        self.done += n
        self.failed += failed
        if self.bar is not None:
            self.bar.set_postfix(failed=self.failed, refresh=False)
            self.bar.update(n)
        elif self.plain:
            tenth = self.done * 10 // self.total
            if tenth > self.tenth:
                self.tenth = tenth
                self._line()

    def _line(self) -> None:
        pct = 100.0 * self.done / self.total
        elapsed = time.perf_counter() - self.t0
        print(f"points: {self.done}/{self.total} ({pct:.0f}%), {self.failed} failed, "
              f"{elapsed:.0f} s", file=self.stream, flush=True)
        self.shown = self.done

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.plain and self.shown != self.done:
            self._line()


# --------------------------------------------------------------------------- tables
def collect(store: StudyStore) -> Collected:
    """Every stored point on the grid: status, scalars and profiles as arrays shaped like
    the grid (NaN where a point is missing or failed), and the failure reasons."""
    spec = store.spec()
    shape = spec.shape
    status = np.zeros(shape, dtype=np.int8)
    scalars = {k: np.full(shape, np.nan) for k in SCALARS}
    profiles: dict[str, np.ndarray] = {}
    reasons: dict[int, str] = {}
    for index in store.indices():  # each file is read once
        if index >= spec.size:
            raise store.error(f"{store.point_path(index)} is not a point of this study")
        rec = store.read_point(index)
        pos = np.unravel_index(index, shape) if shape else ()
        status[pos] = STATUS_CODES[rec["status"]]
        if rec["status"] == "failed":
            reasons[index] = str(rec.get("reason", ""))
            continue
        key = ""
        try:
            for key in SCALARS:
                scalars[key][pos] = float(rec[key])
            for key in OPTIONAL_SCALARS:
                if key in rec:
                    scalars.setdefault(key, np.full(shape, np.nan))[pos] = float(rec[key])
            for key in PROFILES:  # stores written before "deflection" called it "d"
                arr = np.asarray(rec[key] if key in rec or key != "deflection" else rec["d"],
                                 dtype=float)
                if arr.ndim != 1:
                    raise ValueError(f"a profile of shape {arr.shape}")
                if key not in profiles:
                    profiles[key] = np.full(shape + arr.shape, np.nan)
                if profiles[key].shape[len(shape):] == arr.shape:
                    profiles[key][pos] = arr
        except KeyError:
            raise store.error(f"{store.point_path(index)} has no field {key!r}: not a point "
                              "file of this rollnip; move it away to recompute that point"
                              ) from None
        except (TypeError, ValueError) as exc:
            raise store.error(f"{store.point_path(index)} has a bad field {key!r} ({exc}); "
                              "move it away to recompute that point") from None
    return spec, {"status": status, **scalars, **profiles}, reasons


Collected = tuple[StudySpec, dict[str, np.ndarray], dict[int, str]]


def write_tables(store: StudyStore, plot: bool = True,
                 quantities: tuple[str, ...] = ("q_star",),
                 collected: Collected | None = None) -> dict[str, Path]:
    """``sweep.nc``, ``sweep.csv`` (and a plot per quantity, e.g. ``q_star.png``) from
    the point files (or from what :func:`collect` already read of them)."""
    spec, data, reasons = collected if collected is not None else collect(store)
    files: dict[str, Path] = {}
    if not np.any(data["status"]):
        return files
    d = store.directory
    attrs = _attributes(spec, reasons)
    files["netcdf"] = d / "sweep.nc"
    try:
        _write_tables(spec, data, reasons, attrs, files)
    except OSError as exc:
        target = getattr(exc, "filename2", None) or exc.filename or d
        raise store.error(f"cannot write the tables into {d} ({target}: "
                          f"{exc.strerror or type(exc).__name__}); the point files are "
                          "unchanged") from None
    if plot:
        try:
            from ._plots import plot_study

            files.update(plot_study(spec, data, d, quantities))
        except RollnipError:
            pass
        except OSError as exc:
            target = getattr(exc, "filename2", None) or exc.filename or d
            raise store.error(f"cannot write the plots into {d} ({target}: "
                              f"{exc.strerror or type(exc).__name__})") from None
    return files


def _write_tables(spec: StudySpec, data: dict[str, np.ndarray], reasons: dict[int, str],
                  attrs: dict[str, str], files: dict[str, Path]) -> None:
    """``sweep.nc`` and ``sweep.csv`` (:func:`write_tables`)."""
    d = files["netcdf"].parent
    write_netcdf_grid(files["netcdf"], spec.dims, spec.grid, data, attrs, NETCDF_VARIABLES)
    # CSV: one row per stored point, grid order
    flat = [i for i in range(spec.size) if data["status"].flat[i]]
    cols: dict[str, list[Any]] = {"index": flat}
    # a group the model and cover do not use (De of an elastic cover, Es of rigid rolls)
    # is left empty: its base value had no effect on these points (a swept one is kept,
    # its values are the grid's)
    used = set(spec.case(0).used_groups) | set(spec.grid)
    for name in GROUP_NAMES:
        cols[name] = [getattr(spec.params(i), name) if name in used else "" for i in flat]
    cols["status"] = [("", "done", "failed")[int(data["status"].flat[i])] for i in flat]
    for k in (*SCALARS, *(k for k in OPTIONAL_SCALARS if k in data)):
        cols[k] = [data[k].flat[i] for i in flat]
        if k in INTEGER_SCALARS:  # counts and flags as integers (empty where failed)
            cols[k] = [int(v) if np.isfinite(v) else v for v in cols[k]]
    cols["reason"] = [reasons.get(i, "") for i in flat]
    files["csv"] = d / "sweep.csv"
    atomic_write_text(files["csv"], csv_text(cols))


def open_study(directory: Path | str) -> Any:
    """The study as an :class:`xarray.Dataset` (dims: the swept groups, ``node``)."""
    try:
        import xarray as xr
    except ImportError:
        raise RollnipError("open_study needs xarray: pip install 'rollnip[io]'") from None
    store = StudyStore(directory)
    spec, data, reasons = collect(store)
    dims = spec.dims
    ds = xr.Dataset(coords={n: list(spec.grid[n]) for n in dims})
    for k, v in data.items():
        if v.ndim == len(dims):
            ds[k] = (dims, v)
        else:
            ds[k] = (dims + ("node",), v)
    ds.attrs.update(_attributes(spec, reasons))
    return ds


def _attributes(spec: StudySpec, reasons: dict[int, str]) -> dict[str, str]:
    """The study's global attributes, the same in ``sweep.nc`` and :func:`open_study`."""
    return {"title": "rollnip study", "rollnip_version": __version__, "model": spec.model,
            "cover": spec.cover, "branch_axis": spec.axis,
            "base": json.dumps(spec.base.as_dict()), "numerics": json.dumps(spec.numerics),
            "status_codes": "0 missing, 1 done, 2 failed",
            "failures": json.dumps({str(k): v for k, v in reasons.items()})}
