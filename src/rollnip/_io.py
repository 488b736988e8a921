"""Input files and result files (the edges of the program).

* Case files are TOML (parsed with :mod:`tomllib`, nothing hand-rolled)::

      [model]
      name = "lubrication"        # or "fem"
      cover = "sls"

      [groups]                    # dimensionless groups (rollnip.NipParameters)
      h0 = -2e-3
      es = 1e-4

      [dimensional]               # or SI units (rollnip.DimensionalCase); not both
      viscosity = 0.1
      ...

      [numerics]                  # model options, e.g. n_cells = 400

      [grid]                      # studies (rollnip sweep): group = "START:STOP:N",
      h0 = "4e-3:-4e-3:41"        # "a,b,c", a number or a list

* Every run writes ``inputs.json`` (fully resolved inputs, package version, date)
  next to its results; files are written atomically (temporary file + rename),
  so an interrupted run never leaves a half-written result.
* Tables are CSV and netCDF-3 (written with :mod:`scipy.io`, readable by
  ``xarray.open_dataset``), so a lubrication run needs no heavy import.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import tempfile
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import fields
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from ._errors import InputError
from ._params import DimensionalCase, NipParameters
from ._version import __version__

CASE_SECTIONS = ("model", "groups", "dimensional", "numerics", "grid")


def read_case(path: str | os.PathLike[str]) -> dict[str, dict[str, Any]]:
    """Read and check the sections of a TOML case file (values are checked later)."""
    p = Path(path)
    try:
        with p.open("rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise InputError("case", f"no such file: {p}") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError("case", f"{p} is not valid TOML: {exc}") from None
    except OSError as exc:
        raise InputError("case", f"cannot read {p}: {exc.strerror}") from None
    unknown = set(data) - set(CASE_SECTIONS)
    if unknown:
        raise InputError(f"case [{sorted(unknown)[0]}]",
                         f"unknown section in {p}; known: {', '.join(CASE_SECTIONS)}")
    for name, section in data.items():
        if not isinstance(section, dict):
            raise InputError(f"case {name}", f"must be a [{name}] table in {p}")
    for name, value in data.get("grid", {}).items():
        if isinstance(value, list):
            data["grid"][name] = ",".join(repr(float(v)) for v in value)
    if "groups" in data and "dimensional" in data:
        raise InputError("case [dimensional]", "give [groups] or [dimensional], not both")
    return {k: dict(data.get(k, {})) for k in CASE_SECTIONS}



def groups_from_case(case: Mapping[str, Mapping[str, Any]], cover: str
                     ) -> tuple[dict[str, float], DimensionalCase | None]:
    """Group values from a case's [groups] or [dimensional] section."""
    if case.get("dimensional"):
        known = {f.name for f in fields(DimensionalCase)}
        bad = set(case["dimensional"]) - known
        if bad:
            raise InputError(f"dimensional.{sorted(bad)[0]}",
                             f"unknown input; known: {', '.join(sorted(known))}")
        try:
            dim = DimensionalCase(**case["dimensional"])
        except TypeError as exc:
            raise InputError("dimensional", str(exc)) from None
        cover_kind = {"rigid": "rigid", "spring": "spring", "sls": "sls",
                      "thin-layer": "thin-layer"}.get(cover, "christensen")
        return dim.to_parameters(cover_kind).as_dict(), dim
    groups = dict(case.get("groups", {}))
    known = {f.name for f in fields(NipParameters)}
    bad = set(groups) - known
    if bad:
        raise InputError(f"groups.{sorted(bad)[0]}", f"unknown group; known: {', '.join(known)}")
    return groups, None


def jsonable(v: Any) -> Any:
    """``v`` with numpy scalars as Python ones and non-finite floats as strings."""
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    if isinstance(v, np.generic):
        return jsonable(v.item())
    if isinstance(v, Mapping):
        return {str(k): jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [jsonable(x) for x in v]
    return v


def to_json(obj: Mapping[str, Any]) -> str:
    return json.dumps(jsonable(obj), indent=2, sort_keys=False)


def provenance() -> dict[str, Any]:
    return {"rollnip_version": __version__,
            "written": datetime.now(UTC).isoformat(timespec="seconds")}


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write a file so that it is either complete or absent (temp file + rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


def write_inputs(directory: Path, inputs: Mapping[str, Any]) -> Path:
    """``inputs.json``: the fully resolved inputs of a run and the package version."""
    path = directory / "inputs.json"
    atomic_write_text(path, to_json({**provenance(), **inputs}) + "\n")
    return path


def csv_text(columns: Mapping[str, Sequence[Any] | np.ndarray]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    names = list(columns)
    w.writerow(names)
    for row in zip(*(columns[n] for n in names), strict=True):
        w.writerow([_csv_cell(v) for v in row])
    return buf.getvalue()


def _csv_cell(v: Any) -> Any:
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    return v


def write_netcdf_grid(path: Path, dims: Sequence[str], coords: Mapping[str, Sequence[float]],
                      data: Mapping[str, np.ndarray], attrs: Mapping[str, Any]) -> None:
    """A netCDF-3 file of variables on a grid: ``dims`` with coordinate variables, and
    a trailing ``node`` dimension for profiles. Written atomically."""
    from scipy.io import netcdf_file

    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    ndim = len(dims)
    try:
        with netcdf_file(tmp, "w", version=2) as nc:
            for k, v in attrs.items():
                setattr(nc, k, v if isinstance(v, (int, float)) else str(v))
            for name in dims:
                nc.createDimension(name, len(coords[name]))
                var = nc.createVariable(name, "f8", (name,))
                var[:] = np.asarray(coords[name], dtype=float)
            for name, arr in data.items():
                a = np.asarray(arr)
                extra = a.shape[ndim:]
                vdims = tuple(dims)
                if extra:
                    if "node" not in nc.dimensions:
                        nc.createDimension("node", extra[0])
                    vdims = vdims + ("node",)
                kind = "b" if a.dtype == np.int8 else "f8"
                var = nc.createVariable(name, kind, vdims)
                var[...] = a
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
