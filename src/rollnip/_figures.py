"""The reference paper's figures, recomputed by either model: each a PNG with its data (CSV).

* ``fig5``: q* against H0/R, elastic cover (De -> inf, ratio 0), several Es, with the
  rigid-roll line.
* ``fig6``: the deformed liquid and cover domains near the nip at several gaps (the 2D
  model only: it needs the model's fields, :attr:`rollnip.Result.native`).
* ``fig7``: q* against the ratio beta1/(beta0+beta1) at the base case (H0/R = -2e-3,
  Es = 1e-4, De = 1e-2).
* ``fig8``: q* against De at the base case, ratio 0.1 and 0.3, with the elastic values
  (De -> inf) dashed.
* ``fig9``: pressure on roll A at several De, base case, ratio 0.3.
* ``models``: the cross-model view, q* against H0/R at the base case for every cover of
  the lubrication models, and of the 2D model when it draws the figures, so a user sees
  where the cheap models hold.
* ``films``: the films a forward roll coater leaves on each roll (equal at S = 1) and the
  meniscus position against H0/R, the lubrication model's film-split outlet (Reynolds'
  separation condition, Ca -> inf) for rigid rolls and spring covers of several Es,
  whichever model draws the other figures.
* ``meniscus`` (the 2D model): rigid rolls with the free film-splitting meniscus, the
  film against the capillary number and against H0/R beside the lubrication film split,
  the films on an elastic cover from a gap to an interference, and the meniscus shapes
  at several Ca.

S = 1 and L/R = 0.05 throughout, as in the paper. Every figure is computed from a
:class:`rollnip.Case` template (:func:`figure_case`: the model, its numerics and the
base case) through :func:`rollnip.solve` and :func:`rollnip.trace` only, so the same
code draws them for either model. The base cases are solved once and shared: Figs. 7-9
trace ratio and De from them (``start=``), and Fig. 6 reuses the Fig. 5 curve at its Es.
The values each figure runs through are a :class:`FigureValues` per model
(:data:`VALUES`; the 2D model's are the paper's). The lubrication models' Es of the
spring and sls covers is mu V/(K R^2), a spring constant per unit area, not the 2D Es.
"""

from __future__ import annotations

import contextvars
import math
import os
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Future
from dataclasses import asdict, dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from ._case import Case
from ._errors import InputError, RollnipError
from ._io import atomic_write_text, csv_text, write_inputs
from ._models import solve, trace
from ._result import Result, Trace
from .numerics import threads

#: threads of a figures run: with 2, one works ahead on curves that share no solver
#: state with the figures drawn meanwhile (the kernels and factorisations release the
#: GIL: three Fig. 5 traces on 2 cores took 13.6 s side by side against 20.2 s one after
#: another, with the same q*)
JOBS = max(1, min(2, os.cpu_count() or 1))

#: every figure, in the order they are computed (a later one reuses what an earlier traced)
FIGURES = ("fig5", "fig6", "fig7", "fig8", "fig9", "models", "films", "meniscus")
#: figures that need the 2D model's fields
FEM_ONLY = ("fig6", "meniscus")
#: the cover each model calls elastic (the lubrication spring is the sls cover at De -> inf)
ELASTIC_COVER = {"lubrication": "spring", "fem": "elastic"}


def _gaps(start: float, stop: float, n: int) -> tuple[float, ...]:
    return tuple(float(v) for v in np.round(np.linspace(start, stop, n), 15))


def _decades(lo: int, hi: int, n: int) -> tuple[float, ...]:
    return tuple(float(f"{v:.12g}") for v in np.logspace(lo, hi, n))


@dataclass(frozen=True)
class FigureValues:
    """The values each figure runs through."""

    fig5_es: tuple[float, ...]
    fig5_h0: tuple[float, ...]
    fig7_ratio: tuple[float, ...]
    fig8_de: tuple[float, ...]
    fig9_de: tuple[float, ...]
    models_h0: tuple[float, ...]
    fig6_h0: tuple[float, ...] = (4e-3, 1e-3, -1e-3, -3e-3)
    fig6_es: float = 1e-4
    fig8_ratio: tuple[float, ...] = (0.1, 0.3)
    fig9_ratio: float = 0.3
    #: the rigid-roll line is drawn at the positive gaps above this
    rigid_min_h0: float = 2.5e-4
    #: the film-split figure (lubrication model, spring covers of these Es)
    films_es: tuple[float, ...] = (1e-7, 1e-6, 1e-5)
    films_h0: tuple[float, ...] = _gaps(4e-3, -4e-3, 17)
    #: the 2D meniscus figure: Ca at H0/R = meniscus_h0, gaps at Ca = 1, shapes at these Ca
    meniscus_ca: tuple[float, ...] = (0.03, 0.1, 1.0, 10.0, 100.0)
    meniscus_h0: float = 1e-3
    meniscus_gaps: tuple[float, ...] = (5e-4, 1e-3, 2e-3, 4e-3)
    meniscus_shapes: tuple[float, ...] = (0.1, 1.0, 10.0)
    #: and the films on an elastic cover from a gap to an interference (a trace closing
    #: the gap: docs/ehl.md)
    meniscus_cover_es: float = 1e-4
    meniscus_cover_gaps: tuple[float, ...] = (4e-3, 2e-3, 1e-3, 0.0, -1e-3, -2e-3)


VALUES = {
    # Fig. 5: softer to stiffer spring covers whose curves meet the rigid line in range
    "lubrication": FigureValues(fig5_es=(1e-6, 1e-5, 1e-4), fig5_h0=_gaps(1e-2, -5e-3, 31),
                                fig7_ratio=_gaps(0.0, 0.6, 13), fig8_de=_decades(-4, 1, 16),
                                fig9_de=(1e-3, 1e-2, 1e-1, 1.0),
                                models_h0=_gaps(1e-2, -5e-3, 31)),
    "fem": FigureValues(fig5_es=(1e-5, 1e-4, 1e-3), fig5_h0=_gaps(5e-3, -5e-3, 31),
                        fig7_ratio=(0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5),
                        fig8_de=(1e-3, 3e-3, 1e-2, 3e-2, 1e-1, 3e-1, 1.0, 3.0, 10.0, 100.0),
                        fig9_de=(1e-2, 1e-1, 1.0, 100.0), models_h0=_gaps(1e-2, -5e-3, 31)),
}


def figure_case(model: str = "lubrication", mesh: str = "coarse") -> Case:
    """The template of the figures: the paper's base case for ``model`` (the 2D model on
    ``mesh``): H0/R = -2e-3, Es = 1e-4, ratio 0.3, De = 1e-2, L/R = 0.05, S = 1."""
    return Case(model=model, h0=-2e-3, es=1e-4, ratio=0.3, de=1e-2, thickness=0.05,
                speed_ratio=1.0, numerics={"mesh": mesh} if model == "fem" else {})


def select_figures(model: str, only: str | None) -> tuple[str, ...]:
    """The figures ``--only`` names (comma-separated), in computing order; all the
    model can draw when ``only`` is None. InputError naming ``only`` otherwise."""
    if only is None:
        return _available(model)
    return _check_names(model, [w.strip() for w in only.split(",")], "only")


def _available(model: str) -> tuple[str, ...]:
    return tuple(f for f in FIGURES if model == "fem" or f not in FEM_ONLY)


def _check_names(model: str, names: Sequence[str], parameter: str) -> tuple[str, ...]:
    available = ", ".join(_available(model))
    if not any(names):
        raise InputError(parameter, f"names no figure; give a comma-separated subset of "
                                    f"{available}")
    if not all(names):
        raise InputError(parameter, f"has an empty figure name in {','.join(names)!r}; give "
                                    f"a comma-separated subset of {available}")
    for name in names:
        if name not in FIGURES:
            raise InputError(parameter, f"unknown figure {name!r}; choose from {available}")
        if name in FEM_ONLY and model != "fem":
            what = {"fig6": "the deformed domains", "meniscus": "the free meniscus"}[name]
            raise InputError(parameter, f"{name} ({what}) needs the 2D model's "
                                        "fields: --model fem")
    return tuple(f for f in FIGURES if f in names)


def reached_label(label: str, tr: Trace) -> str:
    """A legend entry for a curve ``tr`` that may have stopped early: ``label``, with
    ``" (to H0/R = X)"`` where X is the last requested value actually reached (after a
    fold the last converged continuation value lies on the way back, not at the deepest
    gap), or ``": no solution in range"``."""
    if not tr.results:
        return f"{label}: no solution in range"
    if len(tr.results) >= len(tr.values):
        return label
    reached = (tr.reached if tr.reached is not None
               else float(getattr(tr.results[-1].case, tr.parameter)))
    symbol = {"h0": "H0/R", "ratio": "ratio", "de": "De", "es": "Es"}.get(tr.parameter,
                                                                          tr.parameter)
    return f"{label} (to {symbol} = {reached:.3g})"


def _padded(values: Sequence[float] | np.ndarray, n: int) -> list[float]:
    out = [float(v) for v in values]
    return out + [math.nan] * (n - len(out))


def _index(values: Sequence[float], v: float) -> int | None:
    hits = [i for i, w in enumerate(values) if math.isclose(w, v, rel_tol=1e-9, abs_tol=1e-15)]
    return hits[0] if hits else None


def _model_text(case: Case) -> str:
    """Which model (and discretisation) drew a figure, for its title."""
    if case.model == "fem":
        return f"2D model, {case.numerics.get('mesh', 'default')} mesh"
    from .lubrication import LubricationOptions

    return f"lubrication model, {LubricationOptions(**dict(case.numerics)).n_cells} cells"


def _curve_name(case: Case) -> str:
    """A legend name for a curve of the cross-model view."""
    if case.model == "fem":
        what = "rigid rolls" if case.cover == "rigid" else f"{case.cover} cover"
        return f"2D, {what} ({case.numerics.get('mesh', 'default')} mesh)"
    note = {"spring": " (its Es = mu V/(K R^2))", "sls": " (its Es = mu V/(K R^2))",
            "layer": " (the 2D cover's Es, linear)",
            "thin-layer": " (Es_G = Es/(1 - ratio/2))"}.get(str(case.cover), "")
    what = "rigid rolls" if case.cover == "rigid" else f"{case.cover} cover"
    return f"lubrication, {what}{note}"


class _Figures:
    """One figures run: the template, the values, what has been solved (shared)."""

    def __init__(self, template: Case, out: Path, echo: Callable[[str], None]) -> None:
        #: curves computed ahead in a second thread, by key (:meth:`work_ahead`)
        self.ahead: dict[tuple[Any, ...], Future[Any]] = {}
        self.t = template
        self.v = VALUES[template.model]
        self.out = out
        self.echo = echo
        self.t0 = time.perf_counter()
        self.fig5_traces: dict[float, Trace] = {}
        self.bases: dict[float, Result] = {}
        self.de_curves: dict[float, dict[float, Result]] = {}
        self.paths: dict[str, Path] = {}

    # ------------------------------------------------------------ the cases
    def elastic(self, es: float, ratio: float = 0.0) -> Case:
        return self.t.replace(cover=ELASTIC_COVER[self.t.model], es=es, ratio=ratio,
                              de=math.inf)

    def rigid(self, h0: float, case: Case | None = None) -> Case:
        return (case or self.t).replace(cover="rigid", h0=h0)

    def base_case(self, ratio: float) -> Case:
        return self.t.replace(ratio=ratio)

    def lubrication(self) -> Case:
        """The template's nip for the lubrication models (their own domain, numerics)."""
        if self.t.model == "lubrication":
            return self.t
        t = self.t
        return Case(model="lubrication", h0=t.h0, es=t.es, ratio=t.ratio, de=t.de,
                    thickness=t.thickness, speed_ratio=t.speed_ratio)

    def model_cases(self) -> list[tuple[Case, str, str]]:
        """(case, legend name, CSV column) of every deformable cover of the cross-model
        view (the rigid lines come apart).

        Beside the spring and sls covers at their own Es, the same covers with the
        stiffness of the exact layer at the nip's wavenumber, K = 1/C(k*): a spring of
        compliance C(k*)/G, G = (beta0 + beta1)(1 - ratio/2) the instantaneous modulus, so
        Es_K = Es C(k*)/(1 - ratio/2) with C for unit modulus; for sls, K1/(K0 + K1) =
        (ratio/2)/(1 - ratio/2), so that its relaxed stiffness is the rubber's too.
        k* = pi/(2 a) with a = 2 sqrt(2 |H0|), the base case's half-width of the loaded
        nip (a measured spring fit of the 2D elastic curve is within 10%: docs/ehl.md)."""
        from .lubrication._layer import layer_compliance

        lub = self.lubrication()
        covers = [lub.replace(cover="layer", extent=self.t.extent),
                  lub.replace(cover="spring"), lub.replace(cover="sls"),
                  lub.replace(cover="thin-layer", es=lub.es / (1.0 - lub.ratio / 2.0))]
        if self.t.model == "fem":
            covers.insert(0, self.t)
        out = [(c, _curve_name(c), f"q_star_{c.model}_{c.cover}") for c in covers]
        k_star = math.pi / (4.0 * math.sqrt(2.0 * abs(lub.h0)))
        soft = 1.0 - lub.ratio / 2.0
        es_k = lub.es * float(layer_compliance(k_star, lub.thickness)) / soft
        matched = f"K = 1/C(k*) of the layer, k* = {k_star:.3g}"
        out.append((lub.replace(cover="spring", es=es_k),
                    f"lubrication, spring cover, {matched}", "q_star_lubrication_spring_k"))
        out.append((lub.replace(cover="sls", es=es_k, ratio=(lub.ratio / 2.0) / soft),
                    f"lubrication, sls cover, {matched}", "q_star_lubrication_sls_k"))
        return out

    def film_split(self, es: float) -> Case:
        """The lubrication model's spring cover (rigid rolls at Es = 0) with the
        film-split outlet, at the template's S, at the first gap of the figure."""
        lub = self.lubrication()
        return lub.replace(cover="spring" if es > 0 else "rigid", es=es,
                           h0=self.v.films_h0[0],
                           numerics={**lub.numerics, "outlet": "film-split"})

    def meniscus_case(self) -> Case:
        """Rigid rolls with the 2D film-splitting meniscus at the figure's gap, Ca = 1."""
        return self.t.replace(cover="rigid", h0=self.v.meniscus_h0, ca=1.0,
                              numerics={**self.t.numerics, "outlet": "film-split"})

    def meniscus_cover_case(self) -> Case:
        """The same meniscus on the template's cover made elastic, at its first gap."""
        return self.meniscus_case().replace(cover="elastic", es=self.v.meniscus_cover_es,
                                            h0=self.v.meniscus_cover_gaps[0])

    def rigid_models(self) -> list[Case]:
        return [self.lubrication()] + ([self.t] if self.t.model == "fem" else [])

    def inputs(self, which: Sequence[str]) -> dict[str, Any]:
        """The resolved inputs of the run (``inputs.json``): every figure's cases."""
        v = self.v

        def curve(case: Case, parameter: str | None, values: Sequence[float] = (),
                  label: str | None = None) -> dict[str, Any]:
            """A trace of ``case`` through ``values`` of ``parameter`` (None: one solve)."""
            out = {"label": label or _curve_name(case), "case": case.to_dict()}
            return out if parameter is None else {**out, "parameter": parameter,
                                                  "values": list(values)}

        def rigid_line(case: Case, values: Sequence[float]) -> dict[str, Any]:
            gaps = [h for h in values if h > v.rigid_min_h0]  # one solve at each gap
            rigid = self.rigid(gaps[0], case)
            return curve(rigid, "h0", gaps, _curve_name(rigid))

        cases: dict[str, Any] = {}
        if "fig5" in which:
            cases["fig5"] = ([curve(self.elastic(es, 0.0).replace(h0=v.fig5_h0[0]), "h0",
                                    v.fig5_h0, f"Es = {es:g}") for es in v.fig5_es]
                             + [rigid_line(self.t, v.fig5_h0)])
        if "fig6" in which:
            cases["fig6"] = [curve(self.elastic(v.fig6_es, 0.0).replace(h0=v.fig6_h0[0]),
                                   "h0", v.fig6_h0, f"Es = {v.fig6_es:g}")]
        if "fig7" in which:
            cases["fig7"] = [curve(self.base_case(self.t.ratio), "ratio", v.fig7_ratio)]
        if "fig8" in which:
            cases["fig8"] = ([curve(self.base_case(r), "de", v.fig8_de) for r in v.fig8_ratio]
                             + [curve(self.elastic(self.t.es, r), None,
                                      label=f"elastic, ratio {r:g}") for r in v.fig8_ratio])
        if "fig9" in which:
            cases["fig9"] = [curve(self.base_case(v.fig9_ratio), "de", v.fig9_de)]
        if "films" in which:
            cases["films"] = ([curve(self.film_split(es), "h0", v.films_h0,
                                     f"spring cover, Es = {es:g}")
                               for es in v.films_es]
                              + [rigid_line(self.film_split(0.0), v.films_h0)])
        if "meniscus" in which:
            c = self.meniscus_case()
            cases["meniscus"] = [curve(c.replace(ca=v.meniscus_ca[0]), "ca", v.meniscus_ca),
                                 curve(c.replace(h0=v.meniscus_gaps[0]), "h0",
                                       v.meniscus_gaps),
                                 curve(self.meniscus_cover_case(), "h0",
                                       v.meniscus_cover_gaps),
                                 rigid_line(self.film_split(0.0), v.meniscus_gaps)]
        if "models" in which:
            cases["models"] = ([curve(c.replace(h0=v.models_h0[0]), "h0", v.models_h0, name)
                                for c, name, _ in self.model_cases()]
                               + [rigid_line(c, v.models_h0) for c in self.rigid_models()])
        out: dict[str, Any] = {"command": "figures", "model": self.t.model}
        if self.t.model == "fem":
            out["mesh"] = self.t.numerics.get("mesh", "default")
        out.update({"numerics": dict(self.t.numerics), "figures": list(which),
                    "base": self.t.params.as_dict(), "base_case": self.t.to_dict(),
                    "fig5_es": list(v.fig5_es), "fig5_gaps": len(v.fig5_h0),
                    "values": asdict(v), "cases": cases})
        return out

    # ------------------------------------------------------------ the runs
    def note(self, msg: str) -> None:
        self.echo(f"[{time.perf_counter() - self.t0:6.1f} s] {msg}")

    def branch(self, case: Case, parameter: str, values: Sequence[float], what: str,
               start: Result | None = None) -> Trace:
        """The branch up to where it stops (a figure shows what exists, and says so)."""
        found: list[Result] = []
        try:
            tr = trace(case, parameter, list(values), start=start, on_result=found.append,
                       raise_on_failure=False)
        except RollnipError as exc:  # a model refusing a point (cover at its core, ...)
            tr = Trace(case, parameter, tuple(values), tuple(found), False, str(exc),
                       getattr(found[-1].case, parameter) if found else None)
        if len(tr.results) < len(tr.values):
            where = "no point" if not tr.results else f"reached {tr.reached:g}"
            self.note(f"{what} stopped ({where}): {tr.message}")
        return tr

    def base(self, ratio: float) -> Result:
        """The base case at this ratio, solved once and shared by Figs. 7-9."""
        if ratio not in self.bases:
            case = self.base_case(ratio)
            self.note(f"base case at ratio {ratio:g}: H0/R = {case.h0:g}, Es = {case.es:g}, "
                      f"De = {case.de:g}")
            self.bases[ratio] = solve(case)
        return self.bases[ratio]

    def both_ways(self, ratio: float, parameter: str, values: Sequence[float], what: str
                  ) -> list[Result | None]:
        """The base case at ``ratio`` traced down and up through ``values`` (ascending):
        the result at each value, None where the trace stopped short."""
        base = self.base(ratio)
        case = self.base_case(ratio)
        v0 = float(getattr(case, parameter))
        out: list[Result | None] = [base if math.isclose(v, v0) else None for v in values]
        below = [i for i, v in enumerate(values) if v < v0 and out[i] is None][::-1]
        above = [i for i, v in enumerate(values) if v > v0 and out[i] is None]
        for side in (below, above):
            if side:
                tr = self.branch(case, parameter, [values[i] for i in side], what, start=base)
                for i, r in zip(side, tr.results, strict=False):
                    out[i] = r
        return out

    def work_ahead(self, which: Sequence[str], pool: _Ahead) -> None:
        """Hand ``pool`` the curves that share no solver with any other, in the order the
        figures need them: Fig. 5's curves and the 2D rigid line, Fig. 8's De curve at a
        ratio no other figure traces from (its own base case), the cross-model view's 2D
        curves, the 2D meniscus' three traces. The figures wait for them where they need
        them, or trace them there if the pool has not started them (:class:`_Ahead`).
        The base case at the template's ratio stays on the main thread: Figs. 7-9 trace
        from its problem one after the other."""
        v = self.v

        def submit(key: tuple[Any, ...], fn: Callable[..., Any], *args: Any) -> None:
            # in a copy of this context: the curves report progress where the figures do
            self.ahead[key] = pool.submit(partial(contextvars.copy_context().run, fn, *args))

        fem = self.t.model == "fem"
        if "fig5" in which:
            for es in v.fig5_es:
                submit(("fig5", es), self.fig5_trace, es)
            if fem:
                submit(("rigid", "fig5: rigid rolls"), self.rigid_line, self.t, v.fig5_h0,
                       "fig5: rigid rolls")
        shared = {self.t.ratio} | ({v.fig9_ratio} if "fig9" in which else set())
        if "fig8" in which:
            for ratio in v.fig8_ratio:
                if ratio not in shared:
                    submit(("de", ratio), self._de_curve, ratio, "fig8")
        if "models" in which and fem:
            case, name, _ = self.model_cases()[0]
            submit(("models", name), self.model_trace, case, name)
            what = f"models: {_curve_name(self.rigid(v.models_h0[0], self.t))}"
            submit(("rigid", what), self.rigid_line, self.t, v.models_h0, what)
        if "meniscus" in which:
            submit(("meniscus", "cover"), self._meniscus_cover_trace)
            submit(("meniscus", "ca"), self._meniscus_ca_trace)
            submit(("meniscus", "h0"), self._meniscus_h0_trace)

    def awaited(self, key: tuple[Any, ...], compute: Callable[[], Any]) -> Any:
        """The curve computed ahead under ``key``, else ``compute()`` here: also where
        the second thread has not started it yet (its Future is cancelled)."""
        future = self.ahead.pop(key, None)
        return compute() if future is None or future.cancel() else future.result()

    def fig5_trace(self, es: float) -> Trace:
        gaps = self.v.fig5_h0
        self.note(f"fig5: Es = {es:g}, {len(gaps)} gaps from {gaps[0]:g} to {gaps[-1]:g}")
        return self.branch(self.elastic(es).replace(h0=gaps[0]), "h0", gaps,
                           f"fig5: Es = {es:g}")

    def model_trace(self, case: Case, name: str) -> Trace:
        h0 = self.v.models_h0
        self.note(f"models: {name}, {len(h0)} gaps from {h0[0]:g} to {h0[-1]:g}")
        return self.branch(case.replace(h0=h0[0]), "h0", h0, f"models: {name}")

    def de_curve(self, ratio: float, fig: str) -> dict[float, Result]:
        """q* against De at the base case (Figs. 8 and 9 share it)."""
        return self.awaited(("de", ratio), partial(self._de_curve, ratio, fig))

    def _de_curve(self, ratio: float, fig: str) -> dict[float, Result]:
        if ratio not in self.de_curves:
            des = sorted(set(self.v.fig8_de) | set(self.v.fig9_de))
            self.base(ratio)
            self.note(f"{fig}: De from {des[0]:g} to {des[-1]:g} at ratio {ratio:g}")
            res = self.both_ways(ratio, "de", des, f"{fig}: De at ratio {ratio:g}")
            self.de_curves[ratio] = {d: r for d, r in zip(des, res, strict=True)
                                     if r is not None}
        return self.de_curves[ratio]

    def rigid_line(self, case: Case, values: Sequence[float], what: str
                   ) -> tuple[list[float], list[float]]:
        """q* of rigid rolls at the positive gaps of ``values`` (solved one by one:
        Newton from rest at each gap, no continuation needed)."""
        gaps = [h for h in values if h > self.v.rigid_min_h0]
        self.note(f"{what}, {len(gaps)} gaps")
        q = []
        for h in gaps:
            try:
                q.append(solve(self.rigid(h, case)).q_star)
            except RollnipError:
                q.append(math.nan)
        return gaps, q

    def save(self, name: str, fig: Any, columns: Mapping[str, Sequence[Any]]) -> Path:
        from ._plotting import _save

        atomic_write_text(self.out / f"{name}.csv", csv_text(columns))
        self.paths[name] = _save(fig, self.out / f"{name}.png")
        self.note(f"{name}: {self.paths[name]}")
        return self.paths[name]

    # ------------------------------------------------------------ the figures
    def fig5(self) -> Path:
        from ._plotting import _figure

        gaps = self.v.fig5_h0
        fig = _figure(6.5, 4.8)
        ax = fig.subplots()
        columns: dict[str, list[float]] = {"h0": list(gaps)}
        for es in self.v.fig5_es:
            tr = self.awaited(("fig5", es), partial(self.fig5_trace, es))
            self.fig5_traces[es] = tr
            columns[f"q_star_es_{es:g}"] = _padded(tr.q_star, len(gaps))
            ax.plot(tr.column("h0"), tr.q_star, "o-", ms=3,
                    label=reached_label(f"Es = {es:g}", tr))
        h, q = self.awaited(("rigid", "fig5: rigid rolls"),
                            partial(self.rigid_line, self.t, gaps, "fig5: rigid rolls"))
        columns["q_star_rigid"] = _padded(q, len(gaps))  # the positive gaps come first
        ax.plot(h, q, "k-", label="rigid rolls")
        ax.set_xlabel("$H_0/R$")
        ax.set_ylabel("$q^* = Q/(2VR)$")
        cover = ELASTIC_COVER[self.t.model]
        its = " (its Es = mu V/(K R^2))" if self.t.model == "lubrication" else ", ratio 0"
        ax.set_title(f"Fig. 5: elastic cover (De -> inf), L/R = {self.t.thickness:g}, "
                     f"S = {self.t.speed_ratio:g}\n{_model_text(self.t)}, {cover} cover{its}",
                     fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        return self.save("fig5", fig, columns)

    def fig6(self) -> Path:
        from ._plotting import _figure

        gaps = self.v.fig6_h0
        es = self.v.fig6_es
        found: list[Result | None] = [None] * len(gaps)
        shared = self.fig5_traces.get(es)
        if shared is not None:  # the Fig. 5 curve at this Es passed these gaps
            for k, g in enumerate(gaps):
                i = _index(shared.values, g)
                if i is not None and i < len(shared.results):
                    found[k] = shared.results[i]
        listed = ", ".join(f"{g:g}" for g in gaps)
        if any(r is None for r in found):
            self.note(f"fig6: deformed domains at H0/R = {listed}")
            tr = self.branch(self.elastic(es).replace(h0=gaps[0]), "h0", gaps, "fig6")
            found = _padded_results(tr.results, len(gaps))
        else:
            self.note(f"fig6: deformed domains at H0/R = {listed} (from the Fig. 5 curve)")
        fig = _figure(7.0, 2.0 * len(gaps) + 0.6)
        axes = fig.subplots(len(gaps), 1, sharex=True)
        columns: dict[str, np.ndarray] = {}
        for ax, gap, res in zip(axes, gaps, found, strict=True):
            if res is None:
                ax.set_title(f"H0/R = {gap:g}: no solution", fontsize=9)
                continue
            r = res.native
            P = r.problem
            cm = P.cover.mesh
            xc = P.split(r.state)[1]
            pts = cm.nodes + P.cover.displacement(xc) + np.array([0.0, -1.0 - 2.0 * r.h0])
            nr = 2 * cm.n_r + 1
            grid = pts.reshape(-1, nr, 2)
            for j in range(0, nr, 2):  # cover element rows
                ax.plot(grid[:, j, 0], grid[:, j, 1], color="tab:brown", lw=0.6)
            for i in range(0, grid.shape[0], 2):
                ax.plot(grid[i, :, 0], grid[i, :, 1], color="tab:brown", lw=0.4)
            top = P.liquid.top_for(r.surface)
            ax.fill_between(r.surface[:, 0], r.surface[:, 1], top[:, 1], color="tab:blue",
                            alpha=0.4, lw=0)
            ax.plot(top[:, 0], top[:, 1], "k-", lw=0.8)
            ax.set_xlim(-0.25, 0.25)
            ax.set_ylim(-0.06, 0.03)
            ax.set_ylabel("$y/R$")
            ax.set_title(f"H0/R = {gap:g}: thinnest film h_min/R = {r.h_min:.2e}", fontsize=9)
            columns[f"x_{gap:g}"] = r.surface[:, 0]
            columns[f"y_cover_{gap:g}"] = r.surface[:, 1]
            columns[f"y_roll_a_{gap:g}"] = top[:, 1]
        axes[-1].set_xlabel("$x/R$")
        fig.suptitle(f"Fig. 6: liquid (blue) and elastic cover (brown) near the nip, "
                     f"Es = {es:g}, ratio 0\n{_model_text(self.t)}", fontsize=10)
        return self.save("fig6", fig, _columns(columns))

    def fig7(self) -> Path:
        from ._plotting import _figure

        ratios = self.v.fig7_ratio
        self.base(self.t.ratio)
        self.note(f"fig7: ratio from {self.t.ratio:g} to {ratios[0]:g} and to {ratios[-1]:g}")
        res = self.both_ways(self.t.ratio, "ratio", ratios, "fig7: ratio")
        keep = [(v, r.q_star) for v, r in zip(ratios, res, strict=True) if r is not None]
        x = [v for v, _ in keep]
        q = [qq for _, qq in keep]
        fig = _figure(6.0, 4.5)
        ax = fig.subplots()
        ax.plot(x, q, "o-", ms=4)
        ax.set_xlabel(r"$\beta_1/(\beta_0+\beta_1)$")
        ax.set_ylabel("$q^* = Q/(2VR)$")
        ax.set_title(f"Fig. 7: H0/R = {self.t.h0:g}, Es = {self.t.es:g}, De = {self.t.de:g}"
                     f"\n{_model_text(self.t)}, {self.t.cover} cover", fontsize=9)
        ax.grid(alpha=0.3)
        return self.save("fig7", fig, {"ratio": x, "q_star": q})

    def fig8(self) -> Path:
        from ._plotting import _figure

        des = self.v.fig8_de
        fig = _figure(6.0, 4.5)
        ax = fig.subplots()
        columns: dict[str, list[float]] = {"de": list(des)}
        for ratio in self.v.fig8_ratio:
            curve = self.de_curve(ratio, "fig8")
            q = [curve[d].q_star if d in curve else math.nan for d in des]
            line = ax.semilogx(des, q, "o-", ms=4, label=f"ratio {ratio:g}")[0]
            try:
                el = solve(self.elastic(self.t.es, ratio)).q_star
            except RollnipError as exc:
                self.note(f"fig8: no elastic value at ratio {ratio:g}: {exc}")
                el = math.nan
            if math.isfinite(el):
                ax.axhline(el, color=line.get_color(), ls="--", lw=0.8,
                           label=f"ratio {ratio:g}, elastic (De -> inf)")
            columns[f"q_star_ratio_{ratio:g}"] = q
            columns[f"q_star_elastic_ratio_{ratio:g}"] = _padded([el], len(des))
        ax.set_xlabel(r"$De = \lambda V/R$")
        ax.set_ylabel("$q^* = Q/(2VR)$")
        ax.set_title(f"Fig. 8: H0/R = {self.t.h0:g}, Es = {self.t.es:g} (dashed: elastic, "
                     f"De -> inf)\n{_model_text(self.t)}, {self.t.cover} cover", fontsize=9)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        return self.save("fig8", fig, columns)

    def fig9(self) -> Path:
        from ._plotting import _figure

        ratio = self.v.fig9_ratio
        curve = self.de_curve(ratio, "fig9")
        fig = _figure(6.5, 4.5)
        ax = fig.subplots()
        columns: dict[str, np.ndarray] = {}
        reach = []  # the half-width of the loaded nip: where |p| exceeds 5% of its peak
        for de in self.v.fig9_de:
            r = curve.get(de)
            if r is None:
                continue
            x, p = np.asarray(r.x), np.asarray(r.p)
            ax.plot(x, p, label=f"De = {de:g}")
            columns[f"x_de_{de:g}"] = x
            columns[f"p_de_{de:g}"] = p
            reach.append((float(np.abs(x[np.abs(p) > 0.05 * np.abs(p).max()]).max()),
                          float(np.abs(x).max())))
        if reach:  # symmetric about the nip line, inside the domain
            half = min(1.15 * max(a for a, _ in reach), min(b for _, b in reach))
            ax.set_xlim(-half, half)
        ax.axhline(0.0, color="0.6", lw=0.5)
        ax.set_xlabel("$x/R$")
        ax.set_ylabel(r"pressure on roll A, $p R/(\mu V)$")
        ax.set_title(f"Fig. 9: H0/R = {self.t.h0:g}, Es = {self.t.es:g}, ratio {ratio:g}\n"
                     f"{_model_text(self.t)}, {self.t.cover} cover", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        return self.save("fig9", fig, _columns(columns))

    def models(self) -> Path:
        from ._plotting import _figure

        h0 = self.v.models_h0
        fig = _figure(8.0, 5.5)
        ax = fig.subplots()
        columns: dict[str, list[float]] = {"h0": list(h0)}
        cases = self.model_cases()
        # the curves not handed to the second thread first: it may still be on its own
        here = {name: self.model_trace(case, name) for case, name, _ in cases
                if ("models", name) not in self.ahead}
        for case, name, column in cases:
            tr = here[name] if name in here else self.awaited(
                ("models", name), partial(self.model_trace, case, name))
            columns[column] = _padded(tr.q_star, len(h0))
            ax.plot(tr.column("h0"), tr.q_star, "o-", ms=3, label=reached_label(name, tr))
        for case, style in zip(self.rigid_models(), ("k-", "k--"), strict=False):
            name = _curve_name(self.rigid(h0[0], case))
            what = f"models: {name}"
            h, q = self.awaited(("rigid", what), partial(self.rigid_line, case, h0, what))
            columns[f"q_star_{case.model}_rigid"] = _padded(q, len(h0))
            ax.plot(h, q, style, lw=1.2, label=name)
        ax.set_xlabel("$H_0/R$")
        ax.set_ylabel("$q^* = Q/(2VR)$")
        t = self.t
        ax.set_title(f"The same nip by each model: Es = {t.es:g}, ratio {t.ratio:g}, "
                     f"De = {t.de:g}, L/R = {t.thickness:g}, S = {t.speed_ratio:g}\n"
                     f"figures run: {_model_text(t)}", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
        return self.save("models", fig, columns)

    def films(self) -> Path:
        """Films on both rolls and the meniscus against H0/R (film-split outlet)."""
        from ._plotting import _figure

        h0 = self.v.films_h0
        fig = _figure(10.0, 4.4)
        ax_f, ax_m = fig.subplots(1, 2)
        columns: dict[str, list[float]] = {"h0": list(h0)}
        s = self.t.speed_ratio
        curves: list[tuple[str, Trace | None, list[float], list[Result]]] = []
        for es in self.v.films_es:
            name = f"spring cover, Es = {es:g}"
            self.note(f"films: {name}, {len(h0)} gaps from {h0[0]:g} to {h0[-1]:g}")
            branch = self.branch(self.film_split(es), "h0", h0, f"films: {name}")
            curves.append((f"spring, Es = {es:g}", branch, list(branch.column("h0")),
                           list(branch.results)))
        gaps = [h for h in h0 if h > self.v.rigid_min_h0]
        self.note(f"films: rigid rolls, {len(gaps)} gaps")
        rigid: list[Result] = []
        for h in gaps:
            try:
                rigid.append(solve(self.film_split(0.0).replace(h0=h)))
            except RollnipError:
                break
        curves.append(("rigid rolls", None, gaps[: len(rigid)], rigid))
        for label, tr, hs, results in curves:
            key = label.replace("spring, Es = ", "es_").replace(" ", "_")
            film_a = [float(r.extras["film_a"]) for r in results]
            film_b = [float(r.extras["film_b"]) for r in results]
            x_m = [float(r.extras["x_meniscus"]) for r in results]
            n = len(h0)
            start = 0 if tr is not None else list(h0).index(hs[0]) if hs else n
            for col, vals in (("film_a", film_a), ("film_b", film_b), ("x_meniscus", x_m)):
                columns[f"{col}_{key}"] = [math.nan] * start + _padded(vals, n - start)
            style = "k-" if tr is None else "o-"
            shown = label if tr is None else reached_label(label, tr)
            ax_f.plot(hs, film_a, style, ms=3, label=shown if s == 1.0 else f"{shown}, roll A")
            if s != 1.0:
                ax_f.plot(hs, film_b, style.replace("-", "--"), ms=3, label=f"{label}, roll B")
            ax_m.plot(hs, x_m, style, ms=3, label=shown)
        ax_f.set_xlabel("$H_0/R$")
        ax_f.set_ylabel("film on each roll / R" if s == 1.0 else "film / R")
        ax_m.set_xlabel("$H_0/R$")
        ax_m.set_ylabel("meniscus $x_m/R$")
        for ax in (ax_f, ax_m):
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
        fig.suptitle("Films of a forward roll coater: film-split outlet (Reynolds' separation, "
                     f"Ca -> inf), S = {s:g}; {_model_text(self.lubrication())}, spring "
                     "covers (their Es = mu V/(K R^2))", fontsize=9)
        return self.save("films", fig, columns)


    def _meniscus_ca_trace(self) -> Trace:
        v = self.v
        case = self.meniscus_case()
        self.note(f"meniscus: Ca from {max(v.meniscus_ca):g} down to {min(v.meniscus_ca):g} "
                  f"at H0/R = {v.meniscus_h0:g}")
        # from large Ca down: the meniscus then moves away from the nip at every step,
        # and each point's mesh, built around the previous meniscus, holds the next one
        down = sorted(v.meniscus_ca, reverse=True)
        return self.branch(case.replace(ca=down[0]), "ca", down, "meniscus: Ca")

    def _meniscus_h0_trace(self) -> Trace:
        v = self.v
        case = self.meniscus_case()
        self.note(f"meniscus: {len(v.meniscus_gaps)} gaps at Ca = {case.ca:g}")
        return self.branch(case.replace(h0=v.meniscus_gaps[0]), "h0", v.meniscus_gaps,
                           "meniscus: H0/R")

    def _meniscus_cover_trace(self) -> Trace:
        v = self.v
        self.note(f"meniscus: elastic cover, Es = {v.meniscus_cover_es:g}, "
                  f"{len(v.meniscus_cover_gaps)} gaps")
        return self.branch(self.meniscus_cover_case(), "h0", v.meniscus_cover_gaps,
                           "meniscus: elastic cover")

    def meniscus(self) -> Path:
        """The 2D film split: film against Ca and H0/R (rigid rolls, an elastic cover),
        meniscus shapes."""
        from matplotlib.ticker import NullFormatter

        from ._plotting import _figure

        v = self.v
        on_cover = self.awaited(("meniscus", "cover"), self._meniscus_cover_trace)
        by_ca = self.awaited(("meniscus", "ca"), self._meniscus_ca_trace)
        by_h0 = self.awaited(("meniscus", "h0"), self._meniscus_h0_trace)
        lub = []
        for h in v.meniscus_gaps:
            try:
                lub.append(float(solve(self.film_split(0.0).replace(h0=h)).extras["film_a"]))
            except RollnipError:
                lub.append(math.nan)
        fig = _figure(17.0, 4.2)
        ax_ca, ax_h, ax_c, ax_s = fig.subplots(1, 4)
        h0 = v.meniscus_h0
        found = sorted(zip(by_ca.column("ca"), by_ca.results, strict=True),
                       key=lambda pair: pair[0])
        cas = [float(c) for c, _ in found]
        ca_results = [r for _, r in found]
        film_ca = [float(r.extras["film_a"]) / h0 for r in ca_results]
        ax_ca.semilogx(cas, film_ca, "o-", ms=3, label=reached_label("2D, free meniscus", by_ca))
        ax_ca.axhline(lub[_index(v.meniscus_gaps, h0) or 0] / h0, color="k", ls="--",
                      label="lubrication, Ca -> inf (Reynolds' separation)")
        ax_ca.set_xlabel("capillary number $Ca = \\mu V_B/\\sigma$")
        ax_ca.set_ylabel("film on each roll / $H_0$")
        ax_ca.set_title(f"H0/R = {h0:g}", fontsize=9)
        # the film over the gap: rigid rolls meter a film proportional to it, a soft
        # cover more as the gap closes
        gaps = list(by_h0.column("h0"))
        ax_h.semilogx(gaps, [float(r.extras["film_a"]) / g for r, g in zip(
            by_h0.results, gaps, strict=True)], "o-", ms=3,
            label=reached_label("2D, rigid rolls", by_h0))
        ax_h.semilogx(v.meniscus_gaps, [f / g for f, g in zip(lub, v.meniscus_gaps,
                                                                 strict=True)],
                      "k--", label="lubrication, rigid,\nCa -> inf")
        ax_h.set_xlabel("$H_0/R$")
        ax_h.set_title(f"Ca = {self.meniscus_case().ca:g}", fontsize=9)
        ax_h.set_ylabel("film on roll A / $H_0$")
        ax_h.xaxis.set_minor_formatter(NullFormatter())
        # the films on a cover from a gap to an interference: they level off where rigid
        # rolls' would close with the gap
        cover_gaps = list(on_cover.column("h0"))
        cover_film = [float(r.extras["film_a"]) for r in on_cover.results]
        ax_c.plot(cover_gaps, cover_film, "s-", ms=3, label=reached_label(
            f"2D, elastic cover, Es = {v.meniscus_cover_es:g}, ratio {self.t.ratio:g}",
            on_cover))
        ax_c.plot(gaps, [float(r.extras["film_a"]) for r in by_h0.results], "o-", ms=3,
                  label="2D, rigid rolls")
        ax_c.axhline(0.0, color="k", lw=0.5)
        ax_c.axvline(0.0, color="k", lw=0.5)
        ax_c.set_xlabel("$H_0/R$ (negative: interference)")
        ax_c.set_ylabel("film on roll A / R")
        ax_c.set_title(f"an elastic cover, Ca = {self.meniscus_cover_case().ca:g}", fontsize=9)
        columns: dict[str, Sequence[float]] = {
            "ca": cas, "film_a_over_h0": film_ca,
            "x_meniscus_over_nip": [float(r.extras["x_meniscus"]) / math.sqrt(2 * h0)
                                    for r in ca_results],
            "h0": list(v.meniscus_gaps),
            "film_a_2d": _padded([float(r.extras["film_a"]) for r in by_h0.results],
                                 len(v.meniscus_gaps)),
            "film_a_lubrication": lub,
            "h0_elastic_cover": list(v.meniscus_cover_gaps),
            "film_a_elastic_cover": _padded(cover_film, len(v.meniscus_cover_gaps)),
            "film_b_elastic_cover": _padded([float(r.extras["film_b"]) for r in on_cover.results],
                                            len(v.meniscus_cover_gaps))}
        scale = math.sqrt(2.0 * h0)
        for ca in v.meniscus_shapes:
            k = _index(cas, ca)
            if k is None:
                continue
            surf = ca_results[k].native.surface
            ax_s.plot(surf[:, 0] / scale, surf[:, 1] / h0, "-", label=f"Ca = {ca:g}")
            columns[f"x_surface_ca_{ca:g}"] = list(surf[:, 0])
            columns[f"y_surface_ca_{ca:g}"] = list(surf[:, 1])
        xs = np.linspace(0.0, 4.0, 200) * scale
        wall = (h0 + xs**2 / (1.0 + np.sqrt(1.0 - xs**2))) / h0
        ax_s.plot(xs / scale, wall, "k-", lw=1)
        ax_s.plot(xs / scale, -wall, "k-", lw=1)
        ax_s.set_xlim(0.0, 4.0)
        ax_s.set_ylim(-8.0, 8.0)
        ax_s.set_xlabel("$x/\\sqrt{2 H_0 R}$")
        ax_s.set_ylabel("$y/H_0$")
        ax_s.set_title("the meniscus between the rolls", fontsize=9)
        for ax in (ax_ca, ax_h, ax_c, ax_s):
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7 if ax in (ax_h, ax_c) else 8,
                      loc="center right" if ax is ax_h else "best")
        fig.suptitle(f"The free film-splitting meniscus (rigid rolls; an elastic cover), S = "
                     f"{self.t.speed_ratio:g}; {_model_text(self.t)}", fontsize=9)
        return self.save("meniscus", fig, _columns({k: np.asarray(c, dtype=float)
                                                    for k, c in columns.items()}))


def _padded_results(results: Sequence[Result], n: int) -> list[Result | None]:
    return [*results, *([None] * (n - len(results)))]


def _columns(columns: Mapping[str, np.ndarray]) -> dict[str, list[float]]:
    """Columns of different lengths, padded with NaN to the longest."""
    n = max((len(c) for c in columns.values()), default=0)
    return {k: _padded(c, n) for k, c in columns.items()}


def make_figures(out: Path, template: Case | None = None, which: Sequence[str] | None = None,
                 echo: Callable[[str], None] = print, jobs: int = JOBS) -> dict[str, Path]:
    """Recompute the figures ``which`` (default: all the model can draw) from the
    ``template`` case (default: :func:`figure_case` of the lubrication model) into
    ``out``; returns name -> PNG path. ``echo`` receives a progress line (elapsed
    seconds first) as each curve is traced and each figure written. With ``jobs`` = 2 (the
    default on two or more cores) a second thread works ahead on curves that share no
    solver with the ones drawn meanwhile (:meth:`_Figures.work_ahead`); the results are
    the same."""
    template = template or figure_case("lubrication")
    if template.model not in VALUES:
        raise InputError("model", f"no figures for the {template.model} model")
    order = (_available(template.model) if which is None
             else _check_names(template.model, list(which), "which"))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    run = _Figures(template, out, echo)
    write_inputs(out, run.inputs(order))
    # two threads solving side by side: one core each
    pool = _Ahead() if jobs > 1 else None
    with threads.limited(1 if jobs > 1 else None):
        if pool is not None:
            run.work_ahead(order, pool)
        try:
            for name in order:
                getattr(run, name)()
        finally:  # a figure that failed: the curves not started are not traced after all
            for future in run.ahead.values():
                future.cancel()
            if pool is not None:
                pool.close()
    return run.paths


class _Ahead:
    """One daemon thread running submitted calls, each into a Future, the last submitted
    first (a daemon, so Ctrl-C or an error in the figures never waits for a curve
    computed ahead).

    The figures are drawn in the order their curves were submitted, so this thread works
    from the far end while the main thread draws from the near one, and a call it has
    not started by the time a figure needs it is run there instead (:meth:`_Figures.
    awaited` cancels its Future): the two threads meet in the middle, each busy until
    the work runs out."""

    def __init__(self) -> None:
        self.jobs: list[tuple[Callable[[], Any], Future[Any]]] = []
        self.ready = threading.Condition()
        self.closed = False
        threading.Thread(target=self._run, name="rollnip-figures-ahead", daemon=True).start()

    def close(self) -> None:
        """The thread ends once the calls submitted are done (or cancelled)."""
        with self.ready:
            self.closed = True
            self.ready.notify()

    def submit(self, fn: Callable[[], Any]) -> Future[Any]:
        future: Future[Any] = Future()
        with self.ready:
            self.jobs.append((fn, future))
            self.ready.notify()
        return future

    def _run(self) -> None:
        while True:
            with self.ready:
                while not self.jobs and not self.closed:
                    self.ready.wait()
                if not self.jobs:
                    return
                fn, future = self.jobs.pop()
            if future.set_running_or_notify_cancel():  # False: taken by the main thread
                try:
                    future.set_result(fn())
                except BaseException as exc:  # handed to whoever awaits it
                    future.set_exception(exc)
