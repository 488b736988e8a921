"""Parameter studies: a grid of groups, solved branch by branch, stored point by point.

A study is a grid (the product of the values of each group) for one model and
cover. Its points are solved in **branches**: all points that differ only in the
branch axis (``h0`` when it is swept, else the first swept group), in order, by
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
from collections.abc import Callable, Iterator, Sequence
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
from .._models import get_model, resume, trace
from .._params import GROUP_NAMES, NipParameters
from .._result import PROFILES, Result
from .._version import __version__

SCALARS = ("q_star", "load", "p_max", "x_p_max", "h_min", "x_h_min", "residual_norm",
           "newton_iterations", "converged", "wall_time")
ENGINES = ("serial", "processes", "dask")
STATUS_CODES = {"missing": 0, "done": 1, "failed": 2}


# --------------------------------------------------------------------------- study
def parse_values(name: str, text: str | float | Sequence[float]) -> list[float]:
    """The values of one group: a number ``a``, a list ``a,b,c``, a range ``START:STOP:N``
    (N evenly spaced values, ends included) or ``START:STOP:N:log`` (N log-spaced values,
    ends included; both ends > 0, or both < 0).

    Anything else (no value, NaN, a range with an infinite end or N < 1) is an
    :class:`InputError` naming ``name``. Infinity in a list is left to the group's own
    check (``de = inf`` is an elastic cover).
    """
    if isinstance(text, (int, float)):
        values = [float(text)]
    elif isinstance(text, str):
        values = _parse_text(name, text)
    else:
        try:
            values = [float(v) for v in text]
        except (TypeError, ValueError):
            raise InputError(name, f"expected a list of numbers, got {text!r}") from None
    if not values:
        raise InputError(name, f"has no value; {_USAGE}")
    if any(math.isnan(v) for v in values):
        raise InputError(name, f"NaN is not a value; got {text!r}")
    return values


_USAGE = "give a number, a list a,b,c or a range START:STOP:N (START:STOP:N:log)"


def _parse_text(name: str, text: str) -> list[float]:
    s = text.strip()
    if not s:
        raise InputError(name, f"is empty; {_USAGE}")
    if ":" not in s:
        try:
            return [float(v) for v in s.split(",") if v.strip()]
        except ValueError:
            raise InputError(name, f"{_USAGE}; got {text!r}") from None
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
    return [float(v) for v in grid]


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
    base: NipParameters = field(default_factory=NipParameters)
    model: str = "lubrication"
    numerics: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        model = get_model(self.model)
        grid = {}
        for name, values in self.grid.items():
            if name not in GROUP_NAMES:
                raise InputError(name, f"is not a group; known: {', '.join(GROUP_NAMES)}")
            vals = tuple(float(v) for v in values)
            if not vals:
                raise InputError(name, "has no values")
            if len(set(vals)) != len(vals):
                raise InputError(name, "lists a value twice")
            grid[name] = vals
        object.__setattr__(self, "grid", grid)
        if self.axis not in model.continuable:
            raise InputError(self.axis, f"cannot be the branch axis of the {model.name} "
                                        f"model; sweep one of {', '.join(model.continuable)}")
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
        swept = [n for n, v in self.grid.items() if len(v) > 1]
        if "h0" in swept:
            return "h0"
        return swept[0] if swept else (self.dims[0] if self.dims else "h0")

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
        return Case(model=self.model, cover=self.cover, numerics=self.numerics, h0=p.h0,
                    es=p.es, ratio=p.ratio, de=p.de, thickness=p.thickness,
                    speed_ratio=p.speed_ratio, re=p.re, extent=p.extent,
                    radius_ratio=p.radius_ratio)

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
    """The study directory: ``study.json`` and one ``points/NNNNNN.npz`` per point."""

    def __init__(self, directory: Path | str) -> None:
        self.directory = Path(directory)
        self.points_dir = self.directory / "points"

    # -- the study description
    def create_or_check(self, spec: StudySpec) -> None:
        path = self.directory / "study.json"
        if path.exists():
            existing = self.spec()
            if existing.to_dict() != spec.to_dict():
                raise StoreError(f"{self.directory} holds a different study (see its "
                                 "study.json); choose another --out directory or remove it")
            return
        if self.points_dir.exists() and any(self.points_dir.iterdir()):
            raise StoreError(f"{self.directory} has point files but no study.json: not a "
                             "rollnip study store, or a damaged one; refusing to overwrite")
        self.points_dir.mkdir(parents=True, exist_ok=True)
        atomic_write_text(path, to_json({"rollnip_version": __version__,
                                         "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                                         "study": spec.to_dict()}) + "\n")

    def spec(self) -> StudySpec:
        path = self.directory / "study.json"
        if not path.exists():
            raise StoreError(f"{self.directory} is not a rollnip study (no study.json)")
        try:
            data = json.loads(path.read_text())
            return StudySpec.from_dict(data["study"])
        except (json.JSONDecodeError, KeyError, TypeError, UnicodeDecodeError) as exc:
            raise StoreError(f"{path} is corrupt ({type(exc).__name__}: {exc}); "
                             "it is left as it is") from None
        except InputError as exc:
            raise StoreError(f"{path} describes an invalid study: {exc}") from None

    # -- one run at a time
    def lock(self) -> None:
        """Take the store for this process (``study.lock`` holds the pid); a lock left by a
        process that no longer runs (killed) is taken over, and its temporary files,
        never valid data, are removed."""
        path = self.directory / "study.lock"
        for _ in range(2):
            try:
                fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                try:
                    pid = int(path.read_text().strip() or 0)
                except (OSError, ValueError):
                    pid = 0
                if pid and pid != os.getpid() and _alive(pid):
                    raise StoreError(f"{self.directory} is in use by another run (pid {pid}); "
                                     "wait for it or stop it") from None
                path.unlink(missing_ok=True)
                continue
            with os.fdopen(fd, "w") as fh:
                fh.write(str(os.getpid()))
            break
        for tmp in self.points_dir.glob(".*.tmp"):
            tmp.unlink(missing_ok=True)

    def unlock(self) -> None:
        (self.directory / "study.lock").unlink(missing_ok=True)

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
        except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError,
                json.JSONDecodeError) as exc:
            raise StoreError(f"{path} is corrupt or truncated ({type(exc).__name__}); it is "
                             "left as it is: move it away to recompute that point") from None
        if rec.get("index") != index or rec.get("status") not in ("done", "failed"):
            raise StoreError(f"{path} does not hold point {index} of this study; it is left "
                             "as it is: move it away to recompute that point")
        return rec

    def indices(self) -> list[int]:
        """Flat indices of the stored point files, in order."""
        if not self.points_dir.exists():
            return []
        return sorted(int(p.stem) for p in self.points_dir.glob("*.npz") if p.stem.isdigit())

    def statuses(self) -> dict[int, str]:
        """Status of every stored point (reads the small metadata of each file)."""
        return {i: self.read_point(i, arrays=False)["status"] for i in self.indices()}


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


# --------------------------------------------------------------------------- solving
def solve_branch(spec_dict: dict[str, Any], indices: Sequence[int],
                 start: tuple[int, np.ndarray] | None = None,
                 directory: str | None = None, run_id: str = "") -> list[dict[str, Any]]:
    """Solve the points ``indices`` of one branch in order, by continuation along the
    study's axis (:func:`rollnip.trace`, the same for every model).

    ``start``: (index, state) of an already finished point of the branch to continue
    from (one Newton solve confirms it). With ``directory`` each point is written to
    the store as soon as it is solved. Returns the records (also of failed points).
    Runs in a worker: plain arguments, no shared state.
    """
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

    message = ""
    try:
        first, guess = spec.case(todo[0]), None
        if start is not None:
            resumed = resume(spec.case(start[0]), start[1])
            if resumed is not None:
                first, guess = resumed.case, resumed
        values = [getattr(spec.params(i), spec.axis) for i in todo]
        branch = trace(first, spec.axis, values, start=guess, on_result=on_result,
                       raise_on_failure=False)
        message = "" if branch.completed else branch.message
    except RollnipError as exc:
        message = str(exc)
    for index in todo[len(records):]:
        emit(_failed_record(spec, index, message, run_id))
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
    computed: int
    wall_time: float
    files: dict[str, Path]
    failures: dict[int, str]

    @property
    def completed(self) -> bool:
        return self.done == self.total


def run_study(spec: StudySpec, directory: Path | str, *, engine: str = "processes",
              workers: int | None = None, scheduler: str | None = None,
              retry_failed: bool = False, progress: bool = True, plot: bool = True,
              on_branch: Callable[[list[dict[str, Any]]], None] | None = None) -> StudyResult:
    """Run (or resume) a study into ``directory``; see the module docstring."""
    if engine not in ENGINES:
        raise InputError("engine", f"must be one of {', '.join(ENGINES)}, got {engine!r}")
    if workers is not None and workers < 1:
        raise InputError("workers", f"must be >= 1, got {workers}")
    t0 = time.perf_counter()
    store = StudyStore(directory)
    store.create_or_check(spec)
    store.lock()
    try:
        return _run_locked(spec, store, engine, workers, scheduler, retry_failed, progress,
                           plot, on_branch, t0)
    finally:
        store.unlock()


def _run_locked(spec: StudySpec, store: StudyStore, engine: str, workers: int | None,
                scheduler: str | None, retry_failed: bool, progress: bool, plot: bool,
                on_branch: Callable[[list[dict[str, Any]]], None] | None, t0: float
                ) -> StudyResult:
    write_inputs(store.directory, {"command": "sweep", **spec.to_dict(), "engine": engine,
                                   "workers": workers, "scheduler": scheduler,
                                   "retry_failed": retry_failed})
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
    run_id = uuid.uuid4().hex[:12]
    total_todo = sum(len(t[0]) for t in tasks)
    bar = _Progress(total_todo, progress)
    computed = 0
    try:
        for records in _execute(spec, tasks, store, engine, workers, scheduler, run_id):
            computed += len(records)
            bar.update(len(records), sum(r["status"] == "failed" for r in records))
            if on_branch is not None:
                on_branch(records)
    finally:
        bar.close()
        collected = collect(store)
        files = write_tables(store, plot=plot, collected=collected)
    _, data, reasons = collected
    return StudyResult(
        directory=store.directory, total=spec.size,
        done=int(np.sum(data["status"] == STATUS_CODES["done"])),
        failed=int(np.sum(data["status"] == STATUS_CODES["failed"])),
        skipped=len(skip), computed=computed, wall_time=time.perf_counter() - t0,
        files=files, failures=reasons)


def _execute(spec: StudySpec, tasks: list[tuple[list[int], Any]], store: StudyStore,
             engine: str, workers: int | None, scheduler: str | None, run_id: str
             ) -> Iterable[list[dict[str, Any]]]:
    """Run the branch tasks on the engine; yield each branch's records as it finishes."""
    spec_dict = spec.to_dict()
    directory = str(store.directory)
    if not tasks:
        return
    if engine == "serial" or (engine == "processes" and (len(tasks) == 1 or workers == 1)):
        for todo, start in tasks:
            yield solve_branch(spec_dict, todo, start, directory, run_id)
        return
    if engine == "processes":
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor, as_completed

        n = workers or os.cpu_count() or 1
        # fork is fast, but not after JAX (multithreaded) was imported in this process
        fork_ok = sys.platform.startswith("linux") and "jax" not in sys.modules
        ctx = mp.get_context("fork" if fork_ok else "spawn")
        with ProcessPoolExecutor(max_workers=min(n, len(tasks)), mp_context=ctx) as pool:
            futures = [pool.submit(solve_branch, spec_dict, todo, start, directory, run_id)
                       for todo, start in tasks]
            for fut in as_completed(futures):
                yield fut.result()
        return
    # dask: an existing scheduler, or a local cluster of `workers` processes
    try:
        from dask.distributed import Client, LocalCluster
        from dask.distributed import as_completed as dask_completed
    except ImportError:
        raise InputError("engine", "the dask engine needs dask.distributed: "
                                   "pip install 'rollnip[dask]'") from None
    cluster = None
    if scheduler:
        try:
            client = Client(scheduler, timeout=10)
        except (OSError, TimeoutError) as exc:
            raise InputError("scheduler", f"cannot reach the Dask scheduler at {scheduler}: "
                                          f"{exc}") from None
        target = None  # workers may not share our file system: the client writes
    else:
        cluster = LocalCluster(n_workers=workers or 2, threads_per_worker=1,
                               processes=True, dashboard_address=None)
        client = Client(cluster)
        target = directory
    try:
        dask_futures = [client.submit(solve_branch, spec_dict, todo, start, target, run_id,
                                      pure=False) for todo, start in tasks]
        for fut in dask_completed(dask_futures):
            records = fut.result()
            if target is None:
                for rec in records:
                    store.write_point(rec)
            yield records
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


class _Progress:
    def __init__(self, total: int, enabled: bool) -> None:
        self.bar = None
        self.failed = 0
        if enabled and total:
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, unit="pt", file=sys.stderr, dynamic_ncols=True,
                                desc="points", disable=None)
            except ImportError:  # pragma: no cover
                self.bar = None

    def update(self, n: int, failed: int) -> None:
        self.failed += failed
        if self.bar is not None:
            self.bar.set_postfix(failed=self.failed, refresh=False)
            self.bar.update(n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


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
            raise StoreError(f"{store.point_path(index)} is not a point of this study")
        rec = store.read_point(index)
        pos = np.unravel_index(index, shape) if shape else ()
        status[pos] = STATUS_CODES[rec["status"]]
        if rec["status"] == "failed":
            reasons[index] = str(rec["reason"])
            continue
        for k in SCALARS:
            scalars[k][pos] = float(rec[k])
        for k in PROFILES:  # stores written before "deflection" called it "d"
            arr = np.asarray(rec[k] if k in rec or k != "deflection" else rec["d"], dtype=float)
            if k not in profiles:
                profiles[k] = np.full(shape + arr.shape, np.nan)
            if profiles[k].shape[len(shape):] == arr.shape:
                profiles[k][pos] = arr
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
    attrs = {"title": "rollnip study", "rollnip_version": __version__, "model": spec.model,
             "cover": spec.cover, "branch_axis": spec.axis,
             "base": json.dumps(spec.base.as_dict()), "numerics": json.dumps(spec.numerics),
             "status_codes": "0 missing, 1 done, 2 failed",
             "failures": json.dumps({str(k): v for k, v in reasons.items()})}
    files["netcdf"] = d / "sweep.nc"
    write_netcdf_grid(files["netcdf"], spec.dims, spec.grid, data, attrs)
    # CSV: one row per stored point, grid order
    flat = [i for i in range(spec.size) if data["status"].flat[i]]
    cols: dict[str, list[Any]] = {"index": flat}
    for name in GROUP_NAMES:
        cols[name] = [getattr(spec.params(i), name) for i in flat]
    cols["status"] = [("", "done", "failed")[int(data["status"].flat[i])] for i in flat]
    for k in SCALARS:
        cols[k] = [data[k].flat[i] for i in flat]
    cols["reason"] = [reasons.get(i, "") for i in flat]
    files["csv"] = d / "sweep.csv"
    atomic_write_text(files["csv"], csv_text(cols))
    if plot:
        try:
            from ._plots import plot_study

            files.update(plot_study(spec, data, d, quantities))
        except RollnipError:
            pass
    return files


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
    ds.attrs.update({"cover": spec.cover, "model": spec.model, "branch_axis": spec.axis,
                     "failures": json.dumps({str(k): r for k, r in reasons.items()})})
    return ds
