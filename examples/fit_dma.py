"""From a rubber's dynamic mechanical data to the metered film, with the 2D model.

A DMA test gives the storage and loss moduli G'(w), G''(w) of the cover rubber.
``rollnip.fit_prony`` fits Christensen's relaxation spectrum to them (non-negative
least squares on log-spaced relaxation times); the spectrum, made dimensionless
with the roll's speed and radius, is the 2D viscoelastic cover's ``modes``.

The "measured" data here are made from a known two-mode rubber with 2% noise, so the
fit can be checked against the truth (a test does); replace OMEGA, STORAGE and LOSS
by your measurements. Computes at import; writes the spectrum and a plot when run as
a script (``python examples/fit_dma.py``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import rollnip

# the rubber (SI): G(t) = beta0 + sum beta_k/2 exp(-t/lambda_k)
TRUE = rollnip.PronySeries(beta0=4e5, betas=(3e5, 2e5), times=(2e-4, 2e-2))
OMEGA = np.logspace(0, 5, 26)                     # rad/s
rng = np.random.default_rng(1)
g1, g2 = TRUE.dynamic_moduli(OMEGA)
STORAGE = g1 * (1 + 0.02 * rng.standard_normal(OMEGA.size))
LOSS = g2 * (1 + 0.02 * rng.standard_normal(OMEGA.size))

fit = rollnip.fit_prony(OMEGA, STORAGE, LOSS)

# the line: viscosity, speed and radius of the covered roll, cover thickness, gap
VISCOSITY, SPEED, RADIUS, THICKNESS, GAP = 1.0, 2.0, 0.1, 0.005, -2e-4
modes = fit.series.dimensionless(speed=SPEED, radius=RADIUS)
case = rollnip.Case(model="fem", cover="viscoelastic", modes=modes,
                    es=fit.series.elasticity_number(VISCOSITY, SPEED, RADIUS),
                    h0=GAP / 2 / RADIUS, thickness=THICKNESS / RADIUS,
                    numerics={"mesh": "coarse"})
result = rollnip.solve(case)
flow_rate = 2 * result.q_star * SPEED * RADIUS    # m^2/s per unit width

if __name__ == "__main__":
    from rollnip.materials import plot_spectrum

    out = Path("fit_dma.toml")
    m = modes
    out.write_text("[modes]\n"
                   f"beta0 = {m.beta0!r}\n"
                   f"betas = [{', '.join(repr(b) for b in m.betas)}]\n"
                   f"times = [{', '.join(repr(t) for t in m.times)}]\n")
    plot_spectrum(fit, path="fit_dma.png")
    print(f"fitted {fit.series.n_modes} modes, rms relative residual {fit.rms_relative_error:.3g}")
    print(f"Es = {case.es:.3g}, q* = {result.q_star:.6g}, Q = {flow_rate:.4g} m^2/s")
    print(f"spectrum: {out}; the same nip from the command line: rollnip solve --model fem "
          f"--modes {out} --es {case.es:.6g} --h0 {case.h0:g} --thickness {case.thickness:g} "
          "--mesh coarse")
    print("plot: fit_dma.png")
