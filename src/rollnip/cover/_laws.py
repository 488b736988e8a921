r"""Cover laws: the constitutive law of the rolling cover as pure functions (pluggable).

A :class:`CoverLaw` tells :class:`rollnip.cover.RollingCoverProblem` how the rubber
responds. Like felupe's material models it is a pair of pure, JAX-traceable
functions of arrays with any leading axes, evaluated at the Gauss points:
*strain and history in, stress and new history out*::

    P, H1 = law.evaluate(F0, H0, F1, dt, params)    # = stress(F1, update(F0, H0, F1, dt))
    H1    = law.update(F0, H0, F1, dt, params)      # history a time dt after (F0, H0)
    P     = law.stress(F, H, params)                # first Piola extra stress
    Pzz   = law.stress_zz(F, H, params)             # its out-of-plane component (F_zz = 1)

* ``F (..., 2, 2)`` is the plane-strain deformation gradient ``Fh = I + grad_X u``
  in the material's local reference basis ``(e_t, e_R)`` (``Fh Q``, see
  docs/cover.md): the law sees the material's own frame, so a history is what the
  material point carried in from upstream. For an isotropic elastic law the frame
  does not matter.
* ``H (..., K, 3)``: ``K = law.n_modes`` symmetric history tensors per point, local
  components ``(tt, tR, RR)`` (strain-like, reference configuration); ``K = 0``
  for a hyperelastic law. At the entry line ``F0 = I``, ``H0 = 0`` (relaxed,
  undeformed rubber).
* ``P``: the first Piola *extra* stress ``(..., 2, 2)`` in the same basis; the
  solver adds the incompressibility term: ``P_total = P Q^T - pi cof(Fh)`` (the
  Cauchy stress is ``P_total Fh^T / det Fh``; ``sigma_zz = Pzz / det Fh - pi``).
* ``params``: the law's constants as a dict of arrays (:meth:`CoverLaw.params`),
  arguments of the compiled kernels, so a new value of a constant does not
  recompile anything.

The solver builds one element kernel per law *class* from these functions and
differentiates it with ``jax.jacfwd`` (the general path). A law may also have a
hand-written element Jacobian (the fast path): :class:`Christensen` has one
(``rollnip.cover._rolling``), checked against ``jacfwd`` in the tests.

**Units.** Each law has a stress scale (:attr:`CoverLaw.stress_scale`): the unit
its moduli are measured in inside the solver, and the modulus in the elasticity
number ``Es = mu V / (G_scale R)``. The solver takes a law in its own scale
(:meth:`CoverLaw.dimensionless`, ``stress_scale == 1``):

=================  ===========================  =====================================
law                G_scale                      small-strain shear modulus / G_scale
=================  ===========================  =====================================
Christensen        ``beta0 + sum beta_k``       ``1 - ratio/2`` (De -> inf), ``beta0``
NeoHookean         ``mu``                       1
MooneyRivlin       ``2 (c10 + c01)``            1
=================  ===========================  =====================================

So ``NeoHookean(mu)`` and ``MooneyRivlin(c10, c01)`` at the same ``Es`` are the same
cover as Christensen's law at ratio 0 (neo-Hookean, modulus ``beta0``).

Example (a neo-Hookean law evaluated at a simple shear):

>>> import numpy as np
>>> law = NeoHookean(2.0)
>>> F = np.array([[1.0, 0.1], [0.0, 1.0]])
>>> np.asarray(law.stress(F, np.zeros((0, 3)), law.params())).round(3).tolist()
[[2.0, 0.2], [0.0, 2.0]]
>>> law.stress_scale, law.dimensionless().mu
(2.0, 1.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from .._errors import InputError
from ..materials import PronySeries
from . import _jax  # noqa: F401  (float64 before any array is made)
from ._christensen import cofactor, green_strain, history_coefficients

Array = Any

__all__ = ["LAWS", "Christensen", "CoverLaw", "HyperelasticLaw", "MooneyRivlin", "NeoHookean",
           "as_law", "law_from_name", "sym3", "mat3"]


def sym3(T: Array) -> Array:
    """Components ``(11, 12, 22)`` ``(..., 3)`` of symmetric ``T (..., 2, 2)``."""
    return jnp.stack([T[..., 0, 0], T[..., 0, 1], T[..., 1, 1]], -1)


def mat3(v: Array) -> Array:
    """Symmetric ``(..., 2, 2)`` from components ``(11, 12, 22)`` ``(..., 3)``."""
    return jnp.stack([jnp.stack([v[..., 0], v[..., 1]], -1),
                      jnp.stack([v[..., 1], v[..., 2]], -1)], -2)


def _det2(F: Array) -> Array:
    return F[..., 0, 0] * F[..., 1, 1] - F[..., 0, 1] * F[..., 1, 0]


class CoverLaw:
    """Base class of the cover's constitutive laws (module docstring: the contract).

    Subclasses define the class-level pure functions :meth:`stress`,
    :meth:`stress_zz` and (with history) :meth:`update`, and the instance data
    :meth:`params`, :attr:`n_modes`, :attr:`stress_scale`, :meth:`dimensionless`.
    The functions must not depend on the instance: the solver compiles one kernel
    per class and passes :meth:`params` to it.
    """

    #: short name (CLI, summaries)
    name: ClassVar[str] = "law"
    #: the history update is diagonal in mode and component (a sparser Jacobian)
    diagonal_history: ClassVar[bool] = False

    # ------------------------------------------------------------ instance data
    @property
    def n_modes(self) -> int:
        """Number ``K`` of history tensors per Gauss point (0: no history)."""
        return 0

    @property
    def stress_scale(self) -> float:
        """``G_scale``: the unit of this law's moduli in the solver (module docstring)."""
        raise NotImplementedError

    @property
    def relaxes(self) -> bool:
        """True if the law has a finite relaxation time (a viscoelastic cover)."""
        return False

    def params(self) -> dict[str, np.ndarray]:
        """The constants handed to the pure functions (arrays; JAX arguments)."""
        raise NotImplementedError

    def dimensionless(self) -> CoverLaw:
        """The same law with its moduli divided by :attr:`stress_scale`."""
        raise NotImplementedError

    def describe(self) -> dict[str, Any]:
        """Strict-JSON description: ``{"name": ..., constants}``."""
        return {"name": self.name}

    def unloaded_pressure(self) -> float:
        """``pi`` of the unloaded state (``F = I``, ``H = 0``): zero Cauchy stress there."""
        P = self.stress(jnp.eye(2), jnp.zeros((self.n_modes, 3)), self.params())
        return float(np.asarray(P)[0, 0])

    # ------------------------------------------------------------ pure functions
    @staticmethod
    def stress(F: Array, H: Array, params: Any) -> Array:
        """First Piola extra stress ``(..., 2, 2)`` at ``F (..., 2, 2)``, ``H (..., K, 3)``."""
        raise NotImplementedError

    @staticmethod
    def stress_zz(F: Array, H: Array, params: Any) -> Array:
        """Out-of-plane first Piola extra stress ``(...)`` (plane strain, ``F_zz = 1``)."""
        raise NotImplementedError

    @staticmethod
    def update(F0: Array, H0: Array, F1: Array, dt: Array, params: Any) -> Array:
        """History ``H1 (..., K, 3)`` a time ``dt (...)`` after the state ``(F0, H0)``,
        at deformation ``F1`` (default: no history, ``H1 = H0``)."""
        return H0

    @classmethod
    def evaluate(cls, F0: Array, H0: Array, F1: Array, dt: Array, params: Any
                 ) -> tuple[Array, Array]:
        """Strain and history in, stress and new history out: ``(P(F1, H1), H1)``."""
        H1 = cls.update(F0, H0, F1, dt, params)
        return cls.stress(F1, H1, params), H1


# --------------------------------------------------------------------------- Christensen


@dataclass(frozen=True)
class Christensen(CoverLaw):
    """Christensen's law with a Prony series (docs/physics.md, section 3.3).

    ``S = beta0 I + sum_k beta_k (E - H_k)``, ``P = F S``, ``E = (F^T F - I) / 2``,
    and each history obeys ``De_k dH_k/dt + H_k = E``, advanced by the exact
    exponential update ``H1 = a H0 + (w - a) E0 + (1 - w) E1``
    (:func:`rollnip.cover.history_coefficients`). ``series`` is a
    :class:`PronySeries` (times as Deborah numbers in the solver). Stress scale
    ``beta0 + sum beta_k``. The solver uses the hand-written element Jacobian for
    this law (its fast path; ``jacfwd`` of the same residual is the reference).

    >>> law = Christensen(PronySeries.from_ratio(0.3, 1e-2))
    >>> law.n_modes, law.stress_scale, law.unloaded_pressure()
    (1, 1.0, 0.7)
    """

    series: PronySeries
    name: ClassVar[str] = "christensen"
    diagonal_history: ClassVar[bool] = True

    def __post_init__(self) -> None:
        if not isinstance(self.series, PronySeries):
            raise InputError("law", "Christensen's law needs a PronySeries")

    @property
    def n_modes(self) -> int:
        return self.series.n_modes

    @property
    def stress_scale(self) -> float:
        return self.series.total

    @property
    def relaxes(self) -> bool:
        return any(math.isfinite(t) for t in self.series.times)

    def params(self) -> dict[str, np.ndarray]:
        m = self.series
        return {"beta0": np.asarray(m.beta0, dtype=float),
                "betas": np.asarray(m.betas, dtype=float).reshape(-1),
                "lams": np.asarray(m.times, dtype=float).reshape(-1)}

    def dimensionless(self) -> Christensen:
        s = self.series.total
        if s == 1.0:
            return self
        m = self.series
        return Christensen(PronySeries(m.beta0 / s, tuple(b / s for b in m.betas), m.times))

    def unloaded_pressure(self) -> float:
        return self.series.beta0

    @staticmethod
    def stress(F: Array, H: Array, params: Any) -> Array:
        S = params["beta0"] * jnp.eye(2) + jnp.einsum(
            "k,...kij->...ij", params["betas"], green_strain(F)[..., None, :, :] - mat3(H))
        return F @ S

    @staticmethod
    def stress_zz(F: Array, H: Array, params: Any) -> Array:
        return params["beta0"] * jnp.ones(F.shape[:-2])  # E_zz = H_zz = 0

    @staticmethod
    def update(F0: Array, H0: Array, F1: Array, dt: Array, params: Any) -> Array:
        a, b, c = history_coefficients(jnp.asarray(dt)[..., None], params["lams"])  # (..., K)
        E0, E1 = sym3(green_strain(F0)), sym3(green_strain(F1))
        return (a[..., None] * H0 + b[..., None] * E0[..., None, :]
                + c[..., None] * E1[..., None, :])


# --------------------------------------------------------------------------- hyperelastic


def _plane_strain_3x3(F: Array) -> Array:
    out = jnp.zeros(F.shape[:-2] + (3, 3), dtype=jnp.result_type(F, float))
    return out.at[..., :2, :2].set(F).at[..., 2, 2].set(1.0)


class HyperelasticLaw(CoverLaw):
    """An incompressible hyperelastic law from its strain energy ``W(F)`` (no history).

    Subclasses give :meth:`energy` of the 3x3 deformation gradient (plane strain:
    ``F_zz = 1``); :meth:`stress` and :meth:`stress_zz` are ``dW/dF`` by JAX
    (``grad`` of the summed energy, so ``energy`` must be elementwise over the
    leading axes). Subclasses may override them with closed forms (checked
    against the energy in the tests). Any purely volumetric part of ``W`` (a
    function of ``det F`` alone) is a pressure in the continuum; with the
    discrete incompressibility (``det F = 1`` in the mean per element) it acts
    as a weak penalty on the pointwise ``det F - 1`` (docs/cover.md).
    """

    @staticmethod
    def energy(F3: Array, params: Any) -> Array:
        """Strain energy density ``(...)`` per reference volume at ``F3 (..., 3, 3)``."""
        raise NotImplementedError

    @classmethod
    def _piola3(cls, F: Array, params: Any) -> Array:
        return jax.grad(lambda f: jnp.sum(cls.energy(f, params)))(_plane_strain_3x3(F))

    @classmethod
    def stress(cls, F: Array, H: Array, params: Any) -> Array:
        return cls._piola3(F, params)[..., :2, :2]

    @classmethod
    def stress_zz(cls, F: Array, H: Array, params: Any) -> Array:
        return cls._piola3(F, params)[..., 2, 2]


def _positive(name: str, value: float) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise InputError(name, f"must be finite and > 0, got {value}")
    return v


@dataclass(frozen=True)
class NeoHookean(HyperelasticLaw):
    """Incompressible neo-Hookean ``W = mu/2 (I1 - 3)``: ``P = mu F``, ``sigma = -pi I + mu B``.

    Stress scale ``mu`` (its shear modulus). The same discrete equations as
    ``Christensen(PronySeries(mu))`` (no modes).
    """

    mu: float
    name: ClassVar[str] = "neo-hookean"

    def __post_init__(self) -> None:
        object.__setattr__(self, "mu", _positive("mu", self.mu))

    @property
    def stress_scale(self) -> float:
        return self.mu

    def params(self) -> dict[str, np.ndarray]:
        return {"mu": np.asarray(self.mu, dtype=float)}

    def dimensionless(self) -> NeoHookean:
        return self if self.mu == 1.0 else NeoHookean(1.0)

    def describe(self) -> dict[str, Any]:
        return {"name": self.name, "mu": self.mu}

    def unloaded_pressure(self) -> float:
        return self.mu

    @staticmethod
    def energy(F3: Array, params: Any) -> Array:
        return 0.5 * params["mu"] * (jnp.sum(F3 * F3, axis=(-1, -2)) - 3.0)

    @classmethod
    def stress(cls, F: Array, H: Array, params: Any) -> Array:
        return params["mu"] * F

    @classmethod
    def stress_zz(cls, F: Array, H: Array, params: Any) -> Array:
        return params["mu"] * jnp.ones(F.shape[:-2])


@dataclass(frozen=True)
class MooneyRivlin(HyperelasticLaw):
    """Incompressible Mooney-Rivlin ``W = c10 (I1 - 3) + c01 (I2 - 3)`` (3D invariants of
    the plane-strain ``C``, ``C_zz = 1``).

    In plane strain ``I2 = I1 + det C - 1``, so ``W = (c10 + c01)(I1 - 3) + c01 (J^2 - 1)``
    and ``P = 2 (c10 + c01) F + 2 c01 J cof(F)``, ``P_zz = 2 c10 + 2 c01 tr C``: where
    ``J = 1`` this is neo-Hookean with ``mu = 2 (c10 + c01)`` and ``pi`` shifted by
    ``2 c01`` (the paper's ``sigma = -pi I + 2 c10 B - 2 c01 B^-1``). Stress scale
    ``2 (c10 + c01)``, the small-strain shear modulus. Needs ``c10 + c01 > 0``.

    >>> law = MooneyRivlin(0.3, 0.1).dimensionless()
    >>> round(law.c10, 12), round(law.c01, 12), law.stress_scale
    (0.375, 0.125, 1.0)
    """

    c10: float
    c01: float
    name: ClassVar[str] = "mooney-rivlin"

    def __post_init__(self) -> None:
        c10, c01 = float(self.c10), float(self.c01)
        if not (math.isfinite(c10) and math.isfinite(c01)):
            raise InputError("c10", f"Mooney-Rivlin constants must be finite, got "
                                    f"c10 = {self.c10}, c01 = {self.c01}")
        if not c10 + c01 > 0.0:
            raise InputError("c01", f"need c10 + c01 > 0 (the shear modulus is 2 (c10 + c01)),"
                                    f" got c10 = {c10}, c01 = {c01}")
        object.__setattr__(self, "c10", c10)
        object.__setattr__(self, "c01", c01)

    @property
    def stress_scale(self) -> float:
        return 2.0 * (self.c10 + self.c01)

    def params(self) -> dict[str, np.ndarray]:
        return {"c10": np.asarray(self.c10, dtype=float), "c01": np.asarray(self.c01, dtype=float)}

    def dimensionless(self) -> MooneyRivlin:
        s = self.stress_scale
        if s == 1.0:
            return self
        c10 = self.c10 / s
        return MooneyRivlin(c10, 0.5 - c10)  # c10 + c01 = 1/2 to round-off

    def describe(self) -> dict[str, Any]:
        return {"name": self.name, "c10": self.c10, "c01": self.c01}

    def unloaded_pressure(self) -> float:
        return 2.0 * self.c10 + 4.0 * self.c01

    @staticmethod
    def energy(F3: Array, params: Any) -> Array:
        C = jnp.swapaxes(F3, -1, -2) @ F3
        i1 = jnp.trace(C, axis1=-2, axis2=-1)
        i2 = 0.5 * (i1 * i1 - jnp.sum(C * C, axis=(-1, -2)))
        return params["c10"] * (i1 - 3.0) + params["c01"] * (i2 - 3.0)

    @classmethod
    def stress(cls, F: Array, H: Array, params: Any) -> Array:
        c10, c01 = params["c10"], params["c01"]
        return 2.0 * (c10 + c01) * F + (2.0 * c01 * _det2(F))[..., None, None] * cofactor(F)

    @classmethod
    def stress_zz(cls, F: Array, H: Array, params: Any) -> Array:
        return 2.0 * params["c10"] + 2.0 * params["c01"] * jnp.sum(F * F, axis=(-1, -2))


def as_law(law: Any) -> CoverLaw:
    """A :class:`CoverLaw` from a law or a :class:`PronySeries` (Christensen's law).

    Raises :class:`InputError` naming ``law`` for anything else.
    """
    if isinstance(law, CoverLaw):
        return law
    if isinstance(law, PronySeries):
        return Christensen(law)
    raise InputError("law", f"expected a CoverLaw (Christensen, NeoHookean, MooneyRivlin, ...) "
                            f"or a PronySeries, got {type(law).__name__}")


#: the laws by name (CLI and case files): ``law_from_name(name, **constants)``
LAWS: dict[str, type[CoverLaw]] = {"christensen": Christensen, "neo-hookean": NeoHookean,
                                   "mooney-rivlin": MooneyRivlin}


def law_from_name(name: str, **constants: Any) -> CoverLaw:
    """The law called ``name`` (:data:`LAWS`) with its constants as keywords.

    ``christensen`` takes ``series`` (a :class:`PronySeries`), ``neo-hookean`` ``mu``
    (default 1: in its own scale only the law matters), ``mooney-rivlin`` ``c10`` and
    ``c01``. Raises :class:`InputError` naming ``law`` for an unknown name or
    constant, and the constant for a bad value.

    >>> law_from_name("mooney-rivlin", c10=0.3, c01=0.1)
    MooneyRivlin(c10=0.3, c01=0.1)
    >>> law_from_name("neo-hookean")
    NeoHookean(mu=1.0)
    """
    cls = LAWS.get(name)
    if cls is None:
        raise InputError("law", f"unknown cover law {name!r}; choose one of {', '.join(LAWS)}")
    if cls is NeoHookean:
        constants = {"mu": 1.0, **constants}
    try:
        return cls(**constants)
    except TypeError as exc:
        raise InputError("law", f"{name}: {exc}") from exc
