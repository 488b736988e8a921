"""The reference paper's figures, recomputed: each a PNG with its data beside it (CSV).

* ``fig5``: q* against H0/R, elastic cover (De -> inf), several Es, with the rigid line.
* ``fig7``: q* against the ratio beta1/(beta0+beta1) at H0/R = -2e-3, Es = 1e-4, De = 1e-2.
* ``fig8``: q* against De at the same point, ratio 0.1 and 0.3.
* ``fig9``: pressure on roll A at several De, H0/R = -2e-3, Es = 1e-4, ratio 0.3.
* ``models``: the cross-model view, q* against H0/R for every lubrication cover (and
  the 2D model when it is available), so a user sees where the cheap models hold.

S = 1 and L/R = 0.05 throughout, as in the paper. The model that computes a figure is
a :class:`FigureModel`: a name and a ``branch(params, parameter, values)`` callable
returning results with ``q_star``, ``x``, ``p`` and ``h``. The lubrication stand-in
uses the ``sls`` cover with the same groups (docs/physics.md, section 2); the 2D model
plugs in the same way. (Fig. 6, the deformed domains, needs the 2D model.)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._io import atomic_write_text, csv_text, write_inputs
from ._params import NipParameters

BASE = NipParameters(h0=-2e-3, es=1e-4, ratio=0.3, de=1e-2, thickness=0.05, speed_ratio=1.0)
FIG5_H0 = tuple(float(v) for v in np.round(np.linspace(1e-2, -5e-3, 31), 12))
FIGURES = ("fig5", "fig7", "fig8", "fig9", "models")

Branch = Callable[[NipParameters, str, Sequence[float]], Sequence[Any]]


@dataclass(frozen=True)
class FigureModel:
    """What computes the figures: ``branch(params, parameter, values)`` -> results."""

    name: str
    branch: Branch
    fig5_es: tuple[float, ...] = (1e-5, 1e-4, 1e-3)


def _lubrication_branch(cover: str, params: NipParameters, parameter: str,
                        values: Sequence[float]) -> list[Any]:
    """The branch up to where it stops (a figure shows what exists, and says so)."""
    from ._errors import RollnipError
    from .lubrication import trace_lubrication

    found: list[Any] = []
    try:
        trace_lubrication(params.replace(**{parameter: values[0]}), cover, parameter, values,
                          on_result=found.append)
    except RollnipError:  # the cover reached its core, or the model left its range
        pass
    return found


def lubrication_model(cover: str = "sls") -> FigureModel:
    # Es of the spring/sls covers is mu V/(K R^2): Fig. 5 uses softer to stiffer covers
    # whose curves meet the rigid line inside the H0 range shown
    return FigureModel(f"lubrication ({cover} cover, its Es = mu V/(K R^2))",
                       lambda params, parameter, values: _lubrication_branch(
                           cover, params, parameter, values), fig5_es=(1e-6, 1e-5, 1e-4))


def _save_pair(out: Path, name: str, fig: Any, columns: Mapping[str, Sequence[Any]]) -> Path:
    from ._plotting import _save

    atomic_write_text(out / f"{name}.csv", csv_text(columns))
    return _save(fig, out / f"{name}.png")


def fig5(model: FigureModel, out: Path) -> Path:
    from ._plotting import _figure
    from .lubrication import rigid_flow_rate_quadrature

    fig = _figure()
    ax = fig.subplots()
    columns: dict[str, list[float]] = {"h0": list(FIG5_H0)}
    elastic = BASE.replace(de=math.inf)
    for es in model.fig5_es:
        res = model.branch(elastic.replace(es=es), "h0", FIG5_H0)
        q = [r.q_star for r in res] + [math.nan] * (len(FIG5_H0) - len(res))
        columns[f"q_star_es_{es:g}"] = q
        ax.plot(FIG5_H0, q, "o-", ms=3, label=f"Es = {es:g}")
    positive = [h for h in FIG5_H0 if h > 0]
    rigid = [rigid_flow_rate_quadrature(BASE.replace(h0=h, es=0.0)) for h in positive]
    columns["q_star_rigid"] = rigid + [math.nan] * (len(FIG5_H0) - len(rigid))
    ax.plot(positive, rigid, "k-", label="rigid rolls")
    ax.set_xlabel("$H_0/R$")
    ax.set_ylabel("q*")
    ax.set_title(f"Fig. 5: elastic cover (De -> inf), {model.name}", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save_pair(out, "fig5", fig, columns)


def fig7(model: FigureModel, out: Path) -> Path:
    from ._plotting import _figure

    ratios = tuple(float(v) for v in np.linspace(0.0, 0.6, 13))
    res = model.branch(BASE, "ratio", ratios)
    q = [r.q_star for r in res]
    fig = _figure()
    ax = fig.subplots()
    ax.plot(ratios[: len(q)], q, "o-", ms=3)
    ax.set_xlabel(r"$\beta_1/(\beta_0+\beta_1)$")
    ax.set_ylabel("q*")
    ax.set_title(f"Fig. 7: H0/R = -2e-3, Es = 1e-4, De = 1e-2; {model.name}", fontsize=9)
    ax.grid(alpha=0.3)
    return _save_pair(out, "fig7", fig, {"ratio": ratios[: len(q)], "q_star": q})


def fig8(model: FigureModel, out: Path) -> Path:
    from ._plotting import _figure

    des = tuple(float(v) for v in np.logspace(-4, 1, 16))
    fig = _figure()
    ax = fig.subplots()
    columns: dict[str, Sequence[float]] = {"de": des}
    for ratio in (0.1, 0.3):
        res = model.branch(BASE.replace(ratio=ratio), "de", des)
        q = [r.q_star for r in res] + [math.nan] * (len(des) - len(res))
        columns[f"q_star_ratio_{ratio:g}"] = q
        ax.plot(des, q, "o-", ms=3, label=f"ratio = {ratio:g}")
        elastic = model.branch(BASE.replace(ratio=ratio, de=math.inf), "h0", [BASE.h0])
        ax.axhline(elastic[0].q_star, ls=":", color=ax.lines[-1].get_color(), lw=1)
    ax.set_xscale("log")
    ax.set_xlabel("De")
    ax.set_ylabel("q*")
    ax.set_title(f"Fig. 8: H0/R = -2e-3, Es = 1e-4 (dotted: De -> inf); {model.name}",
                 fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save_pair(out, "fig8", fig, columns)


def fig9(model: FigureModel, out: Path) -> Path:
    from ._plotting import _figure

    des = (1e-3, 1e-2, 1e-1, 1.0)
    res = model.branch(BASE, "de", des)
    fig = _figure()
    ax = fig.subplots()
    columns: dict[str, Sequence[float]] = {"x": res[0].x}
    for de, r in zip(des, res, strict=False):
        ax.plot(r.x, r.p, label=f"De = {de:g}")
        columns[f"p_de_{de:g}"] = r.p
    ax.set_xlim(-0.1, 0.1)
    ax.set_xlabel("$x/R$")
    ax.set_ylabel(r"pressure on roll A, $p R/(\mu V)$")
    ax.set_title(f"Fig. 9: H0/R = -2e-3, Es = 1e-4, ratio 0.3; {model.name}", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save_pair(out, "fig9", fig, columns)


def cross_models(models: Sequence[FigureModel], out: Path) -> Path:
    """q* against H0/R at Es = 1e-4, ratio 0.3, De = 1e-2 for every model given."""
    from ._errors import RollnipError
    from ._plotting import _figure
    from .lubrication import rigid_flow_rate_quadrature

    h0 = FIG5_H0
    fig = _figure()
    ax = fig.subplots()
    columns: dict[str, Sequence[float]] = {"h0": h0}
    for m in models:
        try:
            res = m.branch(BASE, "h0", h0)
        except RollnipError:
            res = []
        q = [r.q_star for r in res] + [math.nan] * (len(h0) - len(res))
        columns[m.name] = q
        reached = f" (to H0/R = {res[-1].params.h0:g})" if 0 < len(res) < len(h0) else ""
        ax.plot(h0, q, "o-", ms=3, label=m.name + (reached if res else
                                                    ": no solution in range"))
    positive = [h for h in h0 if h > 0]
    ax.plot(positive, [rigid_flow_rate_quadrature(BASE.replace(h0=h, es=0.0))
                       for h in positive], "k-", label="rigid rolls")
    ax.set_xlabel("$H_0/R$")
    ax.set_ylabel("q*")
    ax.set_title("the same nip by each model: Es = 1e-4, ratio 0.3, De = 1e-2 "
                 "(thin layer: Es_G = Es/(1 - ratio/2))", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save_pair(out, "models", fig, columns)


def thin_layer_model() -> FigureModel:
    """The thin incompressible layer with the 2D cover's elastic shear modulus,
    G = (beta0 + beta1)(1 - ratio/2), so Es_G = Es/(1 - ratio/2). Its branch stops
    where the model leaves its range (narrow nips)."""
    return FigureModel("lubrication (thin-layer cover)",
                       lambda params, parameter, values: _lubrication_branch(
                           "thin-layer", params.replace(es=params.es / (1 - params.ratio / 2)),
                           parameter, values))


def fem_model(mesh: str = "coarse", extent: float = 0.3) -> FigureModel:
    """The 2D model (rollnip.ehl) along H0, viscoelastic cover, as a figure model."""

    def branch(params: NipParameters, parameter: str, values: Sequence[float]) -> Sequence[Any]:
        from . import ehl
        from ._errors import ConvergenceError

        if parameter != "h0":
            raise ValueError("the 2D figure model continues in h0 only")
        trace: Any
        try:
            trace = ehl.trace_nip(list(values), params.es, params.ratio, params.de,
                                  params.thickness, cover="viscoelastic", mesh=mesh,
                                  extent=extent)
        except ConvergenceError as exc:  # keep the part of the branch that was found
            trace = getattr(exc, "trace", None)
            if trace is None:
                return []
        return [_HasH0(r) for r in trace.results]

    return FigureModel(f"2D model ({mesh} mesh)", branch)


class _HasH0:
    """A 2D result with the ``params.h0`` and ``q_star`` the figures read."""

    def __init__(self, nip: Any) -> None:
        self.q_star = nip.q_star
        self.params = BASE.replace(h0=nip.h0)


def make_fem_figures(out: Path, mesh: str = "coarse",
                     echo: Callable[[str], None] = print) -> dict[str, Path]:
    """The paper's Figs. 5-9 by the 2D model, and the cross-model view with it."""
    from .ehl._figures import FIG5_ES, N_GAPS, paper_figures

    extent = 0.3  # the 2D figures' domain (paper_figures' and fem_model's default)
    write_inputs(out, {"command": "figures", "model": "fem", "mesh": mesh,
                       "base": BASE.replace(extent=extent).as_dict(),
                       "fig5_es": list(FIG5_ES), "fig5_gaps": N_GAPS,
                       "lubrication_models_extent": BASE.extent})
    paths = {f"fig{n}": Path(p) for n, p in
             paper_figures(out, mesh=mesh, extent=extent, echo=echo).items()}
    paths["models"] = cross_models([fem_model(mesh, extent), lubrication_model("spring"),
                                    lubrication_model("sls"), thin_layer_model()], out)
    echo(f"models: {paths['models']}")
    return paths


def make_figures(out: Path, model: FigureModel | None = None,
                 which: Sequence[str] = FIGURES,
                 echo: Callable[[str], None] = print) -> dict[str, Path]:
    """Recompute the figures in ``which`` into ``out``; returns name -> PNG path."""
    model = model or lubrication_model("sls")
    write_inputs(out, {"command": "figures", "model": model.name, "figures": list(which),
                       "base": BASE.as_dict(), "fig5_es": list(model.fig5_es)})
    makers: dict[str, Callable[[], Path]] = {
        "fig5": lambda: fig5(model, out),
        "fig7": lambda: fig7(model, out),
        "fig8": lambda: fig8(model, out),
        "fig9": lambda: fig9(model, out),
        "models": lambda: cross_models([lubrication_model("spring"), lubrication_model("sls"),
                                        thin_layer_model()]
                                       + ([model] if not model.name.startswith("lubrication")
                                          else []), out),
    }
    paths: dict[str, Path] = {}
    for name in which:
        paths[name] = makers[name]()
        echo(f"{name}: {paths[name]}")
    return paths
