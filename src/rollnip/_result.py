"""The output of every model: :class:`Result` (one solved nip) and :class:`Trace` (a branch).

Every model returns the same type with the same names, so writers, plots and
studies need not know which model ran:

* scalars ``q_star`` (Q/(2 V R)), ``load`` (W/(mu V), the integral of p along roll
  A), ``p_max`` and ``x_p_max`` (pressure peak, mu V/R and R), ``h_min`` and
  ``x_h_min`` (thinnest film, R), ``h0`` (the gap solved, also under a prescribed
  load), ``converged``, ``newton_iterations``, ``residual_norm``;
* profiles along the nip, all on the same stations ``x``: ``p`` (pressure on
  roll A), ``h`` (film thickness), ``deflection`` (the cover's deflection, positive
  where it opens the gap);
* ``extras``: the model's own scalars (``docs/guide.md`` lists them);
* ``summary()``: the JSON object ``rollnip solve --json`` prints, with an ``"si"``
  object when the case was given in SI units; ``write(directory)``: the result
  files; ``write_vtu(prefix)``: the 2D fields for ParaView.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ._errors import InputError

if TYPE_CHECKING:
    from ._case import Case

#: profiles every model reports, on the stations x
PROFILES = ("x", "p", "h", "deflection")
#: units of each output in SI (what the "si" object and the CSV headers carry)
SI_UNITS = {"gap": "m", "flow_rate": "m^2/s", "load": "N/m", "p_max": "Pa", "x_p_max": "m",
            "h_min": "m", "x_h_min": "m", "film_thickness": "m", "x": "m", "p": "Pa",
            "h": "m", "deflection": "m", "p_min": "Pa", "x_p_min": "m", "film_a": "m",
            "film_b": "m", "x_meniscus": "m"}


@dataclass(frozen=True)
class Result:
    """One solved nip, the same for every model (dimensionless; SI via :meth:`si`)."""

    case: Case
    q_star: float
    load: float
    p_max: float
    x_p_max: float
    h_min: float
    x_h_min: float
    converged: bool
    newton_iterations: int
    residual_norm: float
    x: np.ndarray = field(repr=False)
    p: np.ndarray = field(repr=False)
    h: np.ndarray = field(repr=False)
    deflection: np.ndarray = field(repr=False)
    extras: dict[str, Any] = field(default_factory=dict, repr=False)
    state: np.ndarray | None = field(default=None, repr=False)
    native: Any = field(default=None, repr=False, compare=False)
    wall_time: float = 0.0

    @property
    def h0(self) -> float:
        """H0/R of the solved nip (under a prescribed load: the gap found)."""
        return float(self.case.h0)

    @property
    def model(self) -> str:
        return self.case.model

    @property
    def cover(self) -> str:
        return str(self.case.cover)

    @property
    def inlet_pressure_share(self) -> float:
        """The pressure on roll A at x = -0.9 X over p_max: how much of the nip's pressure
        the synthetic inlet at x = -X cuts off. Measured against X = 0.8 (lubrication,
        H0/R = -2e-3): 17% at X = 0.25 gave q* 19% low (sls, Es = 1e-4), 6% gave 5%,
        1.6% gave 1.5% (sls, Es = 1e-6), 0.8% gave 0.6% (layer): about one to one."""
        x, p = np.asarray(self.x, dtype=float), np.asarray(self.p, dtype=float)
        extent = self.case.extent
        if x.size < 2 or extent is None or not self.p_max > 0.0:
            return 0.0
        return float(abs(np.interp(-0.9 * extent, x, p)) / self.p_max)

    # ------------------------------------------------------------------ SI
    def si(self) -> dict[str, float] | None:
        """The results in SI units, when the case was given in SI (else None).

        ``gap`` 2 H0 [m] (the solved one: found by a solve at a given load),
        ``flow_rate`` Q = 2 q* V R [m^2/s per unit width], ``load`` W mu V [N/m],
        ``p_max`` [Pa], ``x_p_max``, ``h_min``, ``x_h_min`` [m], ``film_thickness``
        Q/(V_A + V_B) [m] (the film the rolls carry away, split by their speeds); with the
        film-split outlet instead ``film_a``, ``film_b`` (the films on roll A and roll B far
        downstream [m]), ``x_meniscus`` [m], and for every outlet that reports them
        ``p_min`` [Pa], ``x_p_min`` [m].
        """
        dim = self.case.dimensional
        if dim is None:
            return None
        mu, v, r = dim.viscosity, dim.speed_b, dim.radius_b
        q = 2.0 * self.q_star * v * r
        # the gap first: a case solved at a given load found it
        out = {"gap": 2.0 * self.case.h0 * r, "flow_rate": q, "load": self.load * mu * v,
               "p_max": self.p_max * mu * v / r, "x_p_max": self.x_p_max * r,
               "h_min": self.h_min * r, "x_h_min": self.x_h_min * r}
        if self.extras.get("film_a") is None:  # (film-split: the films themselves)
            out["film_thickness"] = q / (dim.speed_a_value + v)
        scale = {"p_min": mu * v / r, "x_p_min": r, "film_a": r, "film_b": r, "x_meniscus": r}
        for key, factor in scale.items():
            value = self.extras.get(key)
            if value is not None:
                out[key] = float(value) * factor
        return out

    def profiles(self, si: bool = False) -> dict[str, np.ndarray]:
        """The profiles by name; with ``si`` (and an SI case), in SI with units in the
        names (``x [m]``)."""
        cols = {name: np.asarray(getattr(self, name)) for name in PROFILES}
        dim = self.case.dimensional
        if not si or dim is None:
            return cols
        r = dim.radius_b
        scale = {"x": r, "p": dim.viscosity * dim.speed_b / r, "h": r, "deflection": r}
        return {f"{k} [{SI_UNITS[k]}]": v * scale[k] for k, v in cols.items()}

    # -------------------------------------------------------------- summary
    def summary(self) -> dict[str, Any]:
        """The scalar results: the JSON object of ``rollnip solve --json``."""
        out: dict[str, Any] = {
            "model": self.model, "cover": self.cover,
            "q_star": self.q_star, "load": self.load, "p_max": self.p_max,
            "x_p_max": self.x_p_max, "h_min": self.h_min, "film_min": self.h_min,
            "x_h_min": self.x_h_min, "h0": self.h0, "converged": self.converged,
            "newton_iterations": self.newton_iterations, "residual_norm": self.residual_norm,
            "inlet_pressure_share": self.inlet_pressure_share,
            **self.extras,
            "groups": self.case.groups(),
        }
        if self.case.modes is not None:
            out["modes"] = self.case.to_dict()["modes"]
        si = self.si()
        if si is not None:
            out["si"] = si
        return out

    # --------------------------------------------------------------- files
    def write(self, directory: str | Path, *, plot: bool = True,
              inputs: dict[str, Any] | None = None) -> dict[str, Path]:
        """``result.json``, ``profile.csv``, ``inputs.json``, ``pressure_gap.png`` (and,
        for the 2D model, ``nip_liquid.vtu``/``nip_cover.vtu``) in ``directory``."""
        from ._io import atomic_write_text, csv_text, to_json, write_inputs

        out = Path(directory)
        files = {"inputs": write_inputs(out, {**(inputs or {"command": "solve"}),
                                              **self.case.to_dict()})}
        files["result"] = out / "result.json"
        atomic_write_text(files["result"], to_json(self.summary()) + "\n")
        files["profile"] = out / "profile.csv"
        cols = self.profiles()
        if self.case.dimensional is not None:
            cols.update(self.profiles(si=True))
        atomic_write_text(files["profile"], csv_text(cols))
        if self.native is not None and hasattr(self.native, "write_vtu"):
            for name, path in zip(("vtu_liquid", "vtu_cover"),
                                  self.write_vtu(str(out / "nip")), strict=False):
                files[name] = Path(path)
        if plot:
            from ._errors import RollnipError
            from ._plotting import plot_pressure_and_gap

            try:
                files["plot"] = plot_pressure_and_gap(
                    [self], out / "pressure_gap.png", title=self.title())
            except RollnipError:  # no matplotlib: the data files are written
                pass
        return files

    def write_vtu(self, prefix: str) -> tuple[str, ...]:
        """The 2D model's fields for ParaView: ``prefix_liquid.vtu`` (and
        ``prefix_cover.vtu`` with a deformable cover). Lubrication results have none."""
        if self.native is None or not hasattr(self.native, "write_vtu"):
            raise InputError("vtu", f"the {self.model} model has no 2D fields to write")
        if self.cover == "rigid":
            path = f"{prefix}_liquid.vtu"
            self.native.write_vtu(path)
            return (path,)
        return tuple(self.native.write_vtu(prefix))

    @property
    def label(self) -> str:
        """A short name for plot legends."""
        return f"{'2D' if self.model == 'fem' else 'lubrication'}, {self.cover} cover"

    def title(self) -> str:
        what = "2D model" if self.model == "fem" else "lubrication"
        out = f"{what}, {self.cover} cover, H0/R = {self.h0:g}"
        if (self.extras or {}).get("outlet") == "film-split":
            ca = self.case.ca
            out += ", film split" + (f" at Ca = {ca:g}" if math.isfinite(ca) else "")
        return out


@dataclass(frozen=True)
class Trace:
    """Results at the requested values of one group (in order) and how the run ended.

    ``completed`` is False when the continuation stopped early; ``results`` then holds
    every point reached, ``message`` says why, ``last_converged`` is the last value of
    the parameter that converged, ``folds`` the turning points passed.
    """

    case: Case
    parameter: str
    values: tuple[float, ...]
    results: tuple[Result, ...]
    completed: bool = True
    message: str = ""
    last_converged: float | None = None
    folds: tuple[float, ...] = ()

    def __len__(self) -> int:
        return len(self.results)

    def column(self, name: str) -> np.ndarray:
        """A scalar result (or the parameter) at every point reached."""
        if name == self.parameter:
            return np.array(self.values[: len(self.results)], dtype=float)
        return np.array([getattr(r, name) for r in self.results], dtype=float)

    @property
    def q_star(self) -> np.ndarray:
        return self.column("q_star")

    @property
    def reached(self) -> float | None:
        """The last requested value reached (the deepest gap of an H0 trace)."""
        return self.values[len(self.results) - 1] if self.results else None
