"""``rollnip demo``: the reference paper's base case with the best model available.

Base case (the paper's Figs. 7-9): H0/R = -2e-3, Es = 1e-4, ratio = 0.3, De = 1e-2,
L/R = 0.05, S = 1. The best model is the 2D model (Navier-Stokes coupled to the
viscoelastic Christensen cover) when JAX is installed; without the ``fem`` extra,
the viscoelastic lubrication model (``sls`` cover, same groups) with its two
elastic limits, spring(Es) (De -> inf) and spring(Es/(1 - ratio)) (De -> 0).
Everything goes through :func:`rollnip.solve`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from ._case import Case
from ._io import atomic_write_text, to_json
from ._models import solve
from ._result import Result

BASE_CASE = Case(model="lubrication", cover="sls", h0=-2e-3, es=1e-4, ratio=0.3, de=1e-2,
                 thickness=0.05, speed_ratio=1.0)
TITLE = "base case H0/R = -2e-3, Es = 1e-4, ratio 0.3, De = 1e-2"


def base_case_results() -> dict[str, Result]:
    """The base case with the sls cover and its two elastic limits."""
    p = BASE_CASE
    return {
        "sls": solve(p),
        "spring, De -> inf": solve(p.replace(cover="spring")),
        "spring, De -> 0": solve(p.replace(cover="spring", es=p.es / (1.0 - p.ratio))),
    }


def run_demo(out: Path, echo: Callable[[str], None] = print, mesh: str = "default"
             ) -> dict[str, Result]:
    """Solve the base case, print q*, write the plot, the results and the VTU files."""
    try:
        import jax  # noqa: F401
    except ImportError:
        return _run_lubrication_demo(out, echo)
    echo("rollnip demo: the reference paper's base case")
    echo("  H0/R = -2e-3, Es = 1e-4, ratio = 0.3, De = 1e-2, L/R = 0.05, S = 1")
    echo(f"  model: 2D Navier-Stokes + viscoelastic Christensen cover ({mesh} mesh, "
         "continuation from H0/R = 4e-3)")
    nip = solve(BASE_CASE.replace(model="fem", cover="viscoelastic",
                                  numerics={"mesh": mesh}))
    lub = base_case_results()
    echo(f"  q* = {nip.q_star:.6g}")
    echo(f"  load W/(mu V) = {nip.load:.6g}, p_max = {nip.p_max:.6g} at x/R = "
         f"{nip.x_p_max:.4g}, minimum film h/R = {nip.h_min:.4g}, nip width "
         f"{nip.extras['nip_width']:.4g} R, max cover deflection "
         f"{nip.extras['max_deflection']:.3g} R")
    echo(f"  (lubrication sls model, its own Es = mu V/(K R^2): q* = {lub['sls'].q_star:.6g})")
    files = nip.write(out, plot=False, inputs={"command": "demo"})
    atomic_write_text(out / "lubrication.json",
                      to_json({k: r.summary() for k, r in lub.items()}) + "\n")
    _plot(out, [nip], echo)
    echo(f"  results: {files['result']}; ParaView: {files['vtu_liquid']}, "
         f"{files['vtu_cover']}")
    return {"fem": nip, **lub}


def _run_lubrication_demo(out: Path, echo: Callable[[str], None]) -> dict[str, Result]:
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
    files = main.write(out, plot=False, inputs={"command": "demo"})
    atomic_write_text(out / "lubrication.json",
                      to_json({k: r.summary() for k, r in results.items()}) + "\n")
    _plot(out, [_Labelled(k, r) for k, r in results.items()], echo)
    echo(f"  results: {files['result']}")
    return results


class _Labelled:
    """A result with the label a plot legend shows."""

    def __init__(self, label: str, res: Result) -> None:
        self.label, self._res = label, res

    def __getattr__(self, name: str) -> Any:
        return getattr(self._res, name)


def _plot(out: Path, profiles: list[Any], echo: Callable[[str], None]) -> None:
    """The base case's pressure, film and deflection plot, or a note without matplotlib."""
    from ._errors import RollnipError
    from ._plotting import plot_pressure_and_gap

    try:
        path = plot_pressure_and_gap(profiles, out / "pressure_gap.png", title=TITLE)
    except RollnipError:
        echo("  (no plot: install matplotlib, pip install 'rollnip[plot]')")
        return
    echo(f"  plot: {path}")
