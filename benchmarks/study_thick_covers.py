"""Study: thick covers (L/R = 0.02-0.3) in the 2D model: mesh families, convergence, curves.

Industrial covers run L/R = 0.02-0.3. For each thickness in :data:`THICKNESSES` a family
of three nested meshes (:data:`FAMILIES`: member k doubles n_x, the liquid's n_y and the
cover's n_r k times and takes the 2^k-th root of the radial ratio, so every element of
member k is split into two in each direction in member k + 1; the cover's elements are
graded towards the loaded surface, more strongly the thicker the cover) is traced from
H0/R = 4e-3 through +2e-3 to -2e-3 (one continuation, ``trace_nip``), elastic,
Es = 1e-4, ratio 0.3, at the 2D model's defaults (extent 0.3, clamped cover ends). From
the three q* an observed order p = log2(d1 / d2) and the Richardson value
q_ext = q_3 + d2 / (2^p - 1) are fitted (d1 = q_2 - q_1, d2 = q_3 - q_2). Two checks of
the estimate: ``x2`` (the middle member with n_x doubled alone: the x error, the
slowest-converging direction for thick covers) and, at L/R = 0.3, ``ends2`` (the middle
member with only the elements beyond |x| = 0.2 split in two: where that x error sits).
:func:`analyse` turns them into each member's ``error`` and marks the ``recommended``
member (the cheapest with ``error < TOL`` at both gaps). :data:`FAMILY_CASES` adds the
viscoelastic base case (ratio 0.3, De = 1e-2) at :data:`VISCO_THICKNESS` and the same
families with traction-free ends on a sector of extent 0.5 at L/R = 0.1 and 0.3 (n_x
carried to the extent with asinh(X / l), the same elements at the nip as
``nip_mesh_spec``'s presets).

``ends`` rows: at L/R = 0.1 and 0.3, H0/R = -2e-3, the middle member with clamped and
traction-free ends at extents 0.3 and 0.5 (the combinations no family covers; at
L/R = 0.3 each with its n_x-doubled companion, level ``x2``), and the exact-layer
lubrication cover at the same extents: the sector's ends decide q* of thick covers.

``curve`` rows: Fig. 5-style q*(H0/R), :data:`CURVE_GAPS` (5e-3 to -5e-3), at
L/R = 0.02, 0.1, 0.3 on the recommended elastic mesh of the default model (its finest
member where none is within TOL), at L/R = 0.3 also with free ends at extent 0.5
(:data:`CURVE_FREE`), and the exact bonded-layer lubrication cover
(``rollnip.trace(Case(model="lubrication", cover="layer", ...))``, the same Es, ratio
and extent, elastic) beside each. A 2D curve that stops early keeps the points reached
and its continuation's message (``note``).

Times: ``time_s`` is the whole trace (start Newton at 4e-3 and every step; on the first
run of a mesh it includes JAX's compilation, later runs take the kernels from the
persistent cache) on the machine as it is (2 shared cores).

Writes docs/figures/thick_covers.csv and docs/figures/thick_covers.png, prints the
tables and the run time. Run: ``python benchmarks/study_thick_covers.py`` (everything,
10.7 min on 2 shared cores with a warm compilation cache; ~13 min under a load of 4),
``... analyse`` (tables and figure from the stored CSV).
See docs/ehl.md, "Thick covers".
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import dataclasses  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402
from _tables import read_rows, write_rows  # noqa: E402

import rollnip  # noqa: E402
from rollnip._plotting import _figure, _save  # noqa: E402
from rollnip.ehl import nip_mesh_spec, trace_nip  # noqa: E402
from rollnip.ehl._coupled import NipMesh  # noqa: E402

ES = 1e-4
RATIO = 0.3
DE = 1e-2
START = 4e-3
EXTENT = 0.3          # the 2D model's default sector and liquid domain
ENDS = "clamped"      # the 2D model's default cover ends
NIP_LENGTH = 0.05     # the station grading length (nip_mesh_spec's default)
THICKNESSES = (0.02, 0.05, 0.1, 0.2, 0.3)
GAPS = (2e-3, -2e-3)
#: coarsest member (n_x, n_y, n_r, radial_ratio) of each thickness's family: n_r fixed,
#: the elements graded towards the loaded surface more strongly the thicker the cover
FAMILIES = {0.02: (40, 1, 2, 1.0), 0.05: (40, 1, 2, 1.5), 0.1: (40, 1, 2, 2.25),
            0.2: (40, 1, 2, 3.0), 0.3: (40, 1, 2, 4.0)}
LEVELS = 3
VISCO_THICKNESS = 0.3
#: the families run: (L/R, law, cover ends, extent); the default model for every
#: thickness, the viscoelastic base case at one, and free ends on a longer sector (the
#: remedy for thick covers) at two
FAMILY_CASES = ([(L, "elastic", ENDS, EXTENT) for L in THICKNESSES]
                + [(VISCO_THICKNESS, "viscoelastic", ENDS, EXTENT),
                   (0.1, "elastic", "free", 0.5), (0.3, "elastic", "free", 0.5)])
#: Richardson error wanted of the recommended mesh (relative, in q*)
TOL = 1e-4
#: the ends block: thicknesses, extents, end conditions
ENDS_THICKNESSES = (0.1, 0.3)
ENDS_EXTENTS = (0.3, 0.5)
ENDS_GAP = -2e-3
#: the ends2 check: the elements beyond this |x| split in two
END_REGION = 0.2
CURVE_THICKNESSES = (0.02, 0.1, 0.3)
#: the extra curve: the thickest cover with free ends on the longer sector
CURVE_FREE = (0.3, "free", 0.5)
CURVE_GAPS = tuple(float(v) for v in np.round(np.linspace(5e-3, -5e-3, 21), 10))
FIGURES = Path(__file__).resolve().parents[1] / "docs" / "figures"
CSV_PATH = FIGURES / "thick_covers.csv"
KEYS = ("part", "model", "law", "thickness", "ends", "extent", "level", "n_x", "n_y", "n_r",
        "radial_ratio", "h0", "unknowns", "q_star", "load", "p_max", "max_strain",
        "newton_iterations", "steps", "time_s", "order", "q_extrapolated",
        "richardson_error", "x_error", "error", "recommended", "note")


def member(base: tuple[int, int, int, float], k: int) -> tuple[int, int, int, float]:
    """Member ``k`` of a family: counts x 2^k, radial ratio to the power 2^-k (nested)."""
    n_x, n_y, n_r, q = base
    return n_x * 2 ** k, n_y * 2 ** k, n_r * 2 ** k, q ** (0.5 ** k)


def scaled_n_x(n_x: int, extent: float) -> int:
    """``n_x`` at extent 0.3 carried to ``extent`` with the same elements at the nip."""
    return 2 * max(2, round(0.5 * n_x * np.arcsinh(extent / NIP_LENGTH)
                            / np.arcsinh(0.3 / NIP_LENGTH)))


@dataclasses.dataclass(frozen=True)
class EndRefinedMesh(NipMesh):
    """A :class:`NipMesh` with given stations (the ``ends2`` check only: the stations of
    another mesh with the elements beyond ``|x| = END_REGION`` split in two)."""

    x_stations: tuple[float, ...] = ()

    @property
    def stations(self) -> np.ndarray:
        return np.array(self.x_stations)


def end_refined(m: tuple[int, int, int, float]) -> EndRefinedMesh:
    """The mesh ``m`` with the elements beyond |x| = END_REGION split in two."""
    n_x, n_y, n_r, q = m
    ends = nip_mesh_spec((n_x, n_y, n_r), EXTENT, NIP_LENGTH, q).stations[0::2]
    out = [ends[0]]
    for a, b in zip(ends[:-1], ends[1:], strict=True):
        if abs(0.5 * (a + b)) > END_REGION:
            out.append(0.5 * (a + b))
        out.append(b)
    e = np.array(out)
    x = np.empty(2 * e.size - 1)
    x[0::2], x[1::2] = e, 0.5 * (e[:-1] + e[1:])
    return EndRefinedMesh(e.size - 1, n_y, n_r, EXTENT, NIP_LENGTH, q,
                          x_stations=tuple(float(v) for v in x))


def _row(part: str, **kw: Any) -> dict[str, Any]:
    row = {k: "" for k in KEYS}
    row.update(part=part, **kw)
    return row


def run_2d(part: str, thickness: float, mesh: NipMesh, law: str, gaps: tuple[float, ...],
           level: str, ends: str = ENDS) -> list[dict[str, Any]]:
    """One continuation from 4e-3 through ``gaps``: a row per gap reached (or one row
    saying where it stopped)."""
    de = DE if law == "viscoelastic" else None
    t0 = time.perf_counter()
    tr = trace_nip(list(gaps), ES, RATIO, de, thickness, cover=law, mesh=mesh,
                   extent=mesh.extent, cover_ends=ends, start_h0=max(START, gaps[0]),
                   raise_on_failure=False)
    dt = time.perf_counter() - t0
    note = "" if tr.completed else tr.message.replace(",", ";")
    base = dict(model="fem", law=law, thickness=thickness, ends=ends, extent=mesh.extent,
                level=level, n_x=mesh.n_x, n_y=mesh.n_y, n_r=mesh.n_r,
                radial_ratio=round(mesh.radial_ratio, 6), steps=tr.steps,
                time_s=round(dt, 1))
    rows = [_row(part, **base, h0=r.h0, unknowns=r.n_unknowns, q_star=r.q_star, load=r.load,
                 p_max=r.p_max, max_strain=r.max_strain,
                 newton_iterations=r.newton_iterations, note=note) for r in tr.results]
    if not tr.completed:
        if not rows:
            rows = [_row(part, **base, h0=math.nan, note=note)]
        strain = f"{tr.results[-1].max_strain:.3f}" if tr.results else "-"
        print(f"  stopped (L/R = {thickness}, {level}, max strain {strain}): {tr.message}",
              flush=True)
    print(f"  {part} L/R = {thickness} {law} {level} ({mesh.n_x}, {mesh.n_y}, {mesh.n_r}, "
          f"{mesh.radial_ratio:.4g}) X = {mesh.extent} {ends}: {dt:.1f} s, {tr.steps} steps",
          flush=True)
    return rows


def run_layer(part: str, thickness: float, gaps: tuple[float, ...],
              extent: float = EXTENT) -> list[dict[str, Any]]:
    """The exact bonded-layer lubrication cover, elastic, the same groups and extent."""
    t0 = time.perf_counter()
    case = rollnip.Case(model="lubrication", cover="layer", es=ES, ratio=RATIO, de=math.inf,
                        thickness=thickness, h0=gaps[0], extent=extent)
    tr = rollnip.trace(case, "h0", list(gaps), raise_on_failure=False)
    dt = time.perf_counter() - t0
    note = "" if tr.completed else tr.message.replace(",", ";")
    print(f"  {part} layer L/R = {thickness} X = {extent}: {dt:.1f} s", flush=True)
    return [_row(part, model="layer", law="elastic", thickness=thickness, ends="-",
                 extent=extent, level="-", h0=h, q_star=r.q_star, load=r.load, p_max=r.p_max,
                 newton_iterations=r.newton_iterations, time_s=round(dt, 1), note=note)
            for h, r in zip(gaps, tr.results, strict=False)]


def richardson(q: list[float]) -> tuple[float, float]:
    """(observed order, extrapolated value) of three values on meshes refined by 2;
    (nan, nan) unless the differences are monotone and falling."""
    d1, d2 = q[1] - q[0], q[2] - q[1]
    if d1 * d2 <= 0.0 or abs(d2) >= abs(d1):
        return math.nan, math.nan
    p = math.log2(d1 / d2)
    return p, q[2] + d2 / (2.0 ** p - 1.0)


def family_mesh(case: tuple[float, str, str, float], k: int | str) -> NipMesh:
    """Member ``k`` (0, 1, 2; ``"x2"``: member 1 with n_x doubled; ``"ends2"``: member 1
    with its end elements split) of a family case, n_x carried to the case's extent."""
    L, _, _, extent = case
    n_x, n_y, n_r, q = member(FAMILIES[L], 1 if isinstance(k, str) else k)
    if k == "ends2":
        return end_refined((n_x, n_y, n_r, q))
    n_x = n_x if extent == EXTENT else scaled_n_x(n_x, extent)
    return nip_mesh_spec((2 * n_x if k == "x2" else n_x, n_y, n_r), extent, NIP_LENGTH, q)


def families(rows: list[dict[str, Any]]) -> None:
    for case in FAMILY_CASES:
        L, law, ends, extent = case
        levels: list[int | str] = [*range(LEVELS), "x2"]
        if (L, law, ends, extent) == (max(THICKNESSES), "elastic", ENDS, EXTENT):
            levels.append("ends2")
        for k in levels:
            rows += run_2d("family", L, family_mesh(case, k), law, GAPS, str(k), ends)


def ends_block(rows: list[dict[str, Any]]) -> None:
    for L in ENDS_THICKNESSES:
        n_x, n_y, n_r, q = member(FAMILIES[L], 1)
        for extent in ENDS_EXTENTS:
            nx = n_x if extent == EXTENT else scaled_n_x(n_x, extent)
            for ends in ("clamped", "free"):
                if (L, "elastic", ends, extent) in FAMILY_CASES:
                    continue  # the family's middle member and its x2 companion
                levels = (("1", nx), ("x2", 2 * nx)) if L == max(ENDS_THICKNESSES) else \
                    (("1", nx),)
                for level, nxl in levels:
                    mesh = nip_mesh_spec((nxl, n_y, n_r), extent, NIP_LENGTH, q)
                    rows += run_2d("ends", L, mesh, "elastic", (ENDS_GAP,), level, ends)
            rows += run_layer("ends", L, (2e-3, 0.0, ENDS_GAP), extent)[-1:]


def analyse(rows: list[dict[str, Any]]) -> None:
    """Per family and gap: the observed order, the Richardson value and each member's
    error against it, the x check, the error used and the recommended member.

    ``richardson_error`` of member k is ``q_k / q_ext - 1`` (empty when the three q* are
    not monotone with falling differences). ``x_error`` of member k is
    ``-2^(2-k) (q_x2 / q_1 - 1)``: the x error of the middle member (q_1) extrapolated
    from its n_x-doubled companion with order 1 (measured 0.8-1.2 along x at L/R >= 0.1:
    the clamped corners at the sector's ends) and carried to the other members with that
    order. ``error`` = max(|richardson_error|, |x_error|); without a Richardson value
    the difference to the finest member (its own last difference for the finest)
    stands in for it. The recommended member is the one with the fewest unknowns whose
    ``error < TOL`` at every gap.
    """
    fam = [r for r in rows if r["part"] == "family" and r["h0"] == r["h0"]]
    for key in sorted({(r["thickness"], r["law"], r["ends"], r["extent"]) for r in fam}):
        members: dict[int, list[dict[str, Any]]] = {}
        for h0 in GAPS:
            sel = {r["level"]: r for r in fam
                   if (r["thickness"], r["law"], r["ends"], r["extent"]) == key
                   and r["h0"] == h0}
            if not all(str(k) in sel for k in range(LEVELS)):
                continue
            q = [sel[str(k)]["q_star"] for k in range(LEVELS)]
            p, q_ext = richardson(q)
            x2 = sel.get("x2")
            dx = x2["q_star"] / q[1] - 1.0 if x2 else math.nan
            for level, r in sel.items():
                r["order"] = p
                r["q_extrapolated"] = q_ext
                r["richardson_error"] = r["q_star"] / q_ext - 1.0 if q_ext == q_ext else math.nan
                r["x_error"] = -2.0 ** (2 - int(level)) * dx if level.isdigit() else math.nan
                r["recommended"] = 0
                if not level.isdigit():
                    r["error"] = math.nan
                    continue
                e = r["richardson_error"]
                if e != e:  # no Richardson value: the difference to the finest member
                    e = (r["q_star"] / q[2] - 1.0 if level != str(LEVELS - 1)
                         else q[2] / q[1] - 1.0)
                r["error"] = max(abs(e), abs(r["x_error"])) if dx == dx else abs(e)
            for k in range(LEVELS):
                members.setdefault(k, []).append(sel[str(k)])
        ok = [k for k, rs in members.items() if len(rs) == len(GAPS)
              and all(r["error"] < TOL for r in rs)]
        if ok:
            best = min(ok, key=lambda k: members[k][0]["unknowns"])
            for r in members[best]:
                r["recommended"] = 1


def recommended_mesh(rows: list[dict[str, Any]], thickness: float, ends: str = ENDS,
                     extent: float = EXTENT) -> tuple[NipMesh, str]:
    """The recommended elastic member of a family (else its finest), and which."""
    sel = [r for r in rows if r["part"] == "family" and r["thickness"] == thickness
           and r["law"] == "elastic" and r["ends"] == ends and r["extent"] == extent
           and r["level"] in [str(k) for k in range(LEVELS)]]
    rec = [r for r in sel if r["recommended"] == 1]
    r = rec[0] if rec else max(sel, key=lambda r: int(r["level"]))
    mesh = nip_mesh_spec((int(r["n_x"]), int(r["n_y"]), int(r["n_r"])), extent, NIP_LENGTH,
                         float(r["radial_ratio"]))
    return mesh, "recommended" if rec else f"finest (none within {TOL:g})"


def curves(rows: list[dict[str, Any]]) -> None:
    for L, ends, extent in [(L, ENDS, EXTENT) for L in CURVE_THICKNESSES] + [CURVE_FREE]:
        mesh, why = recommended_mesh(rows, L, ends, extent)
        print(f"  curve L/R = {L} {ends} X = {extent}: mesh ({mesh.n_x}, {mesh.n_y}, "
              f"{mesh.n_r}, {mesh.radial_ratio:.4g}) ({why})", flush=True)
        rows += run_2d("curve", L, mesh, "elastic", CURVE_GAPS, "curve", ends)
        rows += run_layer("curve", L, CURVE_GAPS, extent)


# ------------------------------------------------------------------------------ output
def _fmt(key: str, v: Any) -> str:
    if isinstance(v, str):
        return v
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    if key in ("time_s",):
        return f"{v:.1f}"
    return f"{v:.10g}"


def write_csv(rows: list[dict[str, Any]], path: Path = CSV_PATH) -> None:
    write_rows(path, KEYS, rows, _fmt)


_TEXT = ("part", "model", "law", "ends", "level", "note")
_INT = ("n_x", "n_y", "n_r", "unknowns", "newton_iterations", "steps", "recommended")


def read_csv(path: Path = CSV_PATH) -> list[dict[str, Any]]:
    """The stored rows: numbers as float / int, empty numbers as nan (ints as -1)."""
    return read_rows(path, text=_TEXT, ints=_INT, missing_int=-1)


def print_tables(rows: list[dict[str, Any]]) -> None:
    print("\nmesh families (rich = q*/q_ext - 1, x_err: the x check, error: the one used)")
    print(f"{'L/R':>5s} {'law':4s} {'ends':5s} {'X':>4s} {'lvl':>5s} "
          f"{'mesh (n_x,n_y,n_r,q)':>20s} {'n':>6s} {'H0/R':>7s} {'q*':>14s} {'load':>9s} "
          f"{'p_max':>9s} {'strain':>6s} {'p':>5s} {'rich':>9s} {'x_err':>9s} {'error':>8s} "
          f"{'rec':>3s} {'t[s]':>6s}")
    for r in rows:
        if r["part"] != "family":
            continue
        mesh = f"({r['n_x']},{r['n_y']},{r['n_r']},{r['radial_ratio']:.3g})"
        p = "" if not r["order"] == r["order"] else f"{r['order']:.2f}"
        err = "" if not r["richardson_error"] == r["richardson_error"] else \
            f"{r['richardson_error']:+9.1e}"
        xe = "" if not r["x_error"] == r["x_error"] else f"{r['x_error']:+9.1e}"
        used = "" if not r["error"] == r["error"] else f"{r['error']:8.1e}"
        print(f"{r['thickness']:5.2f} {r['law'][:4]:4s} {r['ends'][:5]:5s} {r['extent']:4.2f} "
              f"{r['level']:>5s} {mesh:>20s} "
              f"{r['unknowns']:6d} {r['h0']:7.0e} {r['q_star']:14.8e} {r['load']:9.2f} "
              f"{r['p_max']:9.1f} {r['max_strain']:6.3f} {p:>5s} {err:>9s} {xe:>9s} {used:>8s} "
              f"{'*' if r['recommended'] == 1 else '':>3s} {r['time_s']:6.1f}"
              + (f"  {r['note']}" if r["note"] else ""))
    print("\nsector ends at H0/R = -2e-3 (middle member; x2: n_x doubled; layer: the exact "
          "layer, no ends)")
    ends_rows = [r for r in rows if r["part"] == "ends" or (
        r["part"] == "family" and r["law"] == "elastic" and r["level"] in ("1", "x2")
        and r["thickness"] in ENDS_THICKNESSES and r["h0"] == ENDS_GAP
        and (r["thickness"] == max(ENDS_THICKNESSES) or r["level"] == "1"))]
    ends_rows.sort(key=lambda r: (r["thickness"], r["extent"], r["model"], r["ends"],
                                  r["level"]))
    for r in ends_rows:
        print(f"{r['thickness']:5.2f} {r['model']:5s} {r['ends']:7s} X = {r['extent']:.2f} "
              f"{r['level']:>3s} n_x = {r['n_x']:4d} q* = {r['q_star']:.8e} "
              f"load = {r['load']:9.2f} p_max = {r['p_max']:8.1f} t = {r['time_s']:.1f} s")
    print("\nFig. 5-style curves: q* (2D recommended mesh | exact layer | 2D / layer - 1)")
    for L, ends, extent in [(L, ENDS, EXTENT) for L in CURVE_THICKNESSES] + [CURVE_FREE]:
        fem = {r["h0"]: r for r in rows if r["part"] == "curve" and r["model"] == "fem"
               and r["thickness"] == L and r["ends"] == ends and r["extent"] == extent}
        lay = {r["h0"]: r for r in rows if r["part"] == "curve" and r["model"] == "layer"
               and r["thickness"] == L and r["extent"] == extent}
        for h in CURVE_GAPS:
            f, g = fem.get(h), lay.get(h)
            qf = f"{f['q_star']:.6e} (strain {f['max_strain']:.2f})" if f else "-" * 26
            qg = f"{g['q_star']:.6e}" if g else "-"
            d = f"{f['q_star'] / g['q_star'] - 1:+.2%}" if f and g else ""
            print(f"  L/R = {L:4.2f} {ends} X = {extent} H0/R = {h:+.1e}: {qf} | {qg} | {d}")
        notes = {r["note"] for r in fem.values() if r["note"]}
        for n in notes:
            print(f"  L/R = {L}: 2D curve: {n}")


def plot(rows: list[dict[str, Any]], path: Path) -> None:
    from matplotlib.ticker import NullFormatter

    fig = _figure(11.0, 4.6)
    ax1, ax2 = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    curves_ = [(L, ENDS, EXTENT, f"C{i}", "-", "--") for i, L in enumerate(CURVE_THICKNESSES)]
    curves_.append((*CURVE_FREE, f"C{CURVE_THICKNESSES.index(CURVE_FREE[0])}", "-.", ":"))
    for L, ends, extent, c, ls_fem, ls_layer in curves_:
        fem = sorted((r for r in rows if r["part"] == "curve" and r["model"] == "fem"
                      and r["thickness"] == L and r["ends"] == ends and r["extent"] == extent
                      and r["h0"] == r["h0"]), key=lambda r: -r["h0"])
        lay = sorted((r for r in rows if r["part"] == "curve" and r["model"] == "layer"
                      and r["thickness"] == L and r["extent"] == extent),
                     key=lambda r: -r["h0"])
        where = "" if (ends, extent) == (ENDS, EXTENT) else f", {ends} ends, X = {extent}"
        if fem:
            m = fem[0]
            stop = "" if not m["note"] else f", stops after {fem[-1]['h0']:g}"
            ax1.plot([r["h0"] for r in fem], [r["q_star"] for r in fem], ls_fem, marker="o",
                     ms=2.5, color=c,
                     label=f"2D, L/R = {L}{where} ({m['n_x']},{m['n_y']},{m['n_r']}, "
                           f"q {m['radial_ratio']:.3g}){stop}")
        if lay:
            ax1.plot([r["h0"] for r in lay], [r["q_star"] for r in lay], ls_layer, color=c,
                     lw=1.2, label=f"exact layer, L/R = {L}" + (f", X = {extent}"
                                                              if extent != EXTENT else ""))
    ax1.invert_xaxis()
    ax1.set_xlabel("H0/R")
    ax1.set_ylabel("q*")
    ax1.set_title(f"elastic, Es = {ES:g}; 2D: extent {EXTENT}, {ENDS} cover ends unless "
                  "noted", fontsize=8.5)
    ax1.legend(fontsize=6)
    keys = [(L, ENDS, EXTENT) for L in THICKNESSES] + [
        (L, e, x) for L, law, e, x in FAMILY_CASES if (e, x) != (ENDS, EXTENT)
        and law == "elastic"]
    for i, (L, ends, extent) in enumerate(keys):
        for h0, marker in zip(GAPS, ("o", "s"), strict=True):
            sel = sorted((r for r in rows if r["part"] == "family" and r["law"] == "elastic"
                          and r["thickness"] == L and r["ends"] == ends
                          and r["extent"] == extent and r["h0"] == h0
                          and r["level"] in [str(k) for k in range(LEVELS)]),
                         key=lambda r: r["unknowns"])
            rich = [r for r in sel if r["richardson_error"] == r["richardson_error"]]
            if (ends, extent) == (ENDS, EXTENT):
                name = f"L/R = {L}"
            else:
                name = f"L/R = {L}, {ends}, X = {extent}"
            if rich:
                ax2.loglog([r["unknowns"] for r in rich],
                           [max(abs(r["richardson_error"]), 1e-9) for r in rich], "-",
                           marker=marker, ms=4, color=f"C{i}",
                           mfc="white" if h0 > 0 else None,
                           label=f"{name}, H0/R = {h0:+.0e}")
            xs = [r for r in sel if r["x_error"] == r["x_error"]]
            ax2.loglog([r["unknowns"] for r in xs], [abs(r["x_error"]) for r in xs], ":",
                       color=f"C{i}", lw=0.9)
    ax2.axhline(TOL, color="k", lw=0.8, ls="--")
    ax2.xaxis.set_minor_formatter(NullFormatter())
    ax2.set_xlabel("unknowns")
    ax2.set_ylabel("estimated |error| in q*")
    ax2.set_title("families (x2 per member): Richardson (solid), x check (dotted); "
                  "filled: H0/R = -2e-3", fontsize=8)
    ax2.legend(fontsize=5.5, ncol=2)
    _save(fig, path)


def main() -> None:
    """No argument: run everything and write the CSV and figure; ``analyse``: the
    tables and the figure from the stored CSV."""
    t0 = time.perf_counter()
    if sys.argv[1:] == ["analyse"]:
        rows = read_csv()
        analyse(rows)
        plot(rows, FIGURES / "thick_covers.png")
    else:
        rows: list[dict[str, Any]] = []
        print("mesh families", flush=True)
        families(rows)
        analyse(rows)
        print("sector ends", flush=True)
        ends_block(rows)
        print("Fig. 5-style curves", flush=True)
        curves(rows)
        FIGURES.mkdir(parents=True, exist_ok=True)
        write_csv(rows)
        rows = read_csv()
        plot(rows, FIGURES / "thick_covers.png")
    analyse(rows)
    print_tables(rows)
    print(f"study run time: {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
