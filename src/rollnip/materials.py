r"""Cover materials: Christensen relaxation spectra (Prony series) and where they come from.

A :class:`PronySeries` holds Christensen's constants (docs/physics.md, section 3)::

    sigma = -pi I + F [beta0 I + sum_k beta_k (E - H_k)] F^T,   H_k with time lambda_k

In small strain this is a linear viscoelastic solid with the shear
relaxation modulus and dynamic moduli::

    G(t)    = beta0 + sum_k (beta_k / 2) exp(-t / lambda_k)
    G'(w)   = beta0 + sum_k (beta_k / 2) (w lambda_k)^2 / (1 + (w lambda_k)^2)
    G''(w)  = sum_k (beta_k / 2) (w lambda_k) / (1 + (w lambda_k)^2)

so ``G(inf) = beta0`` (relaxed) and ``G(0) = beta0 + sum beta_k / 2``
(instantaneous); an incompressible tensile modulus is ``E = 3 G``. The
spectrum comes from parameters, from a TOML table (:func:`prony_from_toml`),
or from dynamic mechanical data by non-negative least squares on a
log-spaced set of relaxation times (:func:`fit_prony`). :func:`shore_a_to_modulus`
turns a Shore A hardness into a Young's modulus (Gent 1958).

:meth:`PronySeries.dimensionless` gives the solver's constants: moduli in
units of ``beta0 + sum beta_k`` and relaxation times as Deborah numbers
``De_k = lambda_k V / R``.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._errors import InputError

__all__ = [
    "PronyFit",
    "PronySeries",
    "fit_prony",
    "plot_spectrum",
    "prony_from_toml",
    "shore_a_to_modulus",
]


@dataclass(frozen=True)
class PronySeries:
    """Christensen's constants: ``beta0`` and modes ``(beta_k, lambda_k)``.

    Units are the caller's (e.g. Pa and s); :meth:`dimensionless` scales
    them. ``lambda_k`` may be ``inf`` (a mode that never relaxes) or 0 (a
    mode that is always relaxed). Validated at construction.
    """

    beta0: float
    betas: tuple[float, ...] = ()
    times: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "beta0", float(self.beta0))
        object.__setattr__(self, "betas", tuple(float(b) for b in np.atleast_1d(self.betas)))
        object.__setattr__(self, "times", tuple(float(t) for t in np.atleast_1d(self.times)))
        if not (math.isfinite(self.beta0) and self.beta0 >= 0.0):
            raise InputError("beta0", f"must be finite and >= 0, got {self.beta0}")
        if len(self.betas) != len(self.times):
            raise InputError("betas", f"{len(self.betas)} moduli for {len(self.times)} "
                             "relaxation times")
        for b in self.betas:
            if not (math.isfinite(b) and b >= 0.0):
                raise InputError("betas", f"every beta_k must be finite and >= 0, got {b}")
        for t in self.times:
            if not t >= 0.0:  # also rejects nan
                raise InputError("times", f"every relaxation time must be >= 0, got {t}")
        if self.total <= 0.0:
            raise InputError("beta0", "beta0 + sum(betas) must be > 0")

    @classmethod
    def single(cls, beta0: float, beta1: float, lam: float) -> PronySeries:
        """The paper's one-mode model."""
        return cls(beta0, (beta1,), (lam,))

    @classmethod
    def from_ratio(cls, ratio: float, deborah: float | tuple[float, ...],
                   weights: tuple[float, ...] | None = None) -> PronySeries:
        """Dimensionless spectrum: ``beta0 = 1 - ratio``, modes share ``ratio``.

        ``ratio = beta1/(beta0+beta1)`` and ``De = lambda V/R`` of the
        paper; several Deborah numbers split ratio by ``weights`` (equal
        by default).
        """
        if not 0.0 <= ratio <= 1.0:
            raise InputError("ratio", f"must be in [0, 1], got {ratio}")
        des = tuple(np.atleast_1d(np.asarray(deborah, dtype=float)))
        w = np.ones(len(des)) if weights is None else np.asarray(weights, dtype=float)
        if w.shape != (len(des),) or np.any(w < 0) or w.sum() <= 0:
            raise InputError("weights", "need one non-negative weight per Deborah number")
        return cls(1.0 - ratio, tuple(ratio * w / w.sum()), des)

    @classmethod
    def mooney_rivlin(cls, c1: float, c2: float) -> PronySeries:
        """The plane-strain Mooney-Rivlin cover ``-pi I + 2 c1 B - 2 c2 B^-1``.

        In plane strain with ``det F = 1``, ``B^-1 = tr(B) I - B``, so the law is
        neo-Hookean with modulus ``2 (c1 + c2)`` and ``pi`` shifted by
        ``2 c2 tr B``: the same displacements as ``PronySeries(2 (c1 + c2))``
        (the paper's ``beta0 B + beta1 B^-1`` is ``c1 = beta0/2, c2 = -beta1/2``).
        """
        if not c1 + c2 > 0:
            raise InputError("c2", f"need c1 + c2 > 0, got c1 = {c1}, c2 = {c2}")
        return cls(2.0 * (c1 + c2))

    def elasticity_number(self, viscosity: float, speed: float, radius: float) -> float:
        """``Es = mu V / ((beta0 + sum beta_k) R)`` (docs/physics.md, section 1), any units."""
        if not (viscosity > 0 and speed > 0 and radius > 0):
            raise InputError("viscosity", "viscosity, speed and radius must be > 0")
        return viscosity * speed / (self.total * radius)

    @property
    def n_modes(self) -> int:
        return len(self.betas)

    @property
    def total(self) -> float:
        """``beta0 + sum beta_k``: the stress scale of the 2D model."""
        return self.beta0 + sum(self.betas)

    @property
    def ratio(self) -> float:
        """``sum beta_k / (beta0 + sum beta_k)``: the relaxing fraction."""
        return sum(self.betas) / self.total

    @property
    def instantaneous_shear_modulus(self) -> float:
        """``beta0 + sum beta_k / 2``: small-strain modulus of the De -> inf limit."""
        return self.beta0 + 0.5 * sum(self.betas)

    @property
    def relaxed_shear_modulus(self) -> float:
        """``beta0``: small-strain modulus of the De -> 0 limit."""
        return self.beta0

    def dimensionless(self, speed: float = 1.0, radius: float = 1.0) -> PronySeries:
        """Moduli over ``beta0 + sum beta_k``, times as ``De_k = lambda_k V / R``."""
        if not (speed > 0 and radius > 0):
            raise InputError("speed", "speed and radius must be > 0")
        s = self.total
        return PronySeries(self.beta0 / s, tuple(b / s for b in self.betas),
                           tuple(t * speed / radius for t in self.times))

    def relaxation_modulus(self, t: Any) -> np.ndarray:
        """Small-strain shear relaxation modulus ``G(t)``."""
        t = np.asarray(t, dtype=float)[..., None]
        lam = np.asarray(self.times)
        b = np.asarray(self.betas)
        with np.errstate(divide="ignore", invalid="ignore"):
            e = np.where(lam > 0, np.exp(-t / np.where(lam > 0, lam, 1.0)), 0.0)
        return self.beta0 + np.sum(0.5 * b * e, axis=-1)

    def dynamic_moduli(self, omega: Any) -> tuple[np.ndarray, np.ndarray]:
        """Small-strain shear storage and loss moduli ``(G', G'')`` at angular frequency omega."""
        x = np.asarray(omega, dtype=float)[..., None] * np.asarray(self.times)
        b = 0.5 * np.asarray(self.betas)
        with np.errstate(invalid="ignore"):
            frac = np.where(np.isinf(x), 1.0, x**2 / (1 + x**2))
            loss = np.where(np.isinf(x), 0.0, x / (1 + x**2))
        return self.beta0 + np.sum(b * frac, axis=-1), np.sum(b * loss, axis=-1)


def prony_from_toml(source: str | Path | dict[str, Any], table: str | None = None) -> PronySeries:
    """Read a spectrum from TOML: a path, a TOML string, or an already parsed dict.

    Accepted layout (``table`` selects a sub-table by dotted name)::

        [cover.material]
        beta0 = 0.7e6          # Pa
        betas = [0.2e6, 0.1e6] # Pa
        times = [1e-4, 1e-2]   # s  (or "lambdas")
    """
    if isinstance(source, dict):
        data: Any = source
    else:
        text = str(source)
        path = Path(text) if "\n" not in text and "=" not in text else None
        try:
            data = tomllib.loads(path.read_text() if path is not None else text)
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise InputError("material", f"cannot read TOML: {exc}") from exc
    if table:
        for key in table.split("."):
            if not isinstance(data, dict) or key not in data:
                raise InputError("material", f"no table [{table}]")
            data = data[key]
    if not isinstance(data, dict) or "beta0" not in data:
        raise InputError("material", "the table needs beta0 (and betas, times)")
    unknown = set(data) - {"beta0", "betas", "times", "lambdas"}
    if unknown:
        raise InputError("material", f"unknown keys {sorted(unknown)}")
    times: Any = data.get("times", data.get("lambdas", ()))
    betas: Any = data.get("betas", ())
    try:
        return PronySeries(data["beta0"], tuple(np.atleast_1d(betas)), tuple(np.atleast_1d(times)))
    except (TypeError, ValueError) as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError("material", f"beta0, betas and times must be numbers: {exc}") from exc


@dataclass(frozen=True)
class PronyFit:
    """A fitted spectrum with its data and residual (relative, root mean square)."""

    series: PronySeries
    omega: np.ndarray
    storage: np.ndarray
    loss: np.ndarray
    rms_relative_error: float
    candidate_times: np.ndarray


def fit_prony(omega: Any, storage: Any, loss: Any, *, n_times: int | None = None,
              times: Any = None, modulus: str = "shear",
              drop_below: float = 1e-10) -> PronyFit:
    """Fit Christensen's spectrum to dynamic mechanical data by non-negative least squares.

    ``omega`` angular frequencies (rad/s; pass 2 pi f for Hz), ``storage``
    and ``loss`` the measured moduli, shear (``modulus="shear"``) or
    tensile (``"tensile"``, converted by G = E/3, incompressible).
    Candidate relaxation times are log-spaced over ``1/omega`` (one decade
    beyond each end, ``n_times`` of them, default 3 per decade), or given.
    Each equation is weighted by 1/|G*| of its data point (relative error).
    Unknowns ``beta0, beta_1..beta_N >= 0``; modes below ``drop_below``
    times the largest are dropped.
    """
    from scipy.optimize import nnls

    w = np.asarray(omega, dtype=float).ravel()
    g1 = np.asarray(storage, dtype=float).ravel()
    g2 = np.asarray(loss, dtype=float).ravel()
    if not (w.shape == g1.shape == g2.shape) or w.size < 2:
        raise InputError("omega", "omega, storage and loss need the same length >= 2")
    if np.any(w <= 0) or not np.all(np.isfinite(np.concatenate([w, g1, g2]))):
        raise InputError("omega", "frequencies must be > 0 and all data finite")
    if np.any(g1 < 0) or np.any(g2 < 0):
        raise InputError("storage", "moduli must be >= 0")
    if modulus not in ("shear", "tensile"):
        raise InputError("modulus", f"'shear' or 'tensile', got {modulus!r}")
    if modulus == "tensile":
        g1, g2 = g1 / 3.0, g2 / 3.0
    if times is None:
        lo, hi = np.log10(1 / w.max()) - 1, np.log10(1 / w.min()) + 1
        n = n_times or max(2, int(round(3 * (hi - lo))) + 1)
        lam = np.logspace(lo, hi, n)
    else:
        lam = np.sort(np.asarray(times, dtype=float).ravel())
        if np.any(lam <= 0):
            raise InputError("times", "candidate relaxation times must be > 0")
    x = w[:, None] * lam[None, :]
    A = np.block([[np.ones((w.size, 1)), 0.5 * x**2 / (1 + x**2)],
                  [np.zeros((w.size, 1)), 0.5 * x / (1 + x**2)]])
    b = np.concatenate([g1, g2])
    weight = 1.0 / np.maximum(np.hypot(g1, g2), np.finfo(float).tiny)
    W = np.concatenate([weight, weight])
    coef, _ = nnls(A * W[:, None], b * W, maxiter=50 * A.shape[1])
    resid = (A @ coef - b) * W
    keep = coef[1:] > drop_below * max(coef.max(), np.finfo(float).tiny)
    series = PronySeries(coef[0], tuple(coef[1:][keep]), tuple(lam[keep]))
    return PronyFit(series, w, g1, g2, float(np.sqrt(np.mean(resid**2))), lam)


def shore_a_to_modulus(shore_a: Any) -> np.ndarray:
    """Young's modulus [MPa] from Shore A hardness S by Gent's relation.

    ``E = 0.0981 (56 + 7.62336 S) / (0.137505 (254 - 2.54 S))``

    Source: A. N. Gent, "On the relation between indentation hardness and
    Young's modulus", Trans. Inst. Rubber Ind. 34 (1958) 46-57 (derived from
    the linear-elastic indentation of the durometer's truncated cone under
    its spring force). Validity: an approximate, small-strain relation for
    rubbers of about 40 to 90 Shore A (Gent found it fits well above about
    40; it overestimates the stiffness of softer rubbers and diverges at
    S = 100). Inputs outside 0 < S < 100 are rejected; expect tens of per
    cent error even inside the range. The shear modulus of an
    incompressible rubber is ``E / 3``.
    """
    s = np.asarray(shore_a, dtype=float)
    if np.any(~np.isfinite(s)) or np.any(s <= 0) or np.any(s >= 100):
        raise InputError("shore_a", f"Gent's relation needs 0 < S < 100, got {shore_a}")
    return 0.0981 * (56 + 7.62336 * s) / (0.137505 * (254 - 2.54 * s))


def plot_spectrum(fit: PronyFit | PronySeries, ax: Any = None, path: str | Path | None = None
                  ) -> Any:
    """Plot the spectrum (beta_k/2 against lambda_k) and, for a fit, G', G'' against data.

    matplotlib is imported here only. Returns the figure; saves it to ``path``.
    """
    import matplotlib

    if path is not None and ax is None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    series = fit.series if isinstance(fit, PronyFit) else fit
    if ax is None:
        fig, axes = plt.subplots(1, 2, figsize=(9, 3.5))
    else:
        axes = np.atleast_1d(ax)
        fig = axes[0].figure
    lam = np.asarray(series.times)
    finite = np.isfinite(lam) & (lam > 0)
    axes[0].stem(lam[finite], 0.5 * np.asarray(series.betas)[finite])
    axes[0].axhline(series.beta0, ls="--", lw=1, label=r"$\beta_0$ (relaxed)")
    axes[0].set_xscale("log")
    axes[0].set_xlabel(r"relaxation time $\lambda_k$")
    axes[0].set_ylabel(r"$\beta_k/2$")
    axes[0].legend()
    if len(axes) > 1:
        if isinstance(fit, PronyFit):
            w = np.logspace(np.log10(fit.omega.min()) - 0.5, np.log10(fit.omega.max()) + 0.5, 200)
            axes[1].loglog(fit.omega, fit.storage, "o", label="G' data")
            axes[1].loglog(fit.omega, fit.loss, "s", label="G'' data")
        else:
            lo = np.log10(lam[finite].min()) if finite.any() else 0.0
            hi = np.log10(lam[finite].max()) if finite.any() else 0.0
            w = np.logspace(-hi - 1, -lo + 1, 200)
        g1, g2 = series.dynamic_moduli(w)
        axes[1].loglog(w, g1, label="G' fit")
        axes[1].loglog(w, np.maximum(g2, 1e-300), label="G'' fit")
        axes[1].set_xlabel(r"$\omega$")
        axes[1].legend()
    fig.tight_layout()
    if path is not None:
        fig.savefig(path)
    return fig
