"""The paper's Figs. 5-9 recomputed with the coupled model: data (CSV) and PNGs.

* Fig. 5: q* vs H0/R, elastic cover (De -> inf, ratio 0), several Es, with the
  rigid-roll line (2D FEM, positive gaps);
* Fig. 6: the deformed liquid and cover domains near the nip at several gaps;
* Fig. 7: q* vs ratio at the base point (H0/R = -2e-3, Es = 1e-4, De = 1e-2);
* Fig. 8: q* vs De at the base point, ratio 0.1 and 0.3, with the elastic values;
* Fig. 9: pressure on roll A at several De, ratio 0.3.

Each figure is traced by continuation (:func:`trace_nip` in H0, then
:func:`trace_parameter` in the group at fixed H0), written as ``figN.csv``
(the data) and ``figN.png``. matplotlib is imported inside :func:`paper_figures`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import ConvergenceError
from ._solve import NipResult, trace_nip, trace_parameter

__all__ = ["paper_figures", "FIGURES", "FIG5_ES", "N_GAPS"]

FIGURES = (5, 6, 7, 8, 9)
BASE_H0, BASE_ES, BASE_DE, L_R = -2e-3, 1e-4, 1e-2, 0.05
FIG5_ES, N_GAPS = (1e-5, 1e-4, 1e-3), 31


def _write_csv(path: Path, header: list[str], columns: list[np.ndarray]) -> None:
    n = max(len(c) for c in columns)
    data = np.full((n, len(columns)), np.nan)
    for j, c in enumerate(columns):
        data[: len(c), j] = c
    np.savetxt(path, data, delimiter=",", header=",".join(header), comments="")


def _base(ratio: float, mesh: Any, extent: float) -> NipResult:
    return trace_nip([4e-3, BASE_H0], BASE_ES, ratio=ratio, de=BASE_DE, thickness=L_R,
                     mesh=mesh, extent=extent).results[-1]


def paper_figures(out: str | Path = "figures", *, mesh: Any = "coarse", extent: float = 0.3,
                  which: tuple[int, ...] = FIGURES, n_gaps: int = N_GAPS,
                  es_values: tuple[float, ...] = FIG5_ES,
                  echo: Callable[[str], None] | None = None) -> dict[int, Path]:
    """Recompute and plot the paper's figures ``which``; returns ``{N: path of figN.png}``.

    ``echo`` receives a progress line (elapsed seconds first) as each curve is traced
    and each figure written: the default-mesh set takes minutes.
    """
    t_start = time.perf_counter()

    def note(msg: str) -> None:
        if echo is not None:
            echo(f"[{time.perf_counter() - t_start:6.1f} s] {msg}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..fem import solve_rigid_fem

    outdir = Path(out)
    outdir.mkdir(parents=True, exist_ok=True)
    paths: dict[int, Path] = {}
    bases: dict[float, NipResult] = {}

    def base(ratio: float) -> NipResult:
        """The base case at this ratio, traced once and shared by Figs. 7-9."""
        if ratio not in bases:
            note(f"base case at ratio {ratio}: traced from H0/R = 4e-3")
            bases[ratio] = _base(ratio, mesh, extent)
        return bases[ratio]

    def save(fig: Any, n: int, names: list[str], cols: list[np.ndarray]) -> None:
        _write_csv(outdir / f"fig{n}.csv", names, cols)
        paths[n] = outdir / f"fig{n}.png"
        fig.savefig(paths[n], dpi=120, bbox_inches="tight")
        note(f"fig{n}: {paths[n]}")

    if 5 in which:
        gaps = np.linspace(5e-3, -5e-3, n_gaps)
        fig, ax = plt.subplots(figsize=(6, 4.2))
        cols, names = [gaps], ["h0"]
        for es in es_values:
            note(f"fig5: Es = {es:g}, {n_gaps} gaps from {gaps[0]:g} to {gaps[-1]:g}")
            label = f"Es = {es:g}"
            try:
                tr = trace_nip(gaps, es, ratio=0.0, thickness=L_R, mesh=mesh, extent=extent,
                               start_h0=float(gaps[0]))
                h, q = tr.h0, tr.q_star
            except ConvergenceError as exc:  # plot what was reached, and say so
                part = exc.trace  # type: ignore[attr-defined]
                h, q = part.h0, part.q_star
                if len(h):
                    label += f" (to H0/R = {h[-1]:.3g})"
                note(f"fig5: Es = {es:g} stopped: {exc}")
            ax.plot(h, q, "o-", ms=3, label=label)
            cols.append(q)
            names.append(f"q_star_es_{es:g}")
        pos = gaps[gaps > 2.5e-4]
        note(f"fig5: rigid rolls, {pos.size} gaps")
        q_rig = np.array([solve_rigid_fem(float(h), extent).q_star for h in pos])
        ax.plot(pos, q_rig, "k-", label="rigid rolls")
        cols.append(q_rig)
        names.append("q_star_rigid")
        ax.set_xlabel("H0/R")
        ax.set_ylabel("q* = Q/(2VR)")
        ax.set_title("Fig. 5: elastic cover, L/R = 0.05, S = 1")
        ax.legend()
        ax.grid(alpha=0.3)
        save(fig, 5, names, cols)
        plt.close(fig)

    if 6 in which:
        gaps6 = [4e-3, 1e-3, -1e-3, -3e-3]
        note("fig6: deformed domains at H0/R = 4e-3, 1e-3, -1e-3, -3e-3")
        tr = trace_nip(gaps6, BASE_ES, ratio=0.0, thickness=L_R, mesh=mesh, extent=extent)
        fig, axes = plt.subplots(len(gaps6), 1, figsize=(7, 2.0 * len(gaps6)), sharex=True)
        rows: list[tuple[float, np.ndarray, np.ndarray, np.ndarray]] = []
        for ax, r in zip(axes, tr.results, strict=True):
            P = r.problem
            assert P is not None and r.state is not None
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
            ax.set_ylabel("y/R")
            ax.set_title(f"H0/R = {r.h0:g}: film_min = {r.h_min:.2e}", fontsize=9)
            rows.append((r.h0, r.surface[:, 0], r.surface[:, 1], top[:, 1]))
        axes[-1].set_xlabel("x/R")
        fig.suptitle("Fig. 6: liquid (blue) and cover at several gaps, Es = 1e-4")
        cols6: list[np.ndarray] = []
        names6: list[str] = []
        for gap, xs, ys, ya in rows:
            cols6 += [xs, ys, ya]
            names6 += [f"x_{gap:g}", f"y_cover_{gap:g}", f"y_roll_a_{gap:g}"]
        save(fig, 6, names6, cols6)
        plt.close(fig)

    if 7 in which:
        b = base(0.3)
        note("fig7: ratio from 0.3 to 0 and to 0.5")
        ratios = np.array([0.3, 0.25, 0.2, 0.15, 0.1, 0.05, 0.0])
        tr = trace_parameter(b, "ratio", ratios[1:])
        q = np.array([b.q_star] + [r.q_star for r in tr.results])
        up = trace_parameter(b, "ratio", [0.4, 0.5])
        ratios = np.concatenate([ratios[::-1], [0.4, 0.5]])
        q = np.concatenate([q[::-1], [r.q_star for r in up.results]])
        fig, ax = plt.subplots(figsize=(5.5, 4))
        ax.plot(ratios, q, "o-")
        ax.set_xlabel("beta1/(beta0+beta1)")
        ax.set_ylabel("q*")
        ax.set_title("Fig. 7: H0/R = -2e-3, Es = 1e-4, De = 1e-2")
        ax.grid(alpha=0.3)
        save(fig, 7, ["ratio", "q_star"], [ratios, q])
        plt.close(fig)

    if 8 in which or 9 in which:
        des = np.array([1e-3, 3e-3, 1e-2, 3e-2, 1e-1, 3e-1, 1.0, 3.0, 10.0, 100.0])
        fig, ax = plt.subplots(figsize=(5.5, 4))
        cols8, names8 = [des], ["de"]
        curves: dict[float, list[NipResult]] = {}
        for ratio in (0.1, 0.3):
            b = base(ratio)
            note(f"fig8: De from {des[0]:g} to {des[-1]:g} at ratio {ratio}")
            lower = trace_parameter(b, "de", des[des < BASE_DE][::-1]).results[::-1]
            upper = trace_parameter(b, "de", des[des > BASE_DE]).results
            res = [*lower, b, *upper]
            curves[ratio] = res
            q = np.array([r.q_star for r in res])
            el = trace_nip([4e-3, BASE_H0], BASE_ES, ratio=ratio, thickness=L_R, mesh=mesh,
                           extent=extent).results[-1].q_star
            line = ax.semilogx(des, q, "o-", label=f"ratio {ratio}")[0]
            ax.axhline(el, color=line.get_color(), ls="--", lw=0.8)
            cols8 += [q, np.array([el])]
            names8 += [f"q_star_ratio_{ratio}", f"q_star_elastic_ratio_{ratio}"]
        ax.set_xlabel("De = lambda V/R")
        ax.set_ylabel("q*")
        ax.set_title("Fig. 8: H0/R = -2e-3, Es = 1e-4 (dashed: elastic)")
        ax.legend()
        ax.grid(alpha=0.3)
        if 8 in which:
            save(fig, 8, names8, cols8)
        plt.close(fig)
        if 9 in which:
            fig, ax = plt.subplots(figsize=(6, 4))
            cols9, names9 = [], []
            for r in curves[0.3]:
                de = r.material.times[0]
                if de in (1e-2, 1e-1, 1.0, 100.0) or np.isclose(de, [1e-2, 1e-1, 1.0, 100.0]
                                                                ).any():
                    ax.plot(r.x, r.pressure, label=f"De = {de:g}")
                    cols9 += [r.x, r.pressure]
                    names9 += [f"x_de_{de:g}", f"p_de_{de:g}"]
            ax.set_xlim(-0.2, 0.2)
            ax.set_xlabel("x/R")
            ax.set_ylabel("p R/(mu V) on roll A")
            ax.set_title("Fig. 9: H0/R = -2e-3, Es = 1e-4, ratio 0.3")
            ax.legend()
            ax.grid(alpha=0.3)
            save(fig, 9, names9, cols9)
            plt.close(fig)
    return paths
