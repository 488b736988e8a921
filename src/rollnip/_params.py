"""Dimensionless groups of a forward-roll nip, and their dimensional origin.

Scales (docs/physics.md, section 1): length R = R_B (radius of the covered roll B),
velocity V = V_B, liquid stress mu V / R. The groups:

=============  =====================================================
``h0``         H0/R; the undeformed surfaces are 2 H0 apart (H0 < 0: interference)
``es``         elasticity number, Es = mu V / (stiffness R) for the 2D cover
               (stiffness beta0 + beta1); for the ``spring`` and ``sls`` covers
               Es = mu V / ((K0 + K1) R^2), K per unit area; for ``thin-layer``
               Es_G = mu V / (G R), G the layer's shear modulus
``ratio``      beta1/(beta0 + beta1) (or K1/(K0 + K1)): share of the stiffness that relaxes
``de``         Deborah number lambda V / R (``inf``: elastic cover)
``thickness``  cover thickness L/R
``speed_ratio``  S = V_A / V_B (forward mode, S >= 0)
``re``         Reynolds number rho V R / mu (used by the 2D model only)
``radius_ratio``  R_A / R_B
``extent``     the synthetic inlet and outlet sit at x = -extent R and +extent R
``ca``         capillary number mu V / sigma of the film-splitting meniscus (``inf``: no
               surface tension; used by the 2D model's film-split outlet)
=============  =====================================================
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

from ._errors import InputError

GROUP_NAMES = ("h0", "es", "ratio", "de", "thickness", "speed_ratio", "re", "radius_ratio",
               "extent", "ca")

#: Es above this is a liquid-soft cover: under mu V/R, the smallest pressure scale of any
#: nip, a spring cover would deflect by Es R >= R (more than any cover is thick) and a
#: rubber cover strain by Es >= 100%. Measured: the largest Es that solves is 1e-3
#: (spring and sls, L/R = 0.05) and 0.01 (2D elastic, coarse mesh); the spring and sls
#: covers reach Es ~ 300 only for covers half as thick as the roll, where the film is as
#: thick as the cover (far outside a thin film)
ES_MAX = 1.0
#: S above this: the covered roll B, whose speed V_B is the velocity scale, is nearly at
#: rest. Measured: rigid rolls solve to S = 1e100, but the sls base case no longer starts
#: at S = 1e6 (and is pushed onto its core from S = 10)
SPEED_RATIO_MAX = 1e4


def _finite(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(name, f"must be a number, got {value!r}") from None
    if math.isnan(v):
        raise InputError(name, "must be a number, got NaN")
    return v


@dataclass(frozen=True)
class NipParameters:
    """The dimensionless groups of one nip (validated at construction).

    Defaults are the reference paper's base case.
    """

    h0: float = -2e-3
    es: float = 1e-4
    ratio: float = 0.3
    de: float = 1e-2
    thickness: float = 0.05
    speed_ratio: float = 1.0
    re: float = 0.0
    radius_ratio: float = 1.0
    extent: float = 0.25
    ca: float = math.inf

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, _finite(f.name, getattr(self, f.name)))
        if math.isinf(self.h0) or abs(self.h0) >= 0.5:
            raise InputError("h0", f"H0/R must be a small finite number (|H0/R| < 0.5), "
                                   f"got {self.h0}")
        if not 0.0 <= self.es < math.inf:
            raise InputError("es", f"the elasticity number must be >= 0 and finite, got {self.es}")
        if self.es > ES_MAX:
            raise InputError("es", f"Es = {self.es:g} > {ES_MAX:g} is a liquid-soft cover: "
                                   f"under mu V/R, the smallest pressure of any nip, it would "
                                   f"deflect by Es R (spring, sls) or strain by Es (rubber), "
                                   f"more than any cover is thick; the largest Es measured to "
                                   f"solve is 1e-3 at L/R = 0.05 (2D model: 0.01)")
        if not 0.0 <= self.ratio < 1.0:
            raise InputError("ratio", f"beta1/(beta0+beta1) must be in [0, 1), got {self.ratio}")
        if not self.de > 0.0:
            raise InputError("de", f"the Deborah number must be > 0 (inf for an elastic cover), "
                                   f"got {self.de}")
        if not 0.0 < self.thickness < 1.0:
            raise InputError("thickness", f"L/R must be in (0, 1) (the 2D model's cover: (0, "
                                          f"0.5)), got {self.thickness}")
        if not 0.0 <= self.speed_ratio < math.inf:
            raise InputError("speed_ratio", f"S = V_A/V_B must be >= 0 (forward roll), "
                                            f"got {self.speed_ratio}")
        if self.speed_ratio > SPEED_RATIO_MAX:
            raise InputError("speed_ratio", f"S = V_A/V_B = {self.speed_ratio:g} > "
                                            f"{SPEED_RATIO_MAX:g}: the covered roll, whose "
                                            "speed V_B scales every group, is nearly at rest "
                                            "(measured: the sls base case no longer starts at "
                                            "S = 1e6)")
        if not 0.0 <= self.re < math.inf:
            raise InputError("re", f"the Reynolds number must be >= 0, got {self.re}")
        if not 0.0 < self.radius_ratio < math.inf:
            raise InputError("radius_ratio", f"R_A/R_B must be > 0, got {self.radius_ratio}")
        if not 0.0 < self.extent < min(1.0, self.radius_ratio):
            raise InputError("extent", f"X must be in (0, min(1, R_A/R_B)) = (0, "
                                       f"{min(1.0, self.radius_ratio):g}): the inlet and "
                                       f"outlet at x = -/+X R lie on both rolls, got "
                                       f"{self.extent}")
        if not self.ca > 0.0:
            raise InputError("ca", f"the capillary number mu V/sigma must be > 0 ('inf': no "
                                   f"surface tension), got {self.ca}")

    def replace(self, **changes: float) -> NipParameters:
        """A copy with some groups changed (validated again)."""
        unknown = set(changes) - set(GROUP_NAMES)
        if unknown:
            raise InputError(sorted(unknown)[0], f"is not a group; known: {', '.join(GROUP_NAMES)}")
        return replace(self, **changes)

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


#: the SI input each group comes from (for messages)
SI_SOURCE = {"h0": "gap", "es": "viscosity", "de": "relaxation_time",
             "thickness": "cover_thickness", "speed_ratio": "speed_a", "re": "density",
             "radius_ratio": "radius_a", "extent": "extent", "ratio": "ratio",
             "ca": "surface_tension"}


@dataclass(frozen=True)
class DimensionalCase:
    """A nip in SI units; :meth:`to_parameters` turns it into the groups.

    Cover stiffness, by the model that uses it:

    * ``shear_modulus`` G [Pa]: the small-strain, short-time shear modulus of the
      rubber (Christensen's beta0 + beta1/2). With ``ratio`` it gives
      beta0 + beta1 = G / (1 - ratio/2), hence Es of the 2D model, and Es_G = mu V/(G R)
      of the thin incompressible layer.
    * ``spring_stiffness`` K [Pa/m]: Winkler stiffness per unit area (K0 + K1) of the
      ``spring`` and ``sls`` covers. An incompressible bonded layer has none
      (docs/physics.md, section 3.3), so it is not derived from G.

    ``gap`` is the clearance 2 H0 between the undeformed rolls [m]; negative for an
    interference.
    """

    viscosity: float            # mu [Pa s]
    speed_b: float              # V_B [m/s], covered roll
    radius_b: float             # R_B [m], covered roll
    gap: float                  # 2 H0 [m]
    cover_thickness: float | None = None  # L [m]; rigid rolls need none
    speed_a: float | None = None     # V_A [m/s]; default V_B
    radius_a: float | None = None    # R_A [m]; default R_B
    shear_modulus: float | None = None      # G [Pa]
    shore_a: float | None = None            # Shore A hardness, instead of G (Gent 1958)
    spring_stiffness: float | None = None   # K0 + K1 [Pa/m]
    ratio: float = 0.0
    relaxation_time: float | tuple[float, ...] = math.inf  # lambda [s]; several: a spectrum
    density: float | None = None            # rho [kg/m^3]; None: inertia neglected, Re = 0
    extent: float | None = None             # inlet/outlet at -/+ extent R_B (model default)
    surface_tension: float | None = None    # sigma [N/m]; None: Ca -> inf

    def __post_init__(self) -> None:
        positive = ("viscosity", "speed_b", "radius_b", "cover_thickness", "density")
        for f in fields(self):
            v = getattr(self, f.name)
            if v is None:
                continue
            if f.name == "relaxation_time" and isinstance(v, (list, tuple)):
                times = tuple(_finite(f.name, t) for t in v)
                if not times or any(not t > 0.0 for t in times):
                    raise InputError(f.name, f"every relaxation time must be > 0, got {v}")
                object.__setattr__(self, f.name, times[0] if len(times) == 1 else times)
                continue
            v = _finite(f.name, v)
            object.__setattr__(self, f.name, v)
            if f.name in positive + ("relaxation_time",) and not v > 0.0:
                raise InputError(f.name, f"must be > 0, got {v}")
        for name in ("speed_a", "radius_a", "shear_modulus", "spring_stiffness", "extent",
                     "surface_tension"):
            v = getattr(self, name)
            if v is not None and not v > 0.0:
                raise InputError(name, f"must be > 0, got {v}")
        if self.shore_a is not None and not 0.0 < self.shore_a < 100.0:
            raise InputError("shore_a", f"a Shore A hardness is in (0, 100), got {self.shore_a}")
        if self.shore_a is not None and self.shear_modulus is not None:
            raise InputError("shore_a", "give shear_modulus or shore_a, not both")
        if not 0.0 <= self.ratio < 1.0:
            raise InputError("ratio", f"beta1/(beta0+beta1) must be in [0, 1), got {self.ratio}")
        if self.cover_thickness is not None and self.cover_thickness >= self.radius_b:
            raise InputError("cover_thickness", "must be smaller than the roll radius radius_b")

    @property
    def modulus(self) -> float | None:
        """The small-strain shear modulus G [Pa]: given, or from the Shore A hardness by
        Gent's relation (G = E/3 for an incompressible rubber)."""
        if self.shore_a is not None:
            from .materials import shore_a_to_modulus

            return float(shore_a_to_modulus(self.shore_a)) * 1e6 / 3.0
        return self.shear_modulus

    @property
    def speed_a_value(self) -> float:
        return self.speed_a if self.speed_a is not None else self.speed_b

    def to_parameters(self, cover: str = "christensen") -> NipParameters:
        """The groups for a cover model: ``christensen`` (2D), ``thin-layer``,
        ``spring``, ``sls`` or ``rigid``."""
        mu, v, r = self.viscosity, self.speed_b, self.radius_b
        # (the 2D model's elastic and viscoelastic covers both come here as christensen)
        named = "2D model's rubber" if cover == "christensen" else cover
        if self.cover_thickness is None and cover != "rigid":
            raise InputError("cover_thickness", f"the {named} cover needs its thickness L "
                                                "[m] (only rigid rolls do without)")
        if cover == "rigid":
            es = 0.0
        elif cover in ("spring", "sls"):
            if self.spring_stiffness is None:
                raise InputError("spring_stiffness",
                                 f"the {cover} cover needs a Winkler stiffness per unit area "
                                 "K [Pa/m]; an incompressible rubber layer has none, so it is "
                                 "not derived from the shear modulus (or use cover thin-layer)")
            es = mu * v / (self.spring_stiffness * r * r)
        elif cover in ("thin-layer", "christensen", "elastic", "viscoelastic"):
            g = self.modulus
            if g is None:
                raise InputError("shear_modulus", f"the {named} cover needs the rubber's "
                                                  "shear modulus G [Pa] (or shore_a)")
            stiffness = g if cover == "thin-layer" else g / (1.0 - self.ratio / 2.0)
            es = mu * v / (stiffness * r)
        else:
            raise InputError("cover", f"unknown cover {cover!r}")
        times = self.relaxation_times
        groups = {
            "h0": self.gap / 2.0 / r,
            "es": es,
            "ratio": self.ratio,
            "de": times[0] * v / r if len(times) == 1 else 1.0,
            # rigid rolls: no cover, the groups' default thickness (unused)
            "thickness": (NipParameters.thickness if self.cover_thickness is None
                          else self.cover_thickness / r),
            "speed_ratio": (self.speed_a if self.speed_a is not None else v) / v,
            "re": 0.0 if self.density is None else self.density * v * r / mu,
            "radius_ratio": (self.radius_a if self.radius_a is not None else r) / r,
            "extent": 0.25 if self.extent is None else self.extent,
            "ca": math.inf if self.surface_tension is None else mu * v / self.surface_tension,
        }
        # 14 significant digits: 0.005 m / 0.1 m is L/R = 0.05, not 0.049999999999999996
        tidy = {k: float(f"{g:.14g}") for k, g in groups.items()}
        try:
            return NipParameters(**tidy)
        except InputError as exc:  # name the SI input the group came from
            source = SI_SOURCE.get(exc.parameter, exc.parameter)
            raise InputError(f"dimensional.{source}", f"gives {exc}") from None

    @property
    def relaxation_times(self) -> tuple[float, ...]:
        t = self.relaxation_time
        return tuple(t) if isinstance(t, tuple) else (float(t),)

    def to_groups(self, cover: str) -> tuple[dict[str, float], Any]:
        """The groups for a cover kind (:meth:`to_parameters`; ``extent`` left out when
        not given, so the model's default applies) and, for several relaxation times,
        the dimensionless spectrum (``ratio`` split equally over the modes)."""
        groups = self.to_parameters(cover).as_dict()
        if self.extent is None:
            del groups["extent"]
        times = self.relaxation_times
        if len(times) == 1:
            return groups, None
        from .materials import PronySeries

        v, r = self.speed_b, self.radius_b
        return groups, PronySeries.from_ratio(self.ratio, tuple(t * v / r for t in times))

    def flow_rate(self, q_star: float) -> float:
        """Volume flow per unit width Q [m^2/s] from q* = Q / (2 V R)."""
        return 2.0 * q_star * self.speed_b * self.radius_b

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)
