"""How much the cover's relaxation time changes the metered film (lubrication, sls cover).

Two covers of the same stiffness (Es = 1e-4) at the paper's base gap H0/R = -2e-3,
ratio 0.3: q* against the Deborah number, between the two elastic limits
(De -> inf: spring(Es); De -> 0: spring(Es / (1 - ratio))).

Computes at import (a test checks the numbers); plots only when run as a script.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import rollnip

BASE = rollnip.Case(model="lubrication", cover="sls", h0=-2e-3, es=1e-4, ratio=0.3, de=1e-2)
DE = np.logspace(-4, 1, 11)

branch = rollnip.trace(BASE.replace(de=DE[0]), "de", DE)
q_star = branch.q_star
q_elastic = rollnip.solve(BASE.replace(cover="spring")).q_star
q_relaxed = rollnip.solve(BASE.replace(cover="spring", es=BASE.es / (1 - BASE.ratio))).q_star

if __name__ == "__main__":
    from rollnip._plotting import plot_curve

    path = plot_curve(DE, {"sls": q_star, "De -> inf (spring Es)": np.full(DE.size, q_elastic),
                           "De -> 0 (spring Es/(1-ratio))": np.full(DE.size, q_relaxed)},
                      Path("viscoelastic_cover_vs_de.png"), "De = lambda V/R", "q* = Q/(2VR)",
                      title="H0/R = -2e-3, Es = 1e-4, ratio 0.3", logx=True)
    for de, q in zip(DE, q_star, strict=True):
        print(f"De = {de:8.2e}   q* = {q:.6f}")
    print(f"plot: {path}")
