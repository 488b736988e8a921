"""Figures of a stored study: curves along the branch axis, or maps over two groups.

Each axis names its group by symbol and scale (``H0/R``, ``De = lambda V/R``, ...) and
each quantity likewise (``q* = Q/(2VR)``, ``W/(mu V)``, ``p_max/(mu V/R)``). An axis is
logarithmic only when its grid values are positive and about geometrically spaced.
Failed points are marked with a red x (on a curve's axis, or in a map's cell) and
counted in the legend; points not computed yet are marked in a map and counted.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .._plotting import _figure, _save

# axis labels: symbol and scale of each group
LABELS = {
    "h0": r"$H_0/R$",
    "es": r"elasticity number $E_s$",
    "ratio": r"$\beta_1/(\beta_0+\beta_1)$",
    "de": r"$De = \lambda V/R$",
    "thickness": r"cover thickness $L/R$",
    "speed_ratio": r"speed ratio $S = V_A/V_B$",
    "re": r"$Re = \rho V R/\mu$",
    "extent": r"inlet, outlet at $x = \mp X$: $X/R$",
    "radius_ratio": r"$R_A/R_B$",
    "ca": r"capillary number $Ca = \mu V_B/\sigma$",
}
# Es and the ratio by cover (docs/physics.md, section 1): K per unit area for spring and
# sls, G for the thin layer, beta0 + beta1 for the 2D covers and the exact layer
ES_LABELS = {
    "spring": r"$E_s = \mu V/(K R^2)$",
    "sls": r"$E_s = \mu V/((K_0+K_1) R^2)$",
    "thin-layer": r"$E_{s,G} = \mu V/(G R)$",
    "elastic": r"$E_s = \mu V/((\beta_0+\beta_1) R)$",
    "viscoelastic": r"$E_s = \mu V/((\beta_0+\beta_1) R)$",
    "layer": r"$E_s = \mu V/((\beta_0+\beta_1) R)$",
}
RATIO_LABELS = {"sls": r"$K_1/(K_0+K_1)$"}
# short names, for legends and titles
SYMBOLS = {"h0": r"$H_0/R$", "es": r"$E_s$", "ratio": r"$\beta_1/(\beta_0+\beta_1)$",
           "de": r"$De$", "thickness": r"$L/R$", "speed_ratio": r"$S$", "re": r"$Re$",
           "extent": r"$X/R$", "radius_ratio": r"$R_A/R_B$", "ca": r"$Ca$"}
QUANTITIES = {"q_star": r"flow rate $q^* = Q/(2VR)$",
              "load": r"load $W/(\mu V)$",
              "p_max": r"peak pressure $p_{\max}/(\mu V/R)$",
              "film_a": r"film on roll A $/R$",
              "film_b": r"film on roll B $/R$",
              "x_meniscus": r"meniscus $x_m/R$"}
#: what a film-split study draws besides the quantities asked for
FILM_SPLIT_QUANTITIES = ("film_a", "film_b", "x_meniscus")
MODEL_NAMES = {"lubrication": "lubrication model", "fem": "2D model"}
FAILED = {"marker": "x", "color": "red", "ms": 7, "mew": 1.6, "ls": "none"}
MISSING = {"marker": "o", "mfc": "none", "mec": "0.55", "ms": 5, "ls": "none"}
DONE, FAILED_CODE, MISSING_CODE = 1, 2, 0


def label(name: str, cover: str) -> str:
    """The axis label of a group (symbol and scale; Es and the ratio by cover)."""
    if name == "es":
        return ES_LABELS.get(cover, LABELS["es"])
    if name == "ratio":
        return RATIO_LABELS.get(cover, LABELS["ratio"])
    return LABELS.get(name, name)


def symbol(name: str, cover: str) -> str:
    if name == "ratio" and cover in RATIO_LABELS:
        return RATIO_LABELS[cover]
    if name == "es" and cover == "thin-layer":
        return r"$E_{s,G}$"
    return SYMBOLS.get(name, name)


def log_spaced(values: Any) -> bool:
    """True for positive values spaced about geometrically (a log axis shows them evenly):
    at least a factor 4 between the ends, and log-steps more even than linear steps
    (two values: a factor 10 or more)."""
    x = np.sort(np.asarray(values, dtype=float))
    if x.size < 2 or not np.all(np.isfinite(x)) or x[0] <= 0.0:
        return False
    if x.size == 2:
        return bool(x[1] / x[0] >= 10.0)
    dlog, dlin = np.diff(np.log(x)), np.diff(x)
    if np.any(dlog <= 0.0):
        return False
    spread_log = dlog.std() / dlog.mean()
    spread_lin = dlin.std() / dlin.mean()
    return bool(x[-1] / x[0] >= 4.0 and spread_log < 0.5 and spread_log < spread_lin)


class _Axis:
    """Where a group's grid values go on a plot axis: the values themselves (log scale
    when log-spaced), or positions 0..n-1 labelled with the values when one is not
    finite (``de = inf``)."""

    def __init__(self, values: Any) -> None:
        self.values = np.asarray(values, dtype=float)
        self.finite = bool(np.all(np.isfinite(self.values)))
        self.log = self.finite and log_spaced(self.values)
        self.pos = self.values if self.finite else np.arange(self.values.size, dtype=float)

    def apply(self, set_scale: Any, set_ticks: Any) -> None:
        if self.log:
            set_scale("log")
        elif not self.finite:
            set_ticks(self.pos, [f"{v:.3g}" for v in self.values])

    def edges(self) -> np.ndarray:
        """Cell edges around each value (midway, in log space on a log axis)."""
        t = np.log(self.pos) if self.log else self.pos
        if t.size == 1:
            e = np.array([t[0] - 0.5, t[0] + 0.5])
        else:
            mid = 0.5 * (t[:-1] + t[1:])
            e = np.concatenate([[2.0 * t[0] - mid[0]], mid, [2.0 * t[-1] - mid[-1]]])
        return np.exp(e) if self.log else e


def plot_study(spec: Any, data: dict[str, np.ndarray], directory: Path,
               quantities: tuple[str, ...] = ("q_star", "load", "p_max")
               ) -> dict[str, Path]:
    """``q_star.png`` (and ``load.png``, ``p_max.png``; a film-split study also
    ``film_a.png``, ``film_b.png``, ``x_meniscus.png``): curves of each quantity along the
    branch axis, one per combination of the other swept groups; with exactly two swept
    groups of 4 or more values each, a map instead."""
    swept = [n for n in spec.dims if len(spec.grid[n]) > 1]
    status = np.asarray(data["status"])
    out: dict[str, Path] = {}
    if spec.numerics.get("outlet") == "film-split":  # the films a coater designs for
        quantities = (*quantities, *(k for k in FILM_SPLIT_QUANTITIES
                                     if k in data and k not in quantities))
    for key in quantities:
        path = directory / f"{key}.png"
        if len(swept) == 2 and all(len(spec.grid[n]) >= 4 for n in swept):
            out[key] = _map(spec, swept, data[key], status, QUANTITIES[key], path)
        else:
            out[key] = _curves(spec, data[key], status, QUANTITIES[key], path)
    return {f"plot_{k}": v for k, v in out.items()}


def _title(spec: Any, swept: list[str]) -> str:
    """Model, cover and the fixed groups the cover uses."""
    head = f"{MODEL_NAMES.get(spec.model, spec.model)}, {spec.cover} cover"
    if spec.numerics.get("outlet") == "film-split":
        head += ", film-split outlet"
    try:
        used = spec.case(0).used_groups
    except Exception:  # a study written by another version: just the head
        return head
    fixed = []
    for n in used:
        if n not in swept:
            value = spec.grid[n][0] if n in spec.grid else getattr(spec.base, n)
            fixed.append(f"{symbol(n, spec.cover)} = {value:.3g}")
    return head + ("\n" + ", ".join(fixed) if fixed else "")


def _curves(spec: Any, values: np.ndarray, status: np.ndarray, quantity: str,
            path: Path) -> Path:
    fig = _figure()
    ax = fig.subplots()
    axis = spec.axis
    ax_x = _Axis(spec.grid.get(axis, (getattr(spec.base, axis),)))
    k = spec.dims.index(axis) if axis in spec.dims else None
    others = [n for n in spec.dims if n != axis]
    swept_others = [n for n in others if len(spec.grid[n]) > 1]

    def rows(a: np.ndarray) -> np.ndarray:
        moved = np.moveaxis(a, k, -1) if k is not None else a[..., None]
        return moved.reshape(-1, moved.shape[-1])

    combos = list(np.ndindex(*[len(spec.grid[n]) for n in others]))
    many = len(combos) > 8
    failed_x: list[float] = []
    for row, row_status, combo in zip(rows(values), rows(status), combos, strict=True):
        text = ", ".join(f"{symbol(n, spec.cover)} = {spec.grid[n][i]:.3g}"
                         for n, i in zip(others, combo, strict=True) if n in swept_others)
        text = text or f"{spec.cover} cover"
        n_failed = int(np.sum(row_status == FAILED_CODE))
        if n_failed:
            failed_x.extend(ax_x.pos[row_status == FAILED_CODE])
            text += (" (all failed)" if n_failed == row.size else f" ({n_failed} failed)")
        ax.plot(ax_x.pos, row, "o-", ms=2.5 if many else 3.5, lw=1.2, label=text)
    if failed_x:
        # on the axis (a failed point has no value), at its grid position
        ax.plot(failed_x, np.full(len(failed_x), 0.02), transform=ax.get_xaxis_transform(),
                clip_on=False, zorder=5, label=f"failed ({len(failed_x)})", **FAILED)
        ax.margins(y=0.1)  # room for them below the lowest value
    ax.set_xlabel(label(axis, spec.cover))
    ax.set_ylabel(quantity)
    ax_x.apply(ax.set_xscale, ax.set_xticks)
    ax.set_title(_title(spec, [axis, *swept_others]), fontsize=9)
    ax.grid(alpha=0.3, which="both" if ax_x.log else "major")
    if swept_others or failed_x:
        ax.legend(fontsize=7, ncols=2 if many else 1)
    return _save(fig, path)


def _map(spec: Any, swept: list[str], values: np.ndarray, status: np.ndarray,
         quantity: str, path: Path) -> Path:
    fig = _figure()
    ax = fig.subplots()
    a, b = swept  # a: rows (y), b: columns (x)
    ia, ib = spec.dims.index(a), spec.dims.index(b)

    def plane(arr: np.ndarray) -> np.ndarray:
        moved = np.moveaxis(arr, (ia, ib), (0, 1))
        return moved.reshape(moved.shape[0], moved.shape[1], -1)[:, :, 0]

    v, st = plane(values), plane(status)
    ya, xb = _Axis(spec.grid[a]), _Axis(spec.grid[b])
    mesh = ax.pcolormesh(xb.edges(), ya.edges(), np.ma.masked_invalid(v), shading="flat",
                         cmap="viridis")
    fig.colorbar(mesh, ax=ax, label=quantity)
    for code, style, name in ((FAILED_CODE, FAILED, "failed"),
                              (MISSING_CODE, MISSING, "not computed")):
        rows, cols = np.nonzero(st == code)
        if rows.size:
            ax.plot(xb.pos[cols], ya.pos[rows], label=f"{name} ({rows.size})", **style)
    ax.set_xlabel(label(b, spec.cover))
    ax.set_ylabel(label(a, spec.cover))
    xb.apply(ax.set_xscale, ax.set_xticks)
    ya.apply(ax.set_yscale, ax.set_yticks)
    e_x, e_y = xb.edges(), ya.edges()
    ax.set_xlim(min(e_x[0], e_x[-1]), max(e_x[0], e_x[-1]))
    ax.set_ylim(min(e_y[0], e_y[-1]), max(e_y[0], e_y[-1]))
    ax.set_title(_title(spec, swept), fontsize=9)
    if np.any(st != DONE):  # below the figure, clear of the cells
        fig.legend(loc="outside lower center", ncols=2, fontsize=8, frameon=False)
    return _save(fig, path)
