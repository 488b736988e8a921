"""Figures (matplotlib, imported only when a figure is drawn; Agg canvas, no pyplot)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._errors import RollnipError


def _figure(width: float = 7.0, height: float = 5.0) -> Any:
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:  # pragma: no cover - depends on the installed extras
        raise RollnipError("plots need matplotlib: pip install 'rollnip[plot]'") from None
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Any, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=120)
    tmp.replace(path)
    return path


def plot_pressure_and_gap(results: Sequence[Any], path: Path, title: str = "") -> Path:
    """Pressure (top), film thickness (middle) and cover deflection (bottom, where a
    result has one) along the nip, one line per result.

    Each result has ``x``, ``p``, ``h`` (and ``deflection``) arrays and a ``label``
    attribute or ``cover``.
    """
    deformable = [r for r in results if np.any(np.asarray(getattr(r, "deflection", 0.0)))]
    rows = 3 if deformable else 2
    fig = _figure(7.0, 7.5 if deformable else 6.0)
    axes = fig.subplots(rows, 1, sharex=True)
    ax_p, ax_h = axes[0], axes[1]
    for r in results:
        label = getattr(r, "label", None) or r.cover
        ax_p.plot(r.x, r.p, label=f"{label}: q* = {r.q_star:.4g}")
        ax_h.plot(r.x, r.h, label=label)
        if r in deformable:
            axes[2].plot(r.x, r.deflection, label=label)
    for r in results:  # a film split: where the liquid leaves at its meniscus
        x_m = (getattr(r, "extras", None) or {}).get("x_meniscus")
        if x_m is not None and np.isfinite(x_m):
            for ax in axes:
                ax.axvline(x_m, color="0.4", ls=":", lw=1)
            ax_h.plot([], [], color="0.4", ls=":", lw=1,
                      label=f"meniscus, x = {x_m:.4g} (beyond: the gap between the rolls)")
    ax_p.set_ylabel(r"pressure $p R/(\mu V)$")
    ax_h.set_ylabel(r"film thickness $h/R$")
    axes[-1].set_xlabel(r"$x/R$")
    ax_h.set_yscale("log")
    ax_p.axhline(0.0, color="0.6", lw=0.5)
    ax_p.legend(fontsize=8)
    if any((getattr(r, "extras", None) or {}).get("x_meniscus") is not None for r in results):
        ax_h.legend(fontsize=8)
    ax_p.set_title(title, fontsize=9)
    if deformable:
        axes[2].set_ylabel("cover deflection / R\n(> 0: opens the gap)", fontsize=9)
        axes[2].axhline(0.0, color="0.6", lw=0.5)
    for ax in axes:
        ax.grid(alpha=0.3)
    # zoom on the nip: where the film is within 20x its minimum
    h = np.concatenate([np.asarray(r.h) for r in results])
    x = np.concatenate([np.asarray(r.x) for r in results])
    near = x[h < 20.0 * h.min()]
    if near.size:
        pad = 0.5 * (near.max() - near.min()) + 1e-3
        ax_h.set_xlim(max(x.min(), near.min() - pad), min(x.max(), near.max() + pad))
    return _save(fig, path)


def plot_curve(x: Sequence[float], ys: dict[str, Sequence[float]], path: Path, xlabel: str,
               ylabel: str, title: str = "", logx: bool = False) -> Path:
    """Curves y(x) (e.g. q* against H0/R), one per entry of ``ys``."""
    fig = _figure()
    ax = fig.subplots()
    for label, y in ys.items():
        ax.plot(x, y, "o-", ms=3, label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if logx:
        ax.set_xscale("log")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    if len(ys) > 1:
        ax.legend(fontsize=8)
    return _save(fig, path)
