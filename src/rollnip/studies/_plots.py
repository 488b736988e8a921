"""Figures of a stored study: curves along the branch axis, or maps over two groups."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .._plotting import _figure, _save

LABELS = {"h0": "$H_0/R$", "es": "Es", "de": "De", "ratio": r"$\beta_1/(\beta_0+\beta_1)$",
          "speed_ratio": "S", "thickness": "L/R", "extent": "extent", "re": "Re",
          "radius_ratio": "$R_A/R_B$"}
QUANTITIES = {"q_star": "q*", "load": r"load $W/(\mu V)$", "p_max": r"peak pressure $pR/(\mu V)$"}


def plot_study(spec: Any, data: dict[str, np.ndarray], directory: Path,
               quantities: tuple[str, ...] = tuple(QUANTITIES)) -> dict[str, Path]:
    """``q_star.png`` (and ``load.png``, ``p_max.png``): curves of each quantity along the
    branch axis, one per combination of the other swept groups; with exactly two swept
    groups of 4 or more values each, a map instead."""
    swept = [n for n in spec.dims if len(spec.grid[n]) > 1]
    out: dict[str, Path] = {}
    for key in quantities:
        label, values = QUANTITIES[key], data[key]
        if len(swept) == 2 and all(len(spec.grid[n]) >= 4 for n in swept):
            out[key] = _map(spec, swept, values, label, directory / f"{key}.png")
        else:
            out[key] = _curves(spec, values, label, directory / f"{key}.png")
    return {f"plot_{k}": v for k, v in out.items()}


def _curves(spec: Any, values: np.ndarray, label: str, path: Path) -> Path:
    fig = _figure()
    ax = fig.subplots()
    axis = spec.axis
    x = np.asarray(spec.grid.get(axis, (getattr(spec.base, axis),)))
    k = spec.dims.index(axis) if axis in spec.dims else None
    others = [n for n in spec.dims if n != axis and len(spec.grid[n]) > 1]
    moved = np.moveaxis(values, k, -1) if k is not None else values[..., None]
    flat = moved.reshape(-1, moved.shape[-1])
    combos = np.ndindex(*[len(spec.grid[n]) for n in spec.dims if n != axis])
    for row, combo in zip(flat, combos, strict=True):
        names = [n for n in spec.dims if n != axis]
        text = ", ".join(f"{n}={spec.grid[n][i]:g}" for n, i in zip(names, combo, strict=True)
                         if n in others)
        ax.plot(x, row, "o-", ms=3, label=text or spec.cover)
    ax.set_xlabel(LABELS.get(axis, axis))
    ax.set_ylabel(label)
    if axis in ("es", "de") and np.all(x > 0):
        ax.set_xscale("log")
    ax.set_title(f"{spec.model}, {spec.cover} cover", fontsize=9)
    ax.grid(alpha=0.3)
    if others:
        ax.legend(fontsize=7)
    return _save(fig, path)


def _map(spec: Any, swept: list[str], values: np.ndarray, label: str, path: Path) -> Path:
    fig = _figure()
    ax = fig.subplots()
    a, b = swept
    ia, ib = spec.dims.index(a), spec.dims.index(b)
    v = np.moveaxis(values, (ia, ib), (0, 1)).reshape(len(spec.grid[a]), len(spec.grid[b]), -1)
    v = v[:, :, 0]
    xa, xb = np.asarray(spec.grid[a]), np.asarray(spec.grid[b])
    mesh = ax.pcolormesh(xb, xa, v, shading="nearest")
    fig.colorbar(mesh, ax=ax, label=label)
    ax.set_xlabel(LABELS.get(b, b))
    ax.set_ylabel(LABELS.get(a, a))
    for name, setter in ((b, ax.set_xscale), (a, ax.set_yscale)):
        grid = np.asarray(spec.grid[name])
        if name in ("es", "de") and np.all(grid > 0):
            setter("log")
    ax.set_title(f"{spec.model}, {spec.cover} cover", fontsize=9)
    return _save(fig, path)
