"""Result files (the output edge of the program): JSON, CSV, netCDF-3, atomic writes.

* Every run writes ``inputs.json`` (fully resolved inputs, package version, date)
  next to its results; files are written atomically (temporary file + rename),
  so an interrupted run never leaves a half-written result, and with the
  permissions the user's umask gives any new file.
* Tables are CSV and netCDF-3 (written with :mod:`scipy.io`, readable by
  ``xarray.open_dataset``), so a lubrication run needs no heavy import.

Case files (TOML) are read by :mod:`rollnip._case`.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import tempfile
from collections.abc import Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from ._version import __version__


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
    """The version, the time, and the default sparse solver of the 2D models here
    (PARDISO where MKL is installed, else SuperLU: the same answers to round-off, not the
    same speed); a 2D result names the one that solved it (``linear_solver`` in
    ``result.json``: the film split always factorises with SuperLU)."""
    from .numerics.linear import default_solver

    return {"rollnip_version": __version__, "linear_solver": default_solver(),
            "written": datetime.now(UTC).isoformat(timespec="seconds")}


def _file_mode() -> int:
    """The mode a new file gets here (0666 less the umask): temporary files start as
    0600, and a result must not stay private when the user's umask says otherwise."""
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write a file so that it is either complete or absent (temp file + rename), with
    the permissions of any other new file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fchmod(fh.fileno(), _file_mode())
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


def prepare_directory(directory: str | os.PathLike[str], parameter: str = "out") -> Path:
    """Create an output directory if needed and check, before any work, that files can
    be written in it (a temporary file is created and removed). Anything else (empty,
    a file, under a file, read-only, a pseudo file system) is an :class:`InputError`
    naming ``parameter``."""
    from ._errors import InputError

    text = os.fspath(directory)
    if not text.strip():
        raise InputError(parameter, "is empty; give a directory")
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise InputError(parameter, f"{text} exists and is not a directory")
    for parent in path.parents:  # a file on the way: say which
        if parent.exists():
            if not parent.is_dir():
                raise InputError(parameter, f"cannot create {text}: {parent} is a file")
            break
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=path, prefix=".rollnip-write-test-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(parameter, f"cannot write into {text}: "
                                    f"{exc.strerror or type(exc).__name__}") from None
    return path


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
                      data: Mapping[str, np.ndarray], attrs: Mapping[str, Any],
                      variables: Mapping[str, tuple[str, str]] | None = None) -> None:
    """A netCDF-3 file of variables on a grid: ``dims`` with coordinate variables, and
    a trailing ``node`` dimension for profiles. ``variables``: a variable's (or a
    coordinate's) ``long_name`` and ``units`` attributes, by name. Written atomically."""
    described = variables or {}

    def describe(var: Any, name: str) -> None:
        if name in described:
            var.long_name, var.units = described[name]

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
                describe(var, name)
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
                describe(var, name)
        os.chmod(tmp, _file_mode())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
