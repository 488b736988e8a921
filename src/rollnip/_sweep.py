"""Parameter sweeps of the lubrication models: a grid of groups, branches by continuation.

The grid is the product of the values given for each group. Points are solved
branch by branch: along the branch axis (``h0`` when it is swept, else the first
swept group) by continuation, every other combination a branch of its own.
After every point the table (``sweep.csv``) is rewritten atomically, so a failing
or interrupted sweep keeps every point it finished; at the end come ``sweep.nc``
(netCDF) and a plot of q* against the branch axis.
"""

from __future__ import annotations

import itertools
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._errors import ConvergenceError, InputError, RollnipError
from ._io import atomic_write_text, csv_text, write_inputs, write_netcdf
from ._lubrication import LubricationOptions, LubricationResult
from ._lubrication_continuation import CONTINUABLE, trace_lubrication
from ._params import GROUP_NAMES, NipParameters

RESULT_COLUMNS = ("q_star", "load", "p_max", "x_p_max", "h_min", "x_h_min", "converged",
                  "newton_iterations", "residual_norm")


def parse_values(name: str, text: str | float | Sequence[float]) -> list[float]:
    """One value ``a``, a list ``a,b,c`` or a range ``START:STOP:N`` (N points, ends included)."""
    if isinstance(text, (int, float)):
        return [float(text)]
    if not isinstance(text, str):
        return [float(v) for v in text]
    s = text.strip()
    try:
        if ":" in s:
            parts = s.split(":")
            if len(parts) != 3:
                raise ValueError
            start, stop, n = float(parts[0]), float(parts[1]), int(parts[2])
            if n < 1:
                raise InputError(name, f"a range needs N >= 1 points, got {n}")
            return [float(v) for v in np.linspace(start, stop, n)]
        return [float(v) for v in s.split(",") if v.strip()]
    except ValueError:
        raise InputError(name, f"expected a number, a list a,b,c or a range START:STOP:N; "
                               f"got {text!r}") from None


@dataclass(frozen=True)
class SweepResult:
    rows: tuple[dict[str, Any], ...]
    completed: bool
    message: str
    files: dict[str, Path] = field(default_factory=dict)


def _row(res: LubricationResult) -> dict[str, Any]:
    summary = res.summary()
    return {**res.params.as_dict(), **{k: summary[k] for k in RESULT_COLUMNS}}


def run_sweep(
    base: NipParameters,
    cover: str,
    grid: dict[str, list[float]],
    out: Path | None = None,
    *,
    options: LubricationOptions | None = None,
    progress: bool = False,
    inputs: dict[str, Any] | None = None,
    on_result: Callable[[LubricationResult], None] | None = None,
) -> SweepResult:
    """Solve the lubrication model at every point of ``grid`` (group -> values)."""
    for name in grid:
        if name not in GROUP_NAMES:
            raise InputError(name, f"is not a group; known: {', '.join(GROUP_NAMES)}")
        if not grid[name]:
            raise InputError(name, "has no values")
    swept = [n for n, v in grid.items() if len(v) > 1]
    axis = "h0" if "h0" in swept else (swept[0] if swept else "h0")
    if axis not in CONTINUABLE:
        raise InputError(axis, f"cannot be the continuation axis; sweep one of "
                               f"{', '.join(CONTINUABLE)} instead")
    axis_values = grid.get(axis, [getattr(base, axis)])
    others = [n for n in grid if n != axis]
    combos = list(itertools.product(*(grid[n] for n in others)))
    # validate every point before any work
    for combo in combos:
        for v in axis_values:
            base.replace(**dict(zip(others, combo, strict=True)), **{axis: v})
    total = len(combos) * len(axis_values)
    rows: list[dict[str, Any]] = []
    files: dict[str, Path] = {}
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        files["inputs"] = write_inputs(out, {
            "command": "sweep", "model": "lubrication", "cover": cover,
            "base": base.as_dict(), "grid": grid, "branch_axis": axis,
            "numerics": _options_dict(options), **(inputs or {})})

    bar = _progress(total, progress)

    def store(res: LubricationResult) -> None:
        rows.append(_row(res))
        if out is not None:
            files["csv"] = out / "sweep.csv"
            atomic_write_text(files["csv"], csv_text(_columns(rows)))
        bar.update(1)
        if on_result is not None:
            on_result(res)

    message = "completed"
    completed = True
    try:
        for combo in combos:
            start = base.replace(**dict(zip(others, combo, strict=True)), **{axis: axis_values[0]})
            try:
                branch = trace_lubrication(start, cover, axis, axis_values, options=options,
                                           on_result=store)
            except ConvergenceError as exc:
                completed, message = False, f"{_describe(others, combo)}{exc}"
                continue
            if not branch.completed:
                completed = False
                last = rows[-1][axis] if rows else float("nan")
                message = (f"{_describe(others, combo)}branch stopped after {axis} = {last:g}: "
                           f"{branch.continuation.message}")
    finally:
        bar.close()
        if out is not None and rows:
            files["netcdf"] = out / "sweep.nc"
            write_netcdf(files["netcdf"], "point", _columns(rows),
                         {"title": "rollnip lubrication sweep", "cover": cover,
                          "branch_axis": axis, "completed": int(completed),
                          "message": message})
    if out is not None and rows:
        try:
            files["plot"] = plot_sweep(rows, axis, others, out / "q_star.png", cover)
        except RollnipError:
            pass
    return SweepResult(tuple(rows), completed, message, files)


def _describe(names: list[str], combo: tuple[float, ...]) -> str:
    if not names:
        return ""
    return "at " + ", ".join(f"{n} = {v:g}" for n, v in zip(names, combo, strict=True)) + ": "


def _columns(rows: list[dict[str, Any]]) -> dict[str, list[Any]]:
    return {k: [r[k] for r in rows] for k in rows[0]}


def _options_dict(options: LubricationOptions | None) -> dict[str, Any]:
    o = options or LubricationOptions()
    return {"n_cells": o.n_cells, "grading": o.grading, "gap_shape": o.gap_shape,
            "newton_atol": o.newton.atol, "newton_rtol": o.newton.rtol}


def plot_sweep(rows: list[dict[str, Any]], axis: str, others: list[str], path: Path,
               cover: str) -> Path:
    from ._plotting import plot_curve

    curves: dict[str, tuple[list[float], list[float]]] = {}
    for r in rows:
        label = ", ".join(f"{n}={r[n]:g}" for n in others if n in r) or cover
        xs, ys = curves.setdefault(label, ([], []))
        xs.append(r[axis])
        ys.append(r["q_star"])
    xlabel = {"h0": "$H_0/R$", "es": "Es", "de": "De", "ratio": r"$\beta_1/(\beta_0+\beta_1)$",
              "speed_ratio": "S", "thickness": "L/R"}.get(axis, axis)
    # one shared x axis: the first curve's
    first = next(iter(curves.values()))[0]
    same = all(len(x) == len(first) and np.allclose(x, first) for x, _ in curves.values())
    if same:
        return plot_curve(first, {k: y for k, (_, y) in curves.items()}, path, xlabel, "q*",
                          title=f"lubrication model, {cover} cover",
                          logx=axis in ("es", "de") and min(first) > 0)
    label, (x, y) = next(iter(curves.items()))
    return plot_curve(x, {label: y}, path, xlabel, "q*", title=f"lubrication, {cover} cover")


class _NoBar:
    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


def _progress(total: int, enabled: bool) -> Any:
    if not enabled:
        return _NoBar()
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return _NoBar()
    return tqdm(total=total, unit="pt", file=sys.stderr, dynamic_ncols=True,
                disable=None if math.isfinite(total) else True)
