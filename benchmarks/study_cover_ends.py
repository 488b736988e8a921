"""Study: what the clamped cover ends cost, and which end condition and extent remove it.

The 2D model's cover sector ends at the liquid's synthetic inlet/outlet x = +-X
(``extent``; the cover's surface nodes are the liquid's bottom nodes). Its entry and exit
faces are either clamped (u = 0) or traction-free (``cover_ends="free"``, only the core
bonded; the default this study chose, with X = 0.45). Three cases, L/R = 0.05, Es = 1e-4, ratio 0.3:

* ``viscoelastic``: the base case, De = 1e-2, H0/R = -2e-3;
* ``elastic`` (Fig. 5): no relaxation, H0/R = -2e-3, -5e-3 (the deepest of Fig. 5, one
  trace) and +2e-3;
* ``rigid``: Es = 0 (``cover="rigid"``) at H0/R = 2e-3 and 1.35e-3 (q* ~ 1.8e-3, about the
  interference cases' flux): the liquid's own extent effect (its synthetic inlet/outlet
  move with X as well), with no cover end at all;

for cover_ends in (clamped, free) and X in :data:`EXTENTS`, meshes "coarse" and "default"
(``nip_mesh_spec`` scales n_x with asinh(X / l) from the presets taken at X = 0.3,
``preset_extent=0.3``, so the element size at the nip stays the same and the unknowns
grow only logarithmically). Negative gaps by continuation from 4e-3
(``trace_nip([4e-3, h0])``), positive ones by Newton from rest (``solve_nip``).

Two deviations separate the two effects of X:

* ``d*_long`` (q*, load, p_max): against the longest sector (X = 0.8) of the same case,
  end condition and mesh. It holds the liquid's extent effect *and* the end condition's;
  the rigid rows give the liquid's alone (their load is ~0, so no ``dload_long``);
* ``d*_ends`` (clamped rows): clamped / free - 1 at the same X, the same liquid domain:
  the end condition's effect alone. For a load on the sector's middle the clamped
  sector is stiffer and the free one more compliant than an endless cover, so
  ``|dq_ends|`` bounds the end error of either condition at that X;
  :func:`split_estimate` estimates each one's share (the liquid's effect scaled from
  the rigid rolls').

``spread`` is ``q_star_spread`` (the section fluxes' range over q*). Times: ``time_s`` is
the solve (trace or Newton) with the kernels compiled; ``warmup_s`` is a Newton solve at
H0/R = 4e-3 run first for each mesh, extent and law, which compiles them (fast when JAX's
persistent cache already holds them). Both depend on the machine's load.

Writes docs/figures/cover_ends.csv and docs/figures/cover_ends.png, prints the table,
the end-error estimate and the run time. Run:
``python benchmarks/study_cover_ends.py`` (7.6 min on 2 loaded cores for both meshes),
``... coarse`` (the coarse mesh only, ~2 min, writes nothing), ``... analyse`` (the
tables from the stored CSV). See docs/ehl.md, "Cover ends".
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

from _tables import read_rows, write_rows  # noqa: E402

from rollnip._plotting import _figure, _save  # noqa: E402
from rollnip.ehl import nip_mesh_spec, solve_nip, trace_nip  # noqa: E402

ES = 1e-4
THICKNESS = 0.05
RATIO = 0.3
DE = 1e-2
EXTENTS = (0.3, 0.35, 0.4, 0.45, 0.5, 0.6, 0.8)
LONG = EXTENTS[-1]
#: extents where the end condition no longer matters (|dq_ends| <= 4e-5): the fit of the
#: liquid's own extent effect in :func:`split_estimate`
FIT = (0.45, 0.5, 0.6)
ENDS = ("clamped", "free")
MESHES = ("coarse", "default")
#: (case, gaps): one trace from 4e-3 through the negative gaps, Newton at a positive one
RUNS = (("viscoelastic", (-2e-3,)), ("elastic", (-2e-3, -5e-3)), ("elastic", (2e-3,)),
        ("rigid", (2e-3,)), ("rigid", (1.35e-3,)))
#: (case, H0/R): the cover cases, then the rigid rolls (liquid only)
COVER_CASES = tuple((c, h) for c, hs in RUNS if c != "rigid" for h in hs)
RIGID_CASES = tuple((c, h) for c, hs in RUNS if c == "rigid" for h in hs)
START = 4e-3
FIGURES = Path(__file__).resolve().parents[1] / "docs" / "figures"
CSV_PATH = FIGURES / "cover_ends.csv"
KEYS = ("mesh", "case", "h0", "cover_ends", "extent", "n_x", "n_unknowns", "q_star", "load",
        "p_max", "dq_long", "dload_long", "dpmax_long", "dq_ends", "dload_ends",
        "dpmax_ends", "spread", "steps", "time_s", "warmup_s")


def _de(case: str) -> float | None:
    return DE if case == "viscoelastic" else None


def _spec(mesh: str, extent: float) -> Any:
    """The study's mesh: the preset's n_x taken at X = 0.3 and scaled to ``extent``."""
    return nip_mesh_spec(mesh, extent, preset_extent=0.3)


def solve_run(case: str, gaps: tuple[float, ...], extent: float, mesh: str,
              ends: str) -> list[dict[str, Any]]:
    """Rows of one case at ``gaps`` with the given sector and end condition: one trace
    from 4e-3 through negative gaps (``time_s``: from its start to that gap; ``steps``:
    the whole trace's), Newton from rest at a positive one (``steps`` 0)."""
    t0 = time.perf_counter()
    stamps: list[float] = []
    if case == "rigid":
        results = [solve_nip(gaps[0], 0.0, RATIO, thickness=THICKNESS, cover="rigid",
                             mesh=_spec(mesh, extent), extent=extent)]
        steps = 0
    elif gaps[0] > 0.0:
        results = [solve_nip(gaps[0], ES, RATIO, _de(case), THICKNESS, mesh=_spec(mesh, extent),
                             extent=extent, cover_ends=ends)]
        steps = 0
    else:
        tr = trace_nip([START, *gaps], ES, RATIO, _de(case), THICKNESS, mesh=_spec(mesh, extent),
                       extent=extent, cover_ends=ends,
                       on_result=lambda r: stamps.append(time.perf_counter()))
        results, steps, stamps = list(tr.results[1:]), tr.steps, stamps[1:]
    stamps = stamps or [time.perf_counter()]
    rows = []
    for r, t in zip(results, stamps, strict=True):
        if not r.converged:
            raise RuntimeError(f"{case} H0/R = {r.h0} X = {extent} {mesh} {ends}: "
                               "not converged")
        rows.append({"mesh": mesh, "case": case, "h0": round(r.h0, 12), "cover_ends": ends,
                     "extent": extent, "n_x": r.mesh[0], "n_unknowns": r.n_unknowns,
                     "q_star": r.q_star, "load": r.load, "p_max": r.p_max,
                     "spread": r.summary()["q_star_spread"], "steps": steps,
                     "time_s": t - t0})
    return rows


def warm_up(case: str, extent: float, mesh: str) -> float:
    """Compile the kernels of a law on this mesh (a Newton solve at 4e-3); its time."""
    t0 = time.perf_counter()
    if case == "rigid":
        solve_nip(START, 0.0, RATIO, thickness=THICKNESS, cover="rigid", mesh=_spec(mesh, extent),
                  extent=extent)
    else:
        solve_nip(START, ES, RATIO, _de(case), THICKNESS, mesh=_spec(mesh, extent), extent=extent)
    return time.perf_counter() - t0


def add_deviations(rows: list[dict[str, Any]]) -> None:
    """``d*_long`` against X = LONG (same case, gap, ends, mesh); ``d*_ends`` clamped / free."""
    index = {(r["mesh"], r["case"], r["h0"], r["cover_ends"], r["extent"]): r for r in rows}
    for r in rows:
        long = index.get((r["mesh"], r["case"], r["h0"], r["cover_ends"], LONG))
        free = (index.get((r["mesh"], r["case"], r["h0"], "free", r["extent"]))
                if r["cover_ends"] == "clamped" else None)
        for key, name in (("q_star", "dq"), ("load", "dload"), ("p_max", "dpmax")):
            if r["case"] == "rigid" and key == "load":  # ~0: antisymmetric pressure
                r[f"{name}_long"] = math.nan
            else:
                r[f"{name}_long"] = r[key] / long[key] - 1.0 if long else math.nan
            r[f"{name}_ends"] = r[key] / free[key] - 1.0 if free else math.nan


def compute(meshes: tuple[str, ...]) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    for mesh in meshes:
        for extent in EXTENTS:
            spec = _spec(mesh, extent)
            t_mesh = time.perf_counter()
            warm: dict[str, float] = {}
            for case, gaps in RUNS:
                if case not in warm:
                    warm[case] = warm_up(case, extent, mesh)
                for ends in (("-",) if case == "rigid" else ENDS):
                    for row in solve_run(case, gaps, extent, mesh, ends):
                        row["warmup_s"] = warm[case]
                        rows.append(row)
            print(f"{mesh} X = {extent} (n_x = {spec.n_x}): "
                  f"{time.perf_counter() - t_mesh:.1f} s", flush=True)
    add_deviations(rows)
    return rows


def _fmt(key: str, v: Any) -> str:
    if isinstance(v, str):
        return v
    if isinstance(v, int):
        return str(v)
    if math.isnan(v):
        return ""
    if key in ("time_s", "warmup_s"):
        return f"{v:.2f}"
    return f"{v:.10g}"


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    write_rows(path, KEYS, rows, _fmt)


def read_csv(path: Path = CSV_PATH) -> list[dict[str, Any]]:
    """The stored rows, numbers as float/int (empty deviations as nan)."""
    return read_rows(path, text=("mesh", "case", "cover_ends"),
                     ints=("n_x", "n_unknowns", "steps"))


def plot(rows: list[dict[str, Any]], path: Path) -> None:
    fig = _figure(11.0, 4.4)
    ax1, ax2 = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    styles = {"coarse": "--", "default": "-"}
    colours = {("viscoelastic", -2e-3): "C0", ("elastic", -2e-3): "C1",
               ("elastic", -5e-3): "C4", ("elastic", 2e-3): "C2", ("rigid", 2e-3): "0.4",
               ("rigid", 1.35e-3): "0.7"}
    meshes = sorted({r["mesh"] for r in rows}, key=MESHES.index)
    for mesh in meshes:
        for case, h0 in COVER_CASES:
            sel = [r for r in rows if r["mesh"] == mesh and r["case"] == case
                   and r["h0"] == h0 and r["cover_ends"] == "clamped"]
            x = [r["extent"] for r in sel]
            ax1.semilogy(x, [max(abs(r["dq_ends"]), 1e-13) for r in sel], styles[mesh],
                         marker="o", ms=3, color=colours[case, h0],
                         label=f"{case} H0/R = {h0:g} ({mesh})")
        for case, h0 in COVER_CASES[:1] + RIGID_CASES:
            for ends, marker in (("clamped", "s"), ("free", "o"), ("-", "^")):
                sel = [r for r in rows if r["mesh"] == mesh and r["case"] == case
                       and r["h0"] == h0 and r["cover_ends"] == ends]
                if not sel:
                    continue
                label = (f"{case} H0/R = {h0:g}" + ("" if ends == "-" else f", {ends}")
                         + f" ({mesh})")
                ax2.plot([r["extent"] for r in sel], [100 * r["dq_long"] for r in sel],
                         styles[mesh], marker=marker, ms=3, mfc="white",
                         color=colours[case, h0] if ends != "clamped" else "C3",
                         label=label)
    ax1.axhline(1e-4, color="k", lw=0.8, ls=":")
    ax1.set_xlabel("extent X/R (sector and liquid)")
    ax1.set_ylabel("|q*(clamped) / q*(free) - 1|")
    ax1.set_title("the end condition alone (same liquid domain)", fontsize=9)
    ax1.legend(fontsize=6.5)
    ax2.axhline(0.0, color="0.5", lw=0.6)
    ax2.set_xlabel("extent X/R")
    ax2.set_ylabel(f"q*(X) / q*(X = {LONG}) - 1  [%]")
    ax2.set_title("against the longest sector: liquid inlet/outlet + cover ends", fontsize=9)
    ax2.legend(fontsize=6)
    _save(fig, path)


def print_table(rows: list[dict[str, Any]]) -> None:
    print(f"{'mesh':7s} {'case':12s} {'H0/R':>9s} {'ends':7s} {'X':>4s} {'n':>6s} "
          f"{'q*':>14s} {'load':>10s} {'p_max':>9s} {'dq_long':>9s} {'dload_l':>9s} "
          f"{'dpmax_l':>9s} {'dq_ends':>9s} {'dload_e':>9s} {'dpmax_e':>9s} {'t[s]':>6s} "
          f"{'warm':>5s}")
    for r in rows:
        d = " ".join("         " if math.isnan(r[k]) else f"{r[k]:+9.2e}"
                     for k in ("dq_long", "dload_long", "dpmax_long", "dq_ends",
                               "dload_ends", "dpmax_ends"))
        print(f"{r['mesh']:7s} {r['case']:12s} {r['h0']:9.2e} {r['cover_ends']:7s} "
              f"{r['extent']:4.2f} {r['n_unknowns']:6d} {r['q_star']:14.8e} {r['load']:10.3f} "
              f"{r['p_max']:9.2f} {d} {r['time_s']:6.2f} {r['warmup_s']:5.1f}")


def split_estimate(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Each end condition's own error in q*, estimated (the bound is ``|dq_ends|``).

    ``dq_long`` = L(X) + e_ends(X): the liquid's extent effect L, common to both end
    conditions, plus the end error. L is modelled as ``c`` times the rigid rolls'
    ``dq_long`` (one rigid gap at a time), ``c`` fitted by least squares to the mean of
    the clamped and free ``dq_long`` over :data:`FIT` (where ``|dq_ends| <= 4e-5``);
    then ``e_ends = dq_long - c * rigid``. ``c_spread`` is the range of the pointwise
    ratios over FIT (the model's error: L(X) is uncertain by about ``c_spread / c``).
    """
    def get(mesh: str, case: str, h0: float, ends: str) -> dict[float, dict[str, Any]]:
        return {r["extent"]: r for r in rows
                if (r["mesh"], r["case"], r["h0"], r["cover_ends"]) == (mesh, case, h0, ends)}

    out = []
    for mesh in sorted({r["mesh"] for r in rows}, key=MESHES.index):
        for case, h0 in COVER_CASES:
            c_rows, f_rows = get(mesh, case, h0, "clamped"), get(mesh, case, h0, "free")
            for rig_case, rig_h0 in RIGID_CASES:
                rig = get(mesh, rig_case, rig_h0, "-")
                mean = {x: 0.5 * (c_rows[x]["dq_long"] + f_rows[x]["dq_long"]) for x in FIT}
                c = (sum(mean[x] * rig[x]["dq_long"] for x in FIT)
                     / sum(rig[x]["dq_long"] ** 2 for x in FIT))
                ratios = [mean[x] / rig[x]["dq_long"] for x in FIT]
                for x in EXTENTS[:-1]:
                    liquid = c * rig[x]["dq_long"]
                    out.append({"mesh": mesh, "case": case, "h0": h0, "rigid_h0": rig_h0,
                                "c": c, "c_spread": max(ratios) - min(ratios), "extent": x,
                                "liquid": liquid,
                                "clamped": c_rows[x]["dq_long"] - liquid,
                                "free": f_rows[x]["dq_long"] - liquid,
                                "bound": abs(c_rows[x]["dq_ends"])})
    return out


def print_split(split: list[dict[str, Any]]) -> None:
    print("\nend errors in q* (estimate: liquid effect = c x rigid rolls' extent effect)")
    print(f"{'mesh':7s} {'case':12s} {'H0/R':>9s} {'rigid':>8s} {'c':>6s} {'spread':>6s} "
          f"{'X':>4s} {'liquid':>9s} {'clamped':>9s} {'free':>9s} {'|bound|':>8s}")
    for s in split:
        print(f"{s['mesh']:7s} {s['case']:12s} {s['h0']:9.2e} {s['rigid_h0']:8.2e} "
              f"{s['c']:6.3f} {s['c_spread']:6.3f} {s['extent']:4.2f} {s['liquid']:+9.2e} "
              f"{s['clamped']:+9.2e} {s['free']:+9.2e} {s['bound']:8.1e}")


def main() -> None:
    """``[coarse]``: run (coarse only: no files written); ``analyse``: the stored CSV."""
    t0 = time.perf_counter()
    if sys.argv[1:] == ["analyse"]:
        rows = read_csv()
    else:
        meshes = ("coarse",) if sys.argv[1:] == ["coarse"] else MESHES
        rows = compute(meshes)
        FIGURES.mkdir(parents=True, exist_ok=True)
        if meshes == MESHES:
            write_csv(rows, CSV_PATH)
            plot(rows, FIGURES / "cover_ends.png")
    print_table(rows)
    print_split(split_estimate(rows))
    print(f"study run time: {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
