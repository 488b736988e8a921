"""The input of every model: :class:`Case` (frozen, validated), from groups, TOML or SI.

A case names a model and a cover and gives the dimensionless groups of the nip
(``docs/physics.md``, section 1)::

    case = rollnip.Case(model="fem", cover="viscoelastic", h0=-2e-3, es=1e-4)
    case = rollnip.Case.from_toml("examples/case_si.toml")
    case = rollnip.Case.from_si(viscosity=0.05, speed_b=1.0, radius_b=0.1, gap=-4e-4,
                                cover_thickness=0.005, shear_modulus=1e6, model="fem")
    softer = case.replace(es=1e-3)

Which models and covers exist, their defaults and their numerics come from the
model registry (:mod:`rollnip._models`); this module only checks a case against it.
TOML is parsed here, at the edge: every unknown table or key is an error that
names it (``model.covr``), and every value is type-checked
(``dimensional.viscosity: expected a number, got 'abc'``).
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any

from . import _models
from ._errors import InputError
from ._params import GROUP_NAMES, SI_SOURCE, DimensionalCase, NipParameters

#: TOML tables of a case file (``grid`` only in study files)
CASE_TABLES = ("model", "groups", "dimensional", "numerics", "modes", "law", "grid")
MODEL_KEYS = ("name", "cover", "modes", "law")
LAW_KEYS = ("c10", "c01")
MODES_KEYS = ("beta0", "betas", "times")


@dataclass(frozen=True)
class Case:
    """One nip for one model: the model, the cover, the groups and the numerics.

    ``model`` is ``"lubrication"`` (Reynolds equation, covers rigid, spring, sls,
    thin-layer) or ``"fem"`` (the 2D model, covers rigid, elastic, viscoelastic);
    ``cover`` defaults to the model's (sls, viscoelastic), ``extent`` to the model's
    domain (0.25, 0.45). Groups are dimensionless (``docs/physics.md``, section 1):
    ``h0`` = H0/R, ``es``, ``ratio`` = beta1/(beta0+beta1), ``de`` = lambda V/R
    (``inf``: elastic), ``thickness`` = L/R, ``speed_ratio`` = V_A/V_B, ``re``,
    ``extent``, ``radius_ratio`` = R_A/R_B, ``ca`` = mu V/sigma (the 2D film-split
    outlet's capillary number; ``inf`` otherwise). ``modes`` is a relaxation spectrum
    (a :class:`rollnip.PronySeries` in relative moduli and Deborah numbers) used
    instead of ``ratio``/``de`` by the 2D viscoelastic cover. ``law`` is a hyperelastic
    cover law for the 2D elastic cover instead of Christensen's (``rollnip.cover.
    MooneyRivlin(c10, c01)``, ``NeoHookean()``; Es is then mu V/(G R) with G its small-strain
    shear modulus, 2 (c10 + c01) for Mooney-Rivlin). ``numerics`` holds
    the model's discretisation options (lubrication: ``n_cells``, ``grading``,
    ``gap_shape``; 2D: ``mesh``). ``dimensional`` keeps the SI inputs a case was
    made from, so results are also reported in SI.

    Raises :class:`rollnip.InputError` naming the first bad field.

    >>> Case(h0=1e-3, cover="rigid").params.h0
    0.001
    """

    model: str = "lubrication"
    cover: str | None = None
    h0: float = NipParameters.h0           # the base case's groups (NipParameters)
    es: float = NipParameters.es
    ratio: float = NipParameters.ratio
    de: float = NipParameters.de
    thickness: float = NipParameters.thickness
    speed_ratio: float = NipParameters.speed_ratio
    re: float = NipParameters.re
    extent: float | None = None            # None: the model's own domain
    radius_ratio: float = NipParameters.radius_ratio
    ca: float = NipParameters.ca           # inf: no surface tension (the 2D film split's)
    modes: Any = None
    law: Any = None
    numerics: Mapping[str, Any] = field(default_factory=dict)
    dimensional: DimensionalCase | None = None

    def __post_init__(self) -> None:
        model = _models.get_model(self.model)
        cover = model.default_cover if self.cover is None else self.cover
        if cover not in model.covers:
            raise InputError("cover", f"the {model.name} model has the covers "
                                      f"{', '.join(model.covers)}, not {cover!r}"
                             + _models.cover_hint(cover, model.name))
        object.__setattr__(self, "cover", cover)
        defaulted = self.extent is None
        if defaulted:
            object.__setattr__(self, "extent", model.default_extent)
        if not isinstance(self.numerics, Mapping):
            raise InputError("numerics", f"must be a table of options, got {self.numerics!r}")
        numerics = model.check_numerics(dict(self.numerics))
        object.__setattr__(self, "numerics", MappingProxyType(numerics))
        for name in GROUP_NAMES:
            value = getattr(self, name)
            if isinstance(value, bool):
                raise InputError(name, f"expected a number, got {value!r}")
        try:
            params = self.params  # validates every group
        except InputError as exc:
            if exc.parameter == "extent" and defaulted and 0.0 < self.radius_ratio:
                # the default domain does not fit on roll A: the ratio is the input to blame
                raise InputError("radius_ratio", f"R_A/R_B = {self.radius_ratio:g} is no "
                                 f"larger than the {model.name} model's default extent "
                                 f"{model.default_extent:g} (the inlet at x = "
                                 f"-{model.default_extent:g} R must lie on roll A); give "
                                 f"--extent below {self.radius_ratio:g}") from None
            raise
        if self.modes is not None:
            if not model.takes_modes(cover):
                raise InputError("modes", "a relaxation spectrum needs the 2D viscoelastic "
                                          "cover (model fem, cover viscoelastic)")
            for attr in ("beta0", "betas", "times"):
                if not hasattr(self.modes, attr):
                    raise InputError("modes", "must be a rollnip.PronySeries (beta0, betas, "
                                              "times)")
            total = self.modes.beta0 + sum(self.modes.betas)
            if abs(total - 1.0) > 1e-9:
                raise InputError("modes", f"beta0 + sum(betas) = {total:.6g}: a case's "
                                          "spectrum is relative to its total (use "
                                          "PronySeries.dimensionless(speed, radius))")
        if self.law is not None:
            if self.model != "fem" or cover != "elastic":
                raise InputError("law", "a hyperelastic cover law needs the 2D elastic cover "
                                        "(model fem, cover elastic)")
            if getattr(self.law, "relaxes", True) or not hasattr(self.law, "stress_scale"):
                raise InputError("law", "must be a hyperelastic rollnip.cover law "
                                        "(NeoHookean, MooneyRivlin)")
        model.check(self)
        _check_extent(params)

    # ------------------------------------------------------------------ views
    @property
    def params(self) -> NipParameters:
        """The groups as :class:`rollnip.NipParameters` (validated)."""
        return NipParameters(**{name: getattr(self, name) for name in GROUP_NAMES})

    @property
    def used_groups(self) -> tuple[str, ...]:
        """The groups this model and cover use (the others have no effect): Ca only with
        the film-split outlet (a submerged nip has no free surface)."""
        used = _models.get_model(self.model).uses(str(self.cover))
        if self.modes is not None or self.law is not None:
            used = tuple(g for g in used if g not in ("ratio", "de"))
        if self.numerics.get("outlet", "submerged") != "film-split":
            used = tuple(g for g in used if g != "ca")
        return used

    def groups(self) -> dict[str, float]:
        """The groups this case uses, by name (what the CLI echoes and records)."""
        return {name: getattr(self, name) for name in GROUP_NAMES if name in self.used_groups}

    def overridden_by_groups(self) -> tuple[str, ...]:
        """The groups set directly although the case came from SI inputs (the SI inputs
        then no longer describe those groups)."""
        if self.dimensional is None:
            return ()
        groups, _ = self.dimensional.to_groups(_models.si_cover_kind(self.model,
                                                                     str(self.cover)))
        return tuple(k for k, v in groups.items() if k in self.used_groups
                     and not math.isclose(v, getattr(self, k), rel_tol=1e-12, abs_tol=0.0))

    def describe_modes(self) -> str | None:
        """The relaxation spectrum in one line, or None."""
        if self.modes is None:
            return None
        m = self.modes
        pairs = ", ".join(f"{b:.3g} @ De {t:.3g}" for b, t in zip(m.betas, m.times, strict=True))
        return f"beta0 {m.beta0:.3g}; modes {pairs}"

    def replace(self, **changes: Any) -> Case:
        """A copy with some fields changed (validated again)."""
        names = {f.name for f in fields(self)}
        unknown = sorted(set(changes) - names)
        if unknown:
            raise InputError(unknown[0], f"is not a field of a case; known: "
                                         f"{', '.join(sorted(names))}")
        if "model" in changes and "cover" not in changes:
            changes["cover"] = None  # the new model's default cover
        if "model" in changes and "extent" not in changes:
            changes["extent"] = None
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Every resolved input (the ``inputs.json`` of a run)."""
        out: dict[str, Any] = {"model": self.model, "cover": self.cover,
                               "groups": self.groups(),
                               "numerics": _models.resolved_numerics(self.model,
                                                                     self.numerics)}
        if self.modes is not None:
            out["modes"] = {"beta0": self.modes.beta0, "betas": list(self.modes.betas),
                            "times": list(self.modes.times)}
        if self.law is not None:
            out["law"] = self.law.describe()
        if self.dimensional is not None:
            out["dimensional"] = {k: v for k, v in self.dimensional.as_dict().items()
                                  if v is not None}
        return out

    # ---------------------------------------------------------- constructors
    @classmethod
    def from_si(cls, *, model: str = "lubrication", cover: str | None = None,
                numerics: Mapping[str, Any] | None = None, **si: Any) -> Case:
        """A case from SI inputs (the keys of :class:`rollnip.DimensionalCase`).

        The groups are derived for the cover in use (``docs/physics.md``, section 5),
        and the SI inputs are kept, so results report SI values too.
        """
        return _from_si(si, model, cover, numerics, None, {})

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str], **overrides: Any) -> Case:
        """A case from a TOML file (``docs/guide.md`` lists every table and key).

        ``overrides`` replace what the file says (the CLI's flags): ``model``,
        ``cover``, any group, ``numerics`` entries, ``modes``.
        """
        data = read_case_file(path)
        return case_from_tables(data, Path(path).parent, **overrides)


def _check_extent(params: NipParameters) -> None:
    """The synthetic inlet and outlet must lie where the undeformed rolls are apart."""
    import numpy as np

    from .lubrication import rigid_gap

    ends = rigid_gap(np.array([params.extent]), params.h0, params.radius_ratio)[0]
    if params.h0 > 0.0 and not ends >= 4.0 * params.h0:
        # the inlet must lie outside the nip: where the gap is at least twice the clearance
        sag = 0.5 * (1.0 + 1.0 / params.radius_ratio)  # gap = 2 H0 + sag x^2 near the nip
        need = math.sqrt(2.0 * params.h0 / sag)
        largest = 0.5 * (ends - 2.0 * params.h0)
        raise InputError("extent", f"the inlet and outlet at x = -/+{params.extent:g} R lie "
                                   f"inside the nip of H0/R = {params.h0:g} (the gap there is "
                                   f"less than twice the clearance 2 H0): give extent >= "
                                   f"~{need:.3g}" + (f" or h0 <= {largest:.3g}"
                                                     if largest >= 1e-12 else ""))
    if not ends > 0.0:
        overlap = float(np.sqrt(-2.0 * params.h0))
        raise InputError("extent", f"the inlet and outlet at x = -/+{params.extent:g} R lie "
                                   f"inside the interference: the undeformed rolls overlap for "
                                   f"|x| < {overlap:.3g} R at H0/R = {params.h0:g}; give "
                                   f"extent > {overlap:.3g} (default 0.25, 2D model 0.45)")


def _from_si(si: Mapping[str, Any], model: str, cover: str | None,
             numerics: Mapping[str, Any] | None, modes: Any, overrides: Mapping[str, Any]
             ) -> Case:
    """:meth:`Case.from_si`, with groups given beside the SI inputs winning."""
    known = {f.name for f in fields(DimensionalCase)}
    for key, value in si.items():
        if key not in known:
            raise InputError(f"dimensional.{key}",
                             f"unknown input; known: {', '.join(sorted(known))}")
        _check_number(f"dimensional.{key}", value, allow_list=key == "relaxation_time")
    required = [f.name for f in fields(DimensionalCase)
                if f.default is dataclasses.MISSING and f.name not in si]
    if required:
        raise InputError(f"dimensional.{required[0]}", "missing: an SI case needs "
                                                       f"{', '.join(required)}")
    dim = DimensionalCase(**si)
    kind = _models.get_model(model).default_cover if cover is None else cover
    groups, spectrum = dim.to_groups(_models.si_cover_kind(model, kind))
    try:
        return Case(model=model, cover=kind, modes=spectrum if modes is None else modes,
                    numerics=dict(numerics or {}), dimensional=dim, **{**groups, **overrides})
    except InputError as exc:  # a group made from SI inputs: name the input
        if exc.parameter in groups and exc.parameter not in overrides:
            source = SI_SOURCE.get(exc.parameter, exc.parameter)
            raise InputError(f"dimensional.{source}", f"gives {exc}") from None
        if exc.parameter == "modes" and modes is None and spectrum is not None:
            # the spectrum is the SI relaxation times'
            why = str(exc).split(": ", 1)[-1].replace("a relaxation spectrum needs",
                                                      "which needs")
            raise InputError("dimensional.relaxation_time", f"several times are a relaxation "
                             f"spectrum, {why}; give one time for the {kind} cover") from None
        raise


def _check_number(key: str, value: Any, *, allow_list: bool = False,
                  integer: bool = False) -> None:
    """A TOML value where a number is expected (booleans and strings are refused)."""
    if allow_list and isinstance(value, (list, tuple)):
        if not value:
            raise InputError(key, "expected a number or a non-empty list of numbers")
        for v in value:
            _check_number(key, v)
        return
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(key, f"expected {'an integer' if integer else 'a number'}, "
                              f"got {value!r}")
    if integer and not isinstance(value, int):
        raise InputError(key, f"expected an integer, got {value!r}")
    if isinstance(value, float) and math.isnan(value):
        raise InputError(key, "expected a number, got NaN")


def read_case_file(path: str | os.PathLike[str]) -> dict[str, dict[str, Any]]:
    """The tables of a TOML case or study file, every key checked against what is known."""
    import tomllib

    p = Path(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise InputError("case", f"no such file: {p}") from None
    except IsADirectoryError:
        raise InputError("case", f"{p} is a directory, not a TOML file") from None
    except OSError as exc:
        raise InputError("case", f"cannot read {p}: {exc.strerror}") from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise InputError("case", f"{p} is not a UTF-8 text file") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError("case", f"{p} is not valid TOML: {exc}") from None
    for name, table in data.items():
        if name not in CASE_TABLES:
            raise InputError(f"case [{name}]", f"unknown section (table) in {p}; known: "
                                               f"{', '.join(CASE_TABLES)}")
        if not isinstance(table, dict):
            raise InputError(name, f"must be a [{name}] table in {p}")
    checks = {"model": MODEL_KEYS, "groups": GROUP_NAMES, "modes": MODES_KEYS, "law": LAW_KEYS,
              "grid": GROUP_NAMES,
              "dimensional": tuple(f.name for f in fields(DimensionalCase))}
    # [numerics]: a key no model knows (each model checks its own when the case is built)
    checks["numerics"] = _models.numerics_keys()
    for table, known in checks.items():
        for key in data.get(table, {}):
            if key not in known:
                listed = (_models.numerics_keys_by_model() if table == "numerics"
                          else ", ".join(known))
                raise InputError(f"{table}.{key}", f"unknown key in {p}; known: {listed}")
    for key, value in data.get("model", {}).items():
        if not isinstance(value, str):
            raise InputError(f"model.{key}", f"expected a string, got {value!r}")
    for key, value in data.get("groups", {}).items():
        _check_number(f"groups.{key}", value)
    for key, value in data.get("law", {}).items():
        _check_number(f"law.{key}", value)
    for key, value in data.get("dimensional", {}).items():
        _check_number(f"dimensional.{key}", value, allow_list=key == "relaxation_time")
    if "groups" in data and "dimensional" in data:
        raise InputError("case [dimensional]", "give [groups] or [dimensional], not both")
    return {k: dict(data.get(k, {})) for k in CASE_TABLES}


def read_modes(source: str | os.PathLike[str] | Mapping[str, Any], where: str = "modes"
               ) -> Any:
    """A dimensionless relaxation spectrum: ``beta0``, ``betas`` (relative to the
    total) and ``times`` (Deborah numbers), from a TOML file or a parsed table.

    A file may hold the keys at its top level or in a ``[modes]`` table. The
    moduli must add up to 1 (they are relative to beta0 + sum beta_k).
    """
    from .materials import PronySeries  # numpy only, no JAX

    if isinstance(source, Mapping):
        table: Any = dict(source)
        label = where
    else:
        data = read_case_file_loose(source)
        table = data.get("modes", data.get("cover", {}).get("material", data))
        label = str(source)
    if not isinstance(table, dict):
        raise InputError(where, f"{label}: expected a table with beta0, betas, times")
    unknown = sorted(set(table) - set(MODES_KEYS))
    if unknown:
        raise InputError(f"{where}.{unknown[0]}", f"unknown key in {label}; known: "
                                                  f"{', '.join(MODES_KEYS)}")
    if "beta0" not in table:
        raise InputError(f"{where}.beta0", f"{label}: the spectrum needs beta0, betas, times")
    _check_number(f"{where}.beta0", table["beta0"])
    lists = {}
    for key in ("betas", "times"):
        value = table.get(key, [])
        if not isinstance(value, list):
            raise InputError(f"{where}.{key}", f"expected an array of numbers, got {value!r}")
        for v in value:
            _check_number(f"{where}.{key}", v)
        lists[key] = tuple(float(v) for v in value)
    if len(lists["betas"]) != len(lists["times"]):
        raise InputError(f"{where}.betas", f"{len(lists['betas'])} moduli for "
                                           f"{len(lists['times'])} relaxation times")
    series = PronySeries(float(table["beta0"]), lists["betas"], lists["times"])
    if abs(series.total - 1.0) > 1e-9:
        raise InputError(f"{where}.betas", f"beta0 + sum(betas) = {series.total:.6g}: the "
                                           "moduli are relative to the total and must add "
                                           "up to 1")
    return series


def read_case_file_loose(path: str | os.PathLike[str]) -> dict[str, Any]:
    """A TOML file parsed with its errors as one line (no table checks)."""
    import tomllib

    p = Path(path)
    try:
        return tomllib.loads(p.read_bytes().decode("utf-8"))
    except FileNotFoundError:
        raise InputError("modes", f"no such file: {p}") from None
    except UnicodeDecodeError:
        raise InputError("modes", f"{p} is not a UTF-8 text file") from None
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise InputError("modes", f"cannot read {p}: {exc}") from None


def make_law(name: str, constants: Mapping[str, Any]) -> Any:
    """A hyperelastic cover law by name (``neo-hookean``, ``mooney-rivlin``) and its
    constants (``c10``, ``c01``: only their ratio matters, Es sets the modulus)."""
    if name not in ("neo-hookean", "mooney-rivlin"):
        raise InputError("law", f"one of neo-hookean, mooney-rivlin, got {name!r} "
                                "(Christensen's law is the default: ratio, de or modes)")
    if name == "neo-hookean" and constants:
        raise InputError(f"law.{sorted(constants)[0]}", "the neo-Hookean law takes no "
                                                         "constants (Es sets its modulus)")
    if name == "mooney-rivlin":
        missing = [k for k in LAW_KEYS if k not in constants]
        if missing:
            raise InputError(f"law.{missing[0]}", "the Mooney-Rivlin law needs c10 and c01")
        c10, c01 = float(constants["c10"]), float(constants["c01"])
        if not (c10 >= 0.0 and c01 >= 0.0 and c10 + c01 > 0.0):
            raise InputError("law.c01", f"need c10, c01 >= 0 and c10 + c01 > 0, got "
                                        f"c10 = {c10:g}, c01 = {c01:g}")
    from .cover import law_from_name

    return law_from_name(name, **dict(constants))


def case_from_tables(data: Mapping[str, Mapping[str, Any]], base_dir: Path | None = None,
                     **overrides: Any) -> Case:
    """A :class:`Case` from the tables of a case file and overrides (flags win)."""
    model_table = data.get("model", {})
    model = overrides.pop("model", None) or model_table.get("name", "lubrication")
    cover = overrides.pop("cover", None) or model_table.get("cover")
    numerics = {**data.get("numerics", {}), **(overrides.pop("numerics", None) or {})}
    modes = overrides.pop("modes", None)
    if modes is None and model_table.get("modes"):
        path = Path(model_table["modes"])
        modes = read_modes(path if path.is_absolute() or base_dir is None else base_dir / path,
                           "model.modes")
    if modes is None and data.get("modes"):
        modes = read_modes(data["modes"])
    law = overrides.pop("law", None)
    if law is None and (model_table.get("law") or data.get("law")):
        law = make_law(model_table.get("law", "mooney-rivlin"), dict(data.get("law", {})))
    if law is not None:
        overrides["law"] = law
    if data.get("dimensional"):
        return _from_si(data["dimensional"], model, cover, numerics, modes, overrides)
    return Case(model=model, cover=cover, numerics=numerics, modes=modes,
                **{**data.get("groups", {}), **overrides})
