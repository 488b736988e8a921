"""``rollnip demo``: the reference paper's base case with the best model available.

Base case (the paper's Figs. 7-9): H0/R = -2e-3, Es = 1e-4, ratio = 0.3, De = 1e-2,
L/R = 0.05, S = 1. The best model is the paper's 2D model (Navier-Stokes coupled to
the viscoelastic Christensen cover, ``rollnip.ehl``) when JAX is installed; without the
``fem`` extra, the viscoelastic lubrication model (``sls`` cover, same groups) with its
two elastic limits, spring(Es) (De -> inf) and spring(Es/(1 - ratio)) (De -> 0).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ._io import atomic_write_text, csv_text, to_json, write_inputs
from ._params import NipParameters
from .lubrication import LubricationResult, solve_lubrication

BASE_CASE = NipParameters(h0=-2e-3, es=1e-4, ratio=0.3, de=1e-2, thickness=0.05,
                          speed_ratio=1.0, extent=0.25)


@dataclass(frozen=True)
class _Labelled:
    label: str
    res: LubricationResult

    def __getattr__(self, name: str) -> Any:
        return getattr(self.res, name)


def base_case_results() -> dict[str, LubricationResult]:
    """The base case with the sls cover and its two elastic limits."""
    p = BASE_CASE
    return {
        "sls": solve_lubrication(p, "sls"),
        "spring, De -> inf": solve_lubrication(p, "spring"),
        "spring, De -> 0": solve_lubrication(p.replace(es=p.es / (1.0 - p.ratio)), "spring"),
    }


def run_demo(out: Path, echo: Callable[[str], None] = print, mesh: str = "default"
             ) -> dict[str, Any]:
    """Solve the base case, print q*, write the pressure/film plot and the results."""
    try:
        import jax  # noqa: F401
    except ImportError:
        return _run_lubrication_demo(out, echo)
    from . import ehl

    p = BASE_CASE
    echo("rollnip demo: the reference paper's base case")
    echo("  H0/R = -2e-3, Es = 1e-4, ratio = 0.3, De = 1e-2, L/R = 0.05, S = 1")
    echo(f"  model: 2D Navier-Stokes + viscoelastic Christensen cover ({mesh} mesh, "
         "continuation from H0/R = 4e-3)")
    nip = ehl.solve_nip(p.h0, p.es, p.ratio, p.de, p.thickness, cover="viscoelastic",
                        mesh=mesh, extent=0.3)
    lub = base_case_results()
    echo(f"  q* = {nip.q_star:.6g}")
    echo(f"  load W/(mu V) = {nip.load:.6g}, p_max = {nip.p_max:.6g} at x/R = "
         f"{nip.x_p_max:.4g}, minimum film h/R = {nip.h_min:.4g}, nip width "
         f"{nip.nip_width:.4g} R")
    echo(f"  (lubrication sls model, its own Es = mu V/(K R^2): q* = {lub['sls'].q_star:.6g})")
    write_inputs(out, {"command": "demo", "model": "fem", "cover": "viscoelastic",
                       "groups": {**BASE_CASE.as_dict(), "extent": 0.3}, "mesh": mesh})
    atomic_write_text(out / "result.json", to_json({"fem": nip.summary(),
                                                   **{f"lubrication {k}": r.summary()
                                                      for k, r in lub.items()}}) + "\n")
    atomic_write_text(out / "profile.csv", csv_text({"x": nip.x, "p": nip.pressure,
                                                     "h": nip.film}))
    nip.write_vtu(str(out / "nip"))
    from ._cli import _NipProfile

    _plot(out, [_NipProfile(nip, "2D model, viscoelastic cover")], echo)
    echo(f"  results: {out / 'result.json'}; ParaView: {out / 'nip_liquid.vtu'}, "
         f"{out / 'nip_cover.vtu'}")
    return {"fem": nip, **lub}


def _run_lubrication_demo(out: Path, echo: Callable[[str], None]
                          ) -> dict[str, Any]:
    results = base_case_results()
    main = results["sls"]
    echo("rollnip demo: the reference paper's base case")
    echo("  H0/R = -2e-3, Es = 1e-4, ratio = 0.3, De = 1e-2, L/R = 0.05, S = 1")
    echo("  model: lubrication theory, sls (standard linear solid) cover "
         "(install the fem extra for the 2D model)")
    stiff, soft = results["spring, De -> inf"].q_star, results["spring, De -> 0"].q_star
    echo(f"  q* = {main.q_star:.6g}   (elastic limits: De -> inf {stiff:.6g}, "
         f"De -> 0 {soft:.6g})")
    echo(f"  load W/(mu V) = {main.load:.6g}, p_max = {main.p_max:.6g} at x/R = "
         f"{main.x_p_max:.4g}, minimum film h/R = {main.h_min:.4g}")
    write_inputs(out, {"command": "demo", "model": "lubrication", "cover": "sls",
                       "groups": BASE_CASE.as_dict()})
    atomic_write_text(out / "result.json",
                      to_json({k: r.summary() for k, r in results.items()}) + "\n")
    atomic_write_text(out / "profile.csv", csv_text({"x": main.x, "p": main.p, "h": main.h,
                                                     "d": main.d}))
    _plot(out, [_Labelled(k, r) for k, r in results.items()], echo)
    echo(f"  results: {out / 'result.json'}")
    return dict(results)


def _plot(out: Path, profiles: list[Any], echo: Callable[[str], None]) -> None:
    """The base case's pressure and film plot, or a note when matplotlib is missing."""
    from ._errors import RollnipError
    from ._plotting import plot_pressure_and_gap

    try:
        path = plot_pressure_and_gap(profiles, out / "pressure_gap.png",
                                     title="base case H0/R = -2e-3, Es = 1e-4, ratio 0.3, "
                                           "De = 1e-2")
    except RollnipError:
        echo("  (no plot: install matplotlib, pip install 'rollnip[plot]')")
        return
    echo(f"  plot: {path}")
