r"""Rigid rolls with a free film-splitting meniscus: steady Navier-Stokes, 2D FEM.

Downstream of a forward roll coater's nip the liquid leaves at a free surface that
splits it into two films, one carried away on each roll. The domain is bounded by the
inlet plane ``x = -X`` (ambient pressure, traction free, as the submerged model), roll
A (centre ``(0, 1 + H0)``, surface speed ``S``), roll B (centre ``(0, -1 - H0)``, speed
1), the free surface from film A to film B, and the films' outflow planes, radial lines
of each roll a film length downstream, where the film turns with its roll (rigid
rotation). Dimensionless as :mod:`._navier_stokes` (lengths R, velocity V_B, stress mu
V_B / R); the capillary number is ``Ca = mu V_B / sigma``.

On the free surface Gamma the liquid's traction balances surface tension (ambient
pressure 0, no shear)::

    T n = (1/Ca) dt/ds,                        (normal-stress balance, t the unit tangent)
    v . n = 0,                                 (kinematic condition: a steady surface)

and in the momentum weak form the traction term is integrated by parts along Gamma, so
no curvature is ever formed::

    - int_Gamma (T n) . w ds = (1/Ca) int_Gamma t . dw/ds ds = (1/Ca) int (dx/dxi) .
      (dw/dxi) / |dx/dxi| dxi

(the end terms vanish: the velocity is prescribed at both ends of Gamma). The
kinematic condition is weighted by the free surface's Q2 basis, ``int N_a v . n ds =
int N_a v . rot(dx/dxi) dxi``, one row per surface node; it is polynomial, so 3-point
Gauss integrates it exactly and the rows sum to the discrete flux through Gamma.

Mesh (:func:`film_split_mesh`): two structured Q2 blocks.

* The *nip block* runs from the inlet to a cut ``x = x_c`` upstream of the meniscus, on
  vertical spines from roll B to roll A (as the submerged gap, fixed for rigid rolls).
* The *meniscus block* wraps the air finger: its base path runs along roll A from
  film A's outflow back to the cut, down the cut (sharing the nip block's nodes) and
  along roll B to film B's outflow; from every base node ``b_k`` a spine of fixed
  direction ``d_k`` reaches the free surface at ``b_k + h_k d_k``. The spine lengths
  ``h_k`` are unknowns (the spine method of Kistler & Scriven), the block's nodes sit at
  fixed fractions of them, so the nodes are linear in ``h`` and the shape derivatives of
  every element residual are exact (forward-mode JVPs along each spine). The spines of
  the cut and of the rolls up to the focus's station aim at a focus behind the meniscus
  tip; further along the rolls they turn to the rolls' normals within a gap, so at the
  outflow planes they are radial.

Unknowns ``y = [v (nodes, 2) | p (elements, 3) | h (spines)]``; rows: momentum for the
free velocities, ``v - g`` on the rolls and on the outflow planes (``g`` the rigid
rotation of the roll at the node's current position, so it depends on ``h`` there),
continuity per element, the kinematic condition per surface node. One Newton system,
the exact Jacobian (checked against central differences in the tests).

Mass balance is discrete-exact: the P1-disc continuity rows hold ``int div v = 0`` on
every element, the rolls' edges carry no flux (rigid rotation on the isoparametric
circle), the kinematic rows sum to the surface flux, and the rigid rotation on a radial
outflow line carries ``V t (1 + t/2)`` for a film of thickness ``t``. So ``Q = S
film_a + film_b`` to solver precision, with the films' flux thicknesses ``film = t (1 +
t / 2)`` (lengths in R).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import scipy.sparse as sp

from .._errors import ConvergenceError, InputError
from ..numerics.linear import vector_norm
from ..numerics.newton import NewtonOptions, NewtonResult, holding, newton
from . import _jax  # noqa: F401
from ._assembly import build_scatter
from ._compiled import cached_jit
from ._element import Q2, gauss_legendre, lagrange_1d
from ._mesh import nip_stations, roll_a_surface, roll_b_surface
from ._navier_stokes import _VOLUME

__all__ = ["FILM_SPLIT_MESHES", "FilmSplitMesh", "FilmSplitProblem", "FilmSplitResult",
           "Meniscus", "film_split_mesh", "solve_film_split_fem"]

#: named meshes: (nip block elements along x, across the gap, along each film, along
#: the meniscus block's spines)
FILM_SPLIT_MESHES: dict[str, tuple[int, int, int, int]] = {
    "coarse": (20, 3, 10, 3), "default": (40, 4, 20, 6), "fine": (80, 8, 40, 12)}
#: the films' length along their rolls (15 gaps at the meniscus) at most this (in R),
#: unless the spines' focus and their turn to the normals need more; the focus at most
#: FOCUS_MAX (in R) behind the tip
FILM_LENGTH_MAX, FOCUS_MAX = 0.5, 0.3
#: where the film split was measured to solve (S = 1, extent 0.45, default mesh; the
#: failures say so, docs/fem.md has the grid)
MEASURED_RANGE = ("measured to solve: H0/R = 1e-3 to 3e-3 for Ca = 0.01-100, 3e-4 and 1e-2 "
                  "for Ca >= 0.1, 1e-4 for Ca = 1-10 only")
#: the smallest H0/R the nip block's grading follows
NIP_H0_MIN = 1e-4
#: the mesh of the start (:func:`start_guess`)
START_MESH = (24, 3, 12, 3)
#: a mesh is rebuilt around its solution until the films and the tip move by less than
#: this (relative): measured, the changes fall 4e-3, 2e-5, 1e-6 over three rebuilds (then
#: stay at 1e-7-2e-6), and the result reached from a start at another gap is the same to
#: 1e-8 in x_meniscus and 4e-10 in q*
REMESH_TOL = 1e-5
#: the film split's Newton: chord steps on the last factorisation while each cuts the
#: residual tenfold, their residuals without the Jacobian's kernels (docs/fem.md)
FILM_SPLIT_NEWTON = NewtonOptions(chord=True)


# ----------------------------------------------------------------------------- mesh
@dataclass(frozen=True)
class Meniscus:
    """A meniscus to build a mesh around: the tip's ``x``, the films' thicknesses ``t_a``,
    ``t_b`` (in R) and, from a solution, its free surface ``surface (n, 2)`` from film A's
    outflow to film B's (None: the films' surfaces joined by a half circle at the tip), and
    the Ca of that solution."""

    x_tip: float
    t_a: float
    t_b: float
    surface: np.ndarray | None = field(default=None, repr=False)
    #: the capillary number it was computed at (None: a guess)
    ca: float | None = None


def _roll_point(phi: np.ndarray, centre: tuple[float, float], sign: float,
                radius: float = 1.0) -> np.ndarray:
    """Points ``(n, 2)`` at ``radius`` from a roll's centre, at the angle ``phi`` from the
    nip line (``sign`` -1: roll A, the nip below its centre; +1: roll B, above it)."""
    return np.column_stack([centre[0] + radius * np.sin(phi),
                            centre[1] + sign * radius * np.cos(phi)])


@dataclass(frozen=True)
class FilmSplitMesh:
    """The two-block mesh of the film-splitting nip (module docstring).

    Every node sits at ``base + fraction * h[spine] * direction``; the nip block's nodes
    and the base nodes have ``fraction = 0``. ``elements (ne, 9)`` in the lexicographic
    local order of :mod:`._element`; the first ``n_nip`` elements are the nip block's.
    """

    h0: float
    x_cut: float
    base: np.ndarray  # (nn, 2)
    direction: np.ndarray  # (nn, 2)
    fraction: np.ndarray  # (nn,)
    spine: np.ndarray  # (nn,) spine index (0 where fraction = 0)
    elements: np.ndarray  # (ne, 9)
    n_nip: int
    n_spines: int
    spine_base: np.ndarray  # (n_spines, 2) base point of every spine
    spine_direction: np.ndarray  # (n_spines, 2)
    wall_a: np.ndarray  # nodes on roll A (both blocks, outflow spine's base included)
    wall_b: np.ndarray
    outflow_a: np.ndarray  # nodes of film A's outflow spine (base excluded)
    outflow_b: np.ndarray
    surface_elements: np.ndarray  # meniscus-block elements with an edge on the surface
    surface_nodes: np.ndarray  # (n_spines,) the free-surface node of every spine
    inlet_nodes: np.ndarray
    roll_a_path: np.ndarray  # roll A's nodes ordered from the inlet to film A's outflow
    path_elements: tuple[int, int, int]  # meniscus block: elements along film A, cut, film B
    n_radial: int

    @property
    def n_nodes(self) -> int:
        return int(self.base.shape[0])

    @property
    def counts(self) -> tuple[int, int, int, int]:
        """``(n_x, n_y, n_film, n_r)`` of :func:`film_split_mesh`."""
        n_f, n_y, _ = self.path_elements
        return self.n_nip // n_y, n_y, n_f, self.n_radial

    @property
    def extent(self) -> float:
        """The inlet's distance upstream of the nip line (the inlet at ``x = -extent``)."""
        return -float(self.base[self.inlet_nodes[0], 0])

    @property
    def n_elements(self) -> int:
        return int(self.elements.shape[0])

    def nodes(self, h: np.ndarray) -> np.ndarray:
        """Node positions ``(nn, 2)`` for spine lengths ``h (n_spines,)``."""
        h = np.asarray(h, dtype=float)
        return self.base + (self.fraction * h[self.spine])[:, None] * self.direction

    def element_nodes(self, h: np.ndarray) -> np.ndarray:
        return self.nodes(h)[self.elements]


def _graded(n: int, length: float, first: float) -> np.ndarray:
    """``2 n + 1`` node positions from 0 to ``length`` (element ends geometric from
    ``first``, mid-nodes halfway)."""
    if first * n >= length:
        ends = np.linspace(0.0, length, n + 1)
    else:
        lo, hi = 1.0, 2.0
        while first * (hi**n - 1.0) / (hi - 1.0) < length:
            hi *= 2.0
        for _ in range(200):  # bisection for the growth ratio
            mid = 0.5 * (lo + hi)
            if first * (mid**n - 1.0) / (mid - 1.0) < length:
                lo = mid
            else:
                hi = mid
        r = 0.5 * (lo + hi)
        ends = np.concatenate([[0.0], first * np.cumsum(r ** np.arange(n))])
        ends *= length / ends[-1]
    out = np.empty(2 * n + 1)
    out[0::2] = ends
    out[1::2] = 0.5 * (ends[:-1] + ends[1:])
    return out


def film_split_mesh(h0: float, guess: Meniscus, *, extent: float = 0.25,
                    mesh: tuple[int, int, int, int] = (40, 4, 20, 4),
                    film_length: float | None = None, cut: float = 1.5,
                    focus: float = 6.0, spine_bases: np.ndarray | None = None
                    ) -> tuple[FilmSplitMesh, np.ndarray]:
    """The mesh for the meniscus ``guess`` (:class:`Meniscus`) and the spine lengths of
    its surface.

    ``mesh = (n_x, n_y, n_film, n_r)``: nip-block elements along x and across the gap,
    meniscus-block elements along each film and along the spines. The cut is ``cut``
    gaps (the gap g_t at ``x_tip``) upstream of the tip, the spines' focus ``focus`` gaps
    downstream of it (at most :data:`FOCUS_MAX`); the films run ``film_length`` along their
    rolls (default 15 g_t, at most :data:`FILM_LENGTH_MAX` unless the focus needs more:
    the outflow lines are radial).
    ``spine_bases`` are the spines' bases to measure ``h`` from (a deformed roll B's,
    in the order of this mesh's spines; default the rigid rolls').
    Returns ``(mesh, h)``.
    """
    n_x, n_y, n_f, n_r = (int(v) for v in mesh)
    if min(n_x, n_y, n_f, n_r) < 1:
        raise InputError("mesh", f"every element count must be >= 1, got {mesh}")
    if not (np.isfinite(h0) and abs(h0) < 0.5):
        raise InputError("h0", f"must be finite with |h0| < 0.5, got {h0}")
    c_a, c_b = (0.0, 1.0 + h0), (0.0, -1.0 - h0)
    x_tip, t_a, t_b = guess.x_tip, guess.t_a, guess.t_b
    # the undeformed gap at the tip (an interference's rolls overlap nearer the nip; a
    # deformed cover's gap is wider, so only the guessed half circle must fit this one)
    g_t = 2.0 * float(roll_a_surface(np.array([x_tip]), h0)[0, 1])
    if not (g_t > 0.0 and t_a > 0.0 and t_b > 0.0
            and (guess.surface is not None or t_a + t_b < g_t)):
        raise InputError("films", f"guessed films {t_a:.3g}, {t_b:.3g} must be positive "
                                  f"and fit the gap {g_t:.3g} at the meniscus")
    x_c = x_tip - cut * g_t
    if not -extent < x_c:
        raise InputError("extent", f"the inlet at -{extent} is downstream of the cut {x_c:.3g}")
    # nip block: vertical spines, columns from the inlet to the cut
    if not x_c > 0.0:
        raise InputError("h0", f"the meniscus guess x = {x_tip:.3g} is too close to the nip "
                               "for the cut")
    # graded over the nip's length sqrt(2 H0 R) (at least that of H0/R = 1e-4: a
    # deformed nip at a small gap or an interference is wider than its undeformed gap)
    xs = nip_stations(n_x, (extent, x_c), np.sqrt(2.0 * max(abs(h0), NIP_H0_MIN)))
    s = np.linspace(0.0, 1.0, 2 * n_y + 1)
    ncol, nrow = 2 * n_x + 1, 2 * n_y + 1
    top, bot = roll_a_surface(xs, h0), roll_b_surface(xs, h0)
    nip_nodes = ((1.0 - s)[None, :, None] * bot[:, None, :]
                 + s[None, :, None] * top[:, None, :]).reshape(-1, 2)

    def nip_node(ix: Any, iy: Any) -> Any:
        return np.asarray(ix) * nrow + np.asarray(iy)

    conn = []
    for ex in range(n_x):
        for ey in range(n_y):
            conn.append([nip_node(2 * ex + i, 2 * ey + j) for j in range(3) for i in range(3)])
    # meniscus block: the spines' focus, behind the tip (at most FOCUS_MAX), and the
    # films' length, beyond the focus's station and the turn to the rolls' normals, so
    # that the outflow lines are radial
    phi_c = float(np.arcsin(x_c))
    r_tip = max(0.5 * (g_t - t_a - t_b), 0.1 * g_t)
    y_mid = 0.5 * (t_b - t_a)
    aim = np.array([x_tip + min(focus * g_t, FOCUS_MAX), y_mid])
    sigma_f = max(float(np.arcsin(min(aim[0], 0.99))) - phi_c, 0.0)
    blend_len = g_t
    shortest = sigma_f + 2.0 * blend_len
    if film_length is None:
        length = max(min(15.0 * g_t, FILM_LENGTH_MAX), sigma_f + 3.0 * blend_len)
    else:
        length = float(film_length)
        if not length > shortest:
            raise InputError("film_length", f"the films must run beyond {shortest:.3g} R "
                                            "(the spines' focus and their turn to the "
                                            f"rolls' normals), got {length:g}")
    if phi_c + length > 0.45 * np.pi:
        raise InputError("h0", f"the films of a meniscus at x = {x_tip:.3g} R would run past "
                               "the tops of the rolls: the nip is too wide for the 2D film "
                               "split")
    # the base path (film A outflow -> cut top -> cut bottom -> film B)
    arc = _graded(n_f, length, g_t / (2.0 * n_y))
    path_a = _roll_point(phi_c + arc[::-1], c_a, -1.0)  # towards the cut
    normal_a = np.column_stack([np.sin(phi_c + arc[::-1]), -np.cos(phi_c + arc[::-1])])
    sigma_a = arc[::-1]  # arc length from the cut's corner
    cut_nodes = nip_node(ncol - 1, np.arange(nrow)[::-1])  # top to bottom
    path_b = _roll_point(phi_c + arc, c_b, 1.0)
    normal_b = np.column_stack([np.sin(phi_c + arc), np.cos(phi_c + arc)])
    n_a = 2 * n_f  # path nodes before the cut's top corner
    base = np.concatenate([path_a[:-1], nip_nodes[cut_nodes], path_b[1:]])
    n_sp = base.shape[0]
    to_focus = aim - base
    to_focus /= np.linalg.norm(to_focus, axis=1, keepdims=True)
    # the spines aim at the focus up to its station, then turn to the rolls' normals
    # within a gap (they diverge there, so they never cross)
    normal = np.zeros_like(base)
    sigma = np.zeros(n_sp)
    normal[:n_a] = normal_a[:-1]
    sigma[:n_a] = sigma_a[:-1]
    normal[n_a + nrow:] = normal_b[1:]
    sigma[n_a + nrow:] = arc[1:]
    w = np.clip(1.0 - (sigma - sigma_f) / blend_len, 0.0, 1.0) ** 2
    on_cut = np.zeros(n_sp, dtype=bool)
    on_cut[n_a:n_a + nrow] = True
    w[on_cut] = 1.0
    direction = w[:, None] * to_focus + (1.0 - w[:, None]) * normal
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    # the guessed free surface as a polyline: film A's surface (downstream -> tip),
    # the half circle, film B's surface (tip -> downstream)
    # (the films' surfaces as arcs of their rolls, radius 1 + t, from the tip's station
    # to beyond the outflow lines)
    phi_t = float(np.arcsin(min(x_tip + r_tip, 0.99)))
    phi = phi_t + np.linspace(0.0, 1.0, 400) ** 2 * (phi_c + length + 0.2 - phi_t)
    upper = _roll_point(phi, c_a, -1.0, 1.0 + t_a)
    lower = _roll_point(phi, c_b, 1.0, 1.0 + t_b)
    ang = np.linspace(0.5 * np.pi, 1.5 * np.pi, 121)
    centre = np.array([x_tip + r_tip, y_mid])
    circ = centre + r_tip * np.column_stack([np.cos(ang), np.sin(ang)])
    circ[:, 1] = y_mid + (circ[:, 1] - y_mid) * (upper[0, 1] - lower[0, 1]) / (2 * r_tip)
    if guess.surface is None:
        poly = np.concatenate([upper[::-1], circ, lower])
    else:  # a solution's surface, continued downstream along the films (arcs about the
        # rolls' centres through its ends: a deformed roll B's film need not end at 1 + t)
        surf = np.asarray(guess.surface, dtype=float)
        end_a = np.arctan2(surf[0, 0] - c_a[0], c_a[1] - surf[0, 1])
        end_b = np.arctan2(surf[-1, 0] - c_b[0], surf[-1, 1] - c_b[1])
        upper = _roll_point(phi, c_a, -1.0, float(np.hypot(*(surf[0] - c_a))))
        lower = _roll_point(phi, c_b, 1.0, float(np.hypot(*(surf[-1] - c_b))))
        poly = np.concatenate([upper[phi > end_a][::-1], surf, lower[phi > end_b]])
    ends = base if spine_bases is None else np.asarray(spine_bases, dtype=float)
    if ends.shape != base.shape:
        raise InputError("spine_bases", f"need {base.shape} bases, got {ends.shape}")
    h = _ray_polyline(ends, direction, poly)
    # nodes of the meniscus block: fractions along the spines (fraction 0 = the base)
    f = np.linspace(0.0, 1.0, 2 * n_r + 1)
    nn_nip = nip_nodes.shape[0]
    base_id = np.concatenate([nn_nip + np.arange(n_a), cut_nodes,
                              nn_nip + n_a + np.arange(n_sp - n_a - nrow)])
    n_base_new = n_sp - nrow
    first_inner = nn_nip + n_base_new
    inner_id = first_inner + np.arange(n_sp * 2 * n_r).reshape(n_sp, 2 * n_r)
    node_of = np.concatenate([base_id[:, None], inner_id], axis=1)  # (n_sp, 2 n_r + 1)
    nn = first_inner + n_sp * 2 * n_r
    base_all = np.zeros((nn, 2))
    dir_all = np.zeros((nn, 2))
    frac = np.zeros(nn)
    spine = np.zeros(nn, dtype=np.int64)
    base_all[:nn_nip] = nip_nodes
    for k in range(n_sp):
        ids = node_of[k]
        base_all[ids] = base[k]
        dir_all[ids[1:]] = direction[k]
        frac[ids[1:]] = f[1:]
        spine[ids[1:]] = k
    n_s = n_sp // 2
    for es in range(n_s):
        for er in range(n_r):
            conn.append([node_of[2 * es + a, 2 * er + b] for b in range(3) for a in range(3)])
    elements = np.asarray(conn, dtype=np.int64)
    n_nip = n_x * n_y
    wall_a = np.concatenate([nip_node(np.arange(ncol), nrow - 1), base_id[:n_a]])
    wall_b = np.concatenate([nip_node(np.arange(ncol), 0), base_id[n_a + nrow:]])
    surface_elements = n_nip + np.arange(n_s) * n_r + (n_r - 1)
    roll_a_path = np.concatenate([nip_node(np.arange(ncol), nrow - 1), base_id[:n_a][::-1]])
    out = FilmSplitMesh(
        h0=float(h0), x_cut=float(x_c), base=base_all, direction=dir_all, fraction=frac,
        spine=spine, elements=elements, n_nip=n_nip, n_spines=n_sp, spine_base=base,
        spine_direction=direction, wall_a=wall_a, wall_b=wall_b,
        outflow_a=node_of[0, 1:], outflow_b=node_of[-1, 1:],
        surface_elements=surface_elements, surface_nodes=node_of[:, -1],
        inlet_nodes=nip_node(0, np.arange(nrow)), roll_a_path=roll_a_path,
        path_elements=(n_f, n_y, n_f), n_radial=n_r)
    return out, h


def _ray_polyline(base: np.ndarray, direction: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance along each ray ``base + t direction`` to its first crossing of ``poly``."""
    a, b = poly[:-1], poly[1:]
    e = b - a  # (m, 2)
    out = np.full(base.shape[0], np.nan)
    for k in range(base.shape[0]):
        d = direction[k]
        r = a - base[k]
        den = d[0] * (-e[:, 1]) - d[1] * (-e[:, 0])
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (r[:, 0] * (-e[:, 1]) - r[:, 1] * (-e[:, 0])) / den
            u = (d[0] * r[:, 1] - d[1] * r[:, 0]) / den
        ok = (np.abs(den) > 0) & (t > 0) & (u >= 0) & (u <= 1)
        if ok.any():
            out[k] = t[ok].min()
    if not np.all(np.isfinite(out)):
        raise InputError("mesh", "a spine misses the guessed free surface")
    return out


# ----------------------------------------------------------------------------- surface
_S3, _W3 = gauss_legendre(3)
_N1, _DN1 = (np.asarray(a) for a in lagrange_1d(_S3))  # (3 points, 3 nodes)


def _capillary(he: Any, be: Any, de: Any, inv_ca: Any) -> Any:
    """The capillary rows ``(3, 2)`` of one surface edge at its nodes' velocities: ``(1/Ca)
    int t . dN_a/ds ds``; ``he (3,)`` spine lengths, ``be, de (3, 2)`` the spines' bases
    and directions."""
    t = jnp.asarray(_DN1) @ (be + he[:, None] * de)  # (3 points, 2) dx/dxi
    ds = jnp.sqrt(t[:, 0] ** 2 + t[:, 1] ** 2)
    return inv_ca * jnp.einsum("q,qa,qi->ai", jnp.asarray(_W3) / ds, jnp.asarray(_DN1), t)


def _kinematic(ue: Any, he: Any, be: Any, de: Any) -> Any:
    """The kinematic rows ``(3,)`` of one surface edge: ``int N_a v . rot(dx/dxi) dxi``
    (exact by 3-point Gauss); ``ue (3, 2)`` the edge nodes' velocities."""
    t = jnp.asarray(_DN1) @ (be + he[:, None] * de)
    v = jnp.asarray(_N1) @ ue
    return jnp.einsum("q,qa,q->a", jnp.asarray(_W3), jnp.asarray(_N1),
                      v[:, 0] * t[:, 1] - v[:, 1] * t[:, 0])


@cached_jit
def _surface_rows(u_s: Any, h_s: Any, b_s: Any, d_s: Any, inv_ca: Any) -> Any:
    """Every surface edge's capillary rows ``(ns, 3, 2)`` and kinematic rows ``(ns, 3)``."""
    def one(ue: Any, he: Any, be: Any, de: Any) -> Any:
        return _capillary(he, be, de, inv_ca), _kinematic(ue, he, be, de)
    return jax.vmap(one)(u_s, h_s, b_s, d_s)


@cached_jit
def _surface_jac(u_s: Any, h_s: Any, b_s: Any, d_s: Any, inv_ca: Any) -> Any:
    """Every surface edge's rows and their exact derivatives: ``cap, dcap/dh, kin,
    dkin/du, dkin/dh`` (the capillary rows do not depend on the velocity)."""
    def one(ue: Any, he: Any, be: Any, de: Any) -> Any:
        cap = _capillary(he, be, de, inv_ca)
        dcap_dh = jax.jacfwd(_capillary)(he, be, de, inv_ca)
        kin = _kinematic(ue, he, be, de)
        dkin_du, dkin_dh = jax.jacfwd(_kinematic, argnums=(0, 1))(ue, he, be, de)
        return cap, dcap_dh, kin, dkin_du, dkin_dh
    return jax.vmap(one)(u_s, h_s, b_s, d_s)


@cached_jit
def _surface_base_jac(u_s: Any, h_s: Any, b_s: Any, d_s: Any, inv_ca: Any) -> Any:
    """The surface rows' derivatives along their spines' bases ``(3, 2)``: ``dcap/db``
    ``(ns, 3, 2, 3, 2)``, ``dkin/db`` ``(ns, 3, 3, 2)`` (a deforming roll B moves them)."""
    def one(ue: Any, he: Any, be: Any, de: Any) -> Any:
        return (jax.jacfwd(_capillary, argnums=1)(he, be, de, inv_ca),
                jax.jacfwd(_kinematic, argnums=2)(ue, he, be, de))
    return jax.vmap(one)(u_s, h_s, b_s, d_s)


# ----------------------------------------------------------------------------- problem
class FilmSplitProblem:
    """Residual and exact Jacobian of the film-splitting nip (module docstring).

    ``mesh`` a :class:`FilmSplitMesh`; ``speed_ratio`` S = V_A / V_B; ``ca`` the
    capillary number mu V_B / sigma; ``re`` rho V_B R / mu.
    """

    def __init__(self, mesh: FilmSplitMesh, speed_ratio: float, ca: float,
                 re: float = 0.0, *, impose_roll_b: bool = True) -> None:
        if not (np.isfinite(ca) and ca > 0.0):
            raise InputError("ca", f"the capillary number must be > 0 and finite, got {ca}")
        if not (np.isfinite(speed_ratio) and speed_ratio > 0.0):
            raise InputError("speed_ratio", f"S = V_A/V_B must be > 0, got {speed_ratio}")
        if not (np.isfinite(re) and re >= 0.0):
            raise InputError("re", f"the Reynolds number must be >= 0, got {re}")
        self.mesh = mesh
        self.speed_ratio = float(speed_ratio)
        self.ca = float(ca)
        self.re = float(re)
        nn, ne, nsp = mesh.n_nodes, mesh.n_elements, mesh.n_spines
        self.velocity_dofs = np.arange(2 * nn).reshape(nn, 2)
        self.pressure_dofs = 2 * nn + np.arange(3 * ne).reshape(ne, 3)
        self.height_dofs = 2 * nn + 3 * ne + np.arange(nsp)
        self.n_dofs = 2 * nn + 3 * ne + nsp
        self.dofs = np.concatenate([self.velocity_dofs[mesh.elements].reshape(ne, 18),
                                    self.pressure_dofs], axis=1)
        # prescribed velocities: roll A (walls, film A's outflow line), roll B
        self.nodes_a = np.unique(np.concatenate([mesh.wall_a, mesh.outflow_a]))
        #: roll B's wall velocities prescribed (rigid roll B); False leaves them to a
        #: coupled cover (:mod:`rollnip.ehl._film_split`), film B's outflow line stays
        #: prescribed
        self.impose_roll_b = bool(impose_roll_b)
        self.nodes_b = (np.unique(np.concatenate([mesh.wall_b, mesh.outflow_b]))
                        if impose_roll_b else np.asarray(mesh.outflow_b))
        self._bottom_map(mesh)
        self.prescribed = np.concatenate([self.velocity_dofs[self.nodes_a].reshape(-1),
                                          self.velocity_dofs[self.nodes_b].reshape(-1)])
        is_p = np.zeros(self.n_dofs, dtype=bool)
        is_p[self.prescribed] = True
        self._is_prescribed = is_p
        rows = np.where(is_p[self.dofs], -1, self.dofs)
        # meniscus-block elements: their 3 spines (path nodes 2 es .. 2 es + 2)
        n_r = mesh.n_radial
        em = np.arange(mesh.n_nip, ne)
        es = (em - mesh.n_nip) // n_r
        self._moving = em
        self._moving_spines = 2 * es[:, None] + np.arange(3)[None, :]
        # d(nodes)/d(spine length) of each moving element, along its 3 spines (local node
        # 3 b + a lies on spine a): fraction x direction, fixed by the mesh
        loc_a = np.tile(np.arange(3), 3)
        nodes_m = mesh.elements[em]
        self._tangents = np.zeros((em.size, 3, 9, 2))
        for a in range(3):
            sel = loc_a == a
            self._tangents[:, a, sel, :] = (mesh.fraction[nodes_m[:, sel]][..., None]
                                            * mesh.direction[nodes_m[:, sel]])
        # surface edges: local nodes 6, 7, 8 of the outer elements, spines 2 es + a
        se = mesh.surface_elements
        self._surf_spines = 2 * ((se - mesh.n_nip) // n_r)[:, None] + np.arange(3)[None, :]
        self._surf_nodes = mesh.elements[se][:, 6:9]
        surf_vel = self.velocity_dofs[self._surf_nodes].reshape(-1, 6)
        surf_rows = np.where(is_p[surf_vel], -1, surf_vel)
        kin_rows = self.height_dofs[self._surf_spines]
        h_cols = self.height_dofs[self._moving_spines]
        # sparsity: volume (u), volume shape (h), surface (cap: u-rows x h; kin: h-rows x u, h),
        # Dirichlet identity and shape rows
        pd = self.prescribed
        pres_h_rows, pres_h_cols = self._prescribed_shape_pattern()
        self._pres_h_rows, self._pres_h_cols = pres_h_rows, pres_h_cols
        blocks_r = [rows, rows[em], surf_rows, kin_rows, kin_rows]
        blocks_c = [self.dofs, h_cols, self.height_dofs[self._surf_spines],
                    surf_vel, self.height_dofs[self._surf_spines]]
        self._block_shapes = [(r.shape, c.shape) for r, c in zip(blocks_r, blocks_c, strict=True)]
        # one scatter over every block: rows and columns broadcast per block
        rr, cc = [], []
        for r, c in zip(blocks_r, blocks_c, strict=True):
            rr.append(np.broadcast_to(r[:, :, None], r.shape + (c.shape[1],)).reshape(-1))
            cc.append(np.broadcast_to(c[:, None, :], (r.shape[0], r.shape[1], c.shape[1])
                                      ).reshape(-1))
        n_el = sum(a.size for a in rr)
        extra_r = np.concatenate([pd, pres_h_rows])
        extra_c = np.concatenate([pd, pres_h_cols])
        all_r = np.concatenate(rr + [extra_r])
        all_c = np.concatenate(cc + [extra_c])
        self._scatter = build_scatter(all_r[:, None], all_c[:, None], (self.n_dofs,) * 2)
        self._n_element_entries = n_el
        self._rows = rows
        self._surf_rows = surf_rows
        self._kin_rows = kin_rows
        self._params = {"re": jnp.asarray(self.re), "fully_developed": jnp.asarray(0.0)}
        #: the kinematic rows (a velocity times a length) are scaled to the momentum rows
        #: (the nip's pressure scale H0^-1.5 times a length), so that Newton's line search
        #: weighs both: it does not change the solution or the Newton step
        self.kinematic_scale = max(abs(float(mesh.h0)), NIP_H0_MIN) ** -1.5
        self._solver: Any = None

    def linear_solver(self) -> Any:
        """The checked direct solver of :mod:`rollnip.numerics.linear` on this problem's
        unknowns in reverse Cuthill-McKee order (a band: SuperLU's LU in that order took
        16 ms at the default mesh's 5115 unknowns against 34.5 ms with COLAMD on the
        unknowns by kind), the order found once from the Jacobian's pattern."""
        from scipy.sparse.csgraph import reverse_cuthill_mckee

        from ..numerics.linear import LinearSolver

        if self._solver is None:
            m = self._scatter
            pattern = sp.csr_matrix((np.ones(m.nnz), m.indices, m.indptr), shape=m.shape)
            perm = reverse_cuthill_mckee(sp.csr_matrix(pattern + pattern.T),
                                         symmetric_mode=True)
            # SuperLU's partial pivoting: with PARDISO's static pivots the meniscus'
            # Newton iterations failed to converge (docs/fem.md)
            self._solver = LinearSolver("superlu", permutation=np.asarray(perm))
        return self._solver

    # geometry -------------------------------------------------------------------
    def _bottom_map(self, mesh: FilmSplitMesh) -> None:
        """How every node follows roll B's wall nodes ``bottom (n_b, 2)`` (``mesh.wall_b``
        order) when roll B deforms: a node on the sliding spine of wall node ``k`` sits at
        ``(1 - s) b_k + s a(X_k + w (b_kx - X_k)) + f h d`` (``a(x)`` roll A above x, ``X_k``
        the wall node's undeformed x: the nip block's spines and the cut's; ``s = 0`` on
        film B's spines), the others at their fixed base ``+ f h d``. The top ends follow
        the cover's tangential displacement (``w = 1``) except within a gap (at least the
        nip block's last element) of the cut, where ``w`` falls linearly to 0: the cut's
        corner on roll A stays where film A's spines start (sliding with the cover, it
        overran film A's first element once the displacement reached half that
        element's length). ``_node_b`` (-1: fixed), ``_node_s``, ``_node_w`` per node,
        the same per spine base."""
        n_x, n_y, _, _ = mesh.counts
        nrow, ncol = 2 * n_y + 1, 2 * n_x + 1
        s_rows = np.linspace(0.0, 1.0, nrow)
        nn, nsp, n_a = mesh.n_nodes, mesh.n_spines, 2 * mesh.path_elements[0]
        spine_b = np.full(nsp, -1, dtype=np.int64)
        spine_s = np.zeros(nsp)
        spine_b[n_a:n_a + nrow] = ncol - 1  # the cut, top to bottom, on its bottom node
        spine_s[n_a:n_a + nrow] = s_rows[::-1]
        spine_b[n_a + nrow:] = ncol + np.arange(nsp - n_a - nrow)  # film B's spines
        node_b = np.full(nn, -1, dtype=np.int64)
        node_s = np.zeros(nn)
        nip = np.arange(ncol * nrow)
        node_b[nip], node_s[nip] = nip // nrow, s_rows[nip % nrow]
        node_b[mesh.wall_b] = np.arange(mesh.wall_b.size)
        inner = mesh.fraction > 0.0
        node_b[inner], node_s[inner] = spine_b[mesh.spine[inner]], spine_s[mesh.spine[inner]]
        #: roll B's undeformed wall nodes (``mesh.wall_b`` order: the cover's stations)
        self.bottom0 = mesh.base[mesh.wall_b].copy()
        x_col = self.bottom0[:ncol, 0]  # the nip block's columns, the cut last
        g_cut = 2.0 * float(roll_a_surface(np.array([mesh.x_cut]), mesh.h0)[0, 1])
        ramp = max(g_cut, mesh.x_cut - float(x_col[-3]))  # at least the last element
        w_col = np.clip((mesh.x_cut - x_col) / ramp, 0.0, 1.0)
        node_w, spine_w = np.ones(nn), np.ones(nsp)
        on_col = (node_b >= 0) & (node_b < ncol)
        node_w[on_col] = w_col[node_b[on_col]]
        spine_w[spine_b == ncol - 1] = 0.0
        self._node_b, self._node_s, self._node_w = node_b, node_s, node_w
        self._spine_b, self._spine_s, self._spine_w = spine_b, spine_s, spine_w
        # element slots (local column / spine a = 0, 1, 2) and the wall node each follows
        self._slot_b = node_b[mesh.elements[:, :3]]  # local nodes 0, 1, 2 lie on slots 0-2

    def _top_x(self, bottom: np.ndarray, which: np.ndarray, follow: np.ndarray
               ) -> np.ndarray:
        k = np.maximum(which, 0)
        x0 = self.bottom0[k, 0]
        return x0 + follow * (np.asarray(bottom, dtype=float)[k, 0] - x0)

    def _moved(self, bottom: np.ndarray, which: np.ndarray, frac: np.ndarray,
               follow: np.ndarray, fixed: np.ndarray) -> np.ndarray:
        b = np.asarray(bottom, dtype=float)[np.maximum(which, 0)]
        s = frac[:, None]
        top = roll_a_surface(self._top_x(bottom, which, follow), self.mesh.h0)
        moved = (1.0 - s) * b + s * top
        return np.where((which >= 0)[:, None], moved, fixed)

    def _chain(self, bottom: np.ndarray, which: np.ndarray, frac: np.ndarray,
               follow: np.ndarray) -> np.ndarray:
        """``d position / d b (n, 2, 2)`` of points on sliding spines (zero if fixed)."""
        tx = self._top_x(bottom, which, follow)
        out = np.zeros((which.size, 2, 2))
        out[:, 0, 0] = 1.0 - frac + frac * follow
        out[:, 1, 0] = frac * follow * tx / np.sqrt(1.0 - tx * tx)  # roll A's slope
        out[:, 1, 1] = 1.0 - frac
        out[which < 0] = 0.0
        return out

    def spine_bases(self, bottom: np.ndarray | None = None) -> np.ndarray:
        m = self.mesh
        if bottom is None:
            return m.spine_base
        return self._moved(bottom, self._spine_b, self._spine_s, self._spine_w,
                           m.spine_base)

    def heights(self, y: np.ndarray) -> np.ndarray:
        return np.asarray(y)[self.height_dofs]

    def nodes(self, y: np.ndarray, bottom: np.ndarray | None = None) -> np.ndarray:
        """Node positions; ``bottom`` roll B's wall nodes when roll B deforms (None: the
        mesh's rigid roll B)."""
        h = self.heights(y)
        if bottom is None:
            return self.mesh.nodes(h)
        m = self.mesh
        base = self._moved(bottom, self._node_b, self._node_s, self._node_w, m.base)
        return base + (m.fraction * h[m.spine])[:, None] * m.direction

    def _prescribed_shape_pattern(self) -> tuple[np.ndarray, np.ndarray]:
        """Rows ``v - g(x(h))`` of prescribed nodes that move with a spine (the outflow
        lines): their column is that spine's length."""
        m = self.mesh
        nodes = np.concatenate([self.nodes_a, self.nodes_b])
        moving = nodes[m.fraction[nodes] > 0]
        rows = self.velocity_dofs[moving].reshape(-1)
        cols = np.repeat(self.height_dofs[m.spine[moving]], 2)
        # their values -dg/dx . dx/dh, fixed by the mesh: g = omega e_z x (x - c), dx/dh =
        # fraction x direction
        omega = np.where(np.isin(moving, self.nodes_a), self.speed_ratio, -1.0)
        t = m.fraction[moving][:, None] * m.direction[moving]
        self._prescribed_shape = -(omega[:, None] * np.column_stack([-t[:, 1], t[:, 0]])
                                   ).reshape(-1)
        return rows, cols

    def wall_velocity(self, x: np.ndarray) -> np.ndarray:
        """Rigid-rotation velocities of the prescribed nodes at positions ``x (nn, 2)``,
        in the order of :attr:`prescribed`."""
        from ._navier_stokes import rigid_rotation

        h0 = self.mesh.h0
        va = rigid_rotation(x[self.nodes_a], (0.0, 1.0 + h0), self.speed_ratio)
        vb = rigid_rotation(x[self.nodes_b], (0.0, -1.0 - h0), -1.0)
        return np.concatenate([va.reshape(-1), vb.reshape(-1)])

    def admissible(self, y: np.ndarray, bottom: np.ndarray | None = None) -> bool:
        from ._mesh import mesh_is_valid

        h = self.heights(y)
        if not (np.all(np.isfinite(h)) and np.all(h > 0.0)):
            return False
        return mesh_is_valid(self.nodes(y, bottom), self.mesh.elements)

    # equations ------------------------------------------------------------------
    def _surface_data(self, y: np.ndarray, bottom: np.ndarray | None = None
                      ) -> tuple[Any, ...]:
        m = self.mesh
        u_s = np.asarray(y)[self.velocity_dofs[self._surf_nodes]]  # (ns, 3, 2)
        h_s = self.heights(y)[self._surf_spines]
        return (u_s, h_s, self.spine_bases(bottom)[self._surf_spines],
                m.spine_direction[self._surf_spines], 1.0 / self.ca)

    def residual_and_jacobian(self, y: np.ndarray, bottom: np.ndarray | None = None
                              ) -> tuple[np.ndarray, sp.csr_matrix]:
        """Residual and exact Jacobian (the liquid's unknowns); ``bottom`` roll B's wall
        nodes when roll B deforms (:meth:`nodes`)."""
        r, jac, _ = self._assembled(y, bottom, with_bottom=False)
        return r, jac

    def residual_and_jacobians(self, y: np.ndarray, bottom: np.ndarray
                               ) -> tuple[np.ndarray, sp.csr_matrix, sp.csr_matrix]:
        """Residual, Jacobian and the shape Jacobian ``d F / d bottom (n_dofs, 2 n_b)``
        with roll B's wall nodes ``bottom`` (``mesh.wall_b`` order, node-major)."""
        r, jac, jac_b = self._assembled(y, bottom, with_bottom=True)
        assert jac_b is not None
        return r, jac, jac_b

    def _assembled(self, y: np.ndarray, bottom: np.ndarray | None, with_bottom: bool
                   ) -> tuple[np.ndarray, sp.csr_matrix, sp.csr_matrix | None]:
        y = np.asarray(y, dtype=float)
        x, data = self._volume_data(y, bottom)
        r_e, k_e = _VOLUME.residual_and_jacobian(y, self.dofs, data, self._params)
        # shape derivatives of the meniscus block's elements along their 3 spines
        em = self._moving
        data_m = {k: v[em] for k, v in data.items()}
        k_h = _VOLUME.data_directional("x", self._tangents, y, self.dofs[em], data_m,
                                       self._params)
        cap, kin, dcap_dh, dkin_du, dkin_dh = self._surface(y, bottom)
        r = self._global_residual(y, x, r_e, cap, kin)
        vals = [k_e.reshape(-1), k_h.reshape(-1), dcap_dh.reshape(-1),
                self.kinematic_scale * dkin_du.reshape(-1),
                self.kinematic_scale * dkin_dh.reshape(-1),
                np.ones(self.prescribed.size), self._prescribed_shape]
        jac = self._scatter.assemble([np.concatenate(vals)[:, None, None]])
        if not with_bottom:
            return r, jac, None
        assert bottom is not None
        return r, jac, self._bottom_jacobian(y, np.asarray(bottom, dtype=float), data)

    def _volume_data(self, y: np.ndarray, bottom: np.ndarray | None
                     ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """The nodes and the volume kernel's element data (no body force) at a state."""
        x = self.nodes(y, bottom)
        xe = x[self.mesh.elements]
        return x, {"x": xe, "force": np.zeros((xe.shape[0], Q2.n_points, 2))}

    def _global_residual(self, y: np.ndarray, x: np.ndarray, r_e: np.ndarray,
                         cap: np.ndarray, kin: np.ndarray) -> np.ndarray:
        """The global residual from the element rows ``r_e``, the surface's capillary
        ``cap`` and kinematic ``kin`` rows and the prescribed rows at the nodes ``x``."""
        n = self.n_dofs
        r = np.bincount(self._rows[self._rows >= 0].reshape(-1),
                        weights=r_e[self._rows >= 0].reshape(-1), minlength=n)
        keep = self._surf_rows >= 0
        r += np.bincount(self._surf_rows[keep], weights=cap.reshape(-1, 6)[keep], minlength=n)
        r += np.bincount(self._kin_rows.reshape(-1), weights=self.kinematic_scale * kin.reshape(-1),
                         minlength=n)
        r[self.prescribed] = y[self.prescribed] - self.wall_velocity(x)
        return r

    def _bottom_jacobian(self, y: np.ndarray, bottom: np.ndarray,
                         data: dict[str, np.ndarray]) -> sp.csr_matrix:
        """``d F / d bottom``: the elements' shape terms along their 3 slots' wall nodes x 2
        components (6 JVPs), the free surface's through its spines' bases, and the
        prescribed rows' ``-dg/dx dx/db``."""
        m = self.mesh
        n_b = bottom.shape[0]
        chain = self._chain(bottom, self._node_b, self._node_s, self._node_w)  # (nn, 2, 2)
        loc_a = np.tile(np.arange(3), 3)
        ne = m.n_elements
        tang = np.zeros((ne, 6, 9, 2))
        for a in range(3):
            sel = loc_a == a
            for c in range(2):
                tang[:, 2 * a + c, sel, :] = chain[m.elements[:, sel], :, c]
        k_b = _VOLUME.data_directional("x", tang, y, self.dofs, data, self._params)
        cols_e = 2 * self._slot_b[:, :, None] + np.arange(2)  # (ne, 3, 2)
        cols_e = np.where(self._slot_b[:, :, None] >= 0, cols_e, -1).reshape(ne, 6)
        rr = [np.broadcast_to(self._rows[:, :, None], k_b.shape)]
        cc = [np.broadcast_to(cols_e[:, None, :], k_b.shape)]
        vv = [k_b]
        # the free surface: its rows' derivatives along the spines' bases
        dcap_db, dkin_db = (np.asarray(a) for a in _surface_base_jac(
            *self._surface_data(y, bottom)))  # (ns, 3, 2, 3, 2), (ns, 3, 3, 2)
        sb = self._spine_b[self._surf_spines]  # (ns, 3)
        cs = self._chain(bottom, sb.reshape(-1), self._spine_s[self._surf_spines].reshape(-1),
                         self._spine_w[self._surf_spines].reshape(-1)).reshape(sb.shape + (2, 2))
        cap_b = np.einsum("eaikm,ekmc->eaikc", dcap_db, cs).reshape(-1, 6, 6)
        kin_b = self.kinematic_scale * np.einsum("eakm,ekmc->eakc", dkin_db, cs
                                                 ).reshape(-1, 3, 6)
        cols_s = np.where(sb[:, :, None] >= 0, 2 * sb[:, :, None] + np.arange(2), -1
                          ).reshape(-1, 6)
        rr += [np.broadcast_to(self._surf_rows[:, :, None], cap_b.shape),
               np.broadcast_to(self._kin_rows[:, :, None], kin_b.shape)]
        cc += [np.broadcast_to(cols_s[:, None, :], cap_b.shape),
               np.broadcast_to(cols_s[:, None, :], kin_b.shape)]
        vv += [cap_b, kin_b]
        # prescribed rows v - g(x): -omega rot(dx/db)
        nodes = np.concatenate([self.nodes_a, self.nodes_b])
        omega = np.concatenate([np.full(self.nodes_a.size, self.speed_ratio),
                                np.full(self.nodes_b.size, -1.0)])
        nb = self._node_b[nodes]
        ch = chain[nodes]  # (np, 2, 2): [position comp, b comp]
        val = -omega[:, None, None] * np.stack([-ch[:, 1, :], ch[:, 0, :]], axis=1)
        rows_p = np.broadcast_to(self.velocity_dofs[nodes][:, :, None], val.shape)
        cols_p = np.where(nb[:, None, None] >= 0, 2 * nb[:, None, None] + np.arange(2),
                          -1)
        rr.append(rows_p)
        cc.append(np.broadcast_to(cols_p, val.shape))
        vv.append(val)
        r_all = np.concatenate([a.reshape(-1) for a in rr])
        c_all = np.concatenate([a.reshape(-1) for a in cc])
        v_all = np.concatenate([a.reshape(-1) for a in vv])
        keep = (r_all >= 0) & (c_all >= 0)
        return sp.csr_matrix((v_all[keep], (r_all[keep], c_all[keep])),
                             shape=(self.n_dofs, 2 * n_b))

    def _surface(self, y: np.ndarray, bottom: np.ndarray | None = None
                 ) -> tuple[np.ndarray, ...]:
        cap, dcap_dh, kin, dkin_du, dkin_dh = _surface_jac(*self._surface_data(y, bottom))
        return tuple(np.asarray(a) for a in (cap, kin, dcap_dh.reshape(-1, 6, 3),
                                             dkin_du.reshape(-1, 3, 6), dkin_dh))

    def residual(self, y: np.ndarray, bottom: np.ndarray | None = None) -> np.ndarray:
        """The residual alone (no Jacobian kernels: a chord step's, a line search's)."""
        y = np.asarray(y, dtype=float)
        x, data = self._volume_data(y, bottom)
        r_e = _VOLUME.residual(y, self.dofs, data, self._params)
        cap, kin = (np.asarray(a) for a in _surface_rows(*self._surface_data(y, bottom)))
        return self._global_residual(y, x, r_e, cap, kin)

    def jacobian(self, y: np.ndarray) -> sp.csr_matrix:
        return self.residual_and_jacobian(y)[1]

    def with_fixed_heights(self, h_fixed: np.ndarray
                           ) -> tuple[Any, Any]:
        """Residual-and-Jacobian with the kinematic rows replaced by ``h - h_fixed``: the
        flow in a given domain (the start of the free-surface solve)."""
        return holding(self.residual_and_jacobian, self.height_dofs, h_fixed,
                       residual=self.residual)

    def initial_state(self, h: np.ndarray) -> np.ndarray:
        """Liquid at rest, the walls' velocities prescribed, spine lengths ``h``."""
        y = np.zeros(self.n_dofs)
        y[self.height_dofs] = h
        y[self.prescribed] = self.wall_velocity(self.mesh.nodes(h))
        return y

    # outputs --------------------------------------------------------------------
    def inlet_flux(self, y: np.ndarray) -> float:
        """Flux through the inlet line (Simpson's rule per element: exact for Q2)."""
        nodes = self.mesh.inlet_nodes
        v = np.asarray(y)[self.velocity_dofs[nodes]][:, 0]
        yy = self.mesh.base[nodes][:, 1]
        return float(np.sum((yy[2::2] - yy[:-2:2]) / 6.0 * (v[:-2:2] + 4 * v[1::2] + v[2::2])))

    def nodal_pressure(self, y: np.ndarray, bottom: np.ndarray | None = None) -> np.ndarray:
        """The P1-disc pressure at every node, averaged over the elements that share it."""
        from ._outputs import averaged_nodal_pressure

        m = self.mesh
        return averaged_nodal_pressure(self.nodes(y, bottom)[m.elements], m.elements,
                                       np.asarray(y)[self.pressure_dofs], m.n_nodes)

    def wall_pressure_a(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``x`` and the pressure on roll A at its nodes, from the inlet to film A's outflow."""
        path = self.mesh.roll_a_path
        return self.nodes(y)[path][:, 0], self.nodal_pressure(y)[path]

    def write_vtu(self, path: str, y: np.ndarray, bottom: np.ndarray | None = None) -> None:
        """The liquid's fields for ParaView (:func:`._io.write_liquid_vtu`)."""
        from ._io import write_liquid_vtu

        write_liquid_vtu(path, self.nodes(y, bottom), self.mesh.elements,
                         np.asarray(y)[self.velocity_dofs], self.nodal_pressure(y, bottom),
                         np.asarray(y)[self.pressure_dofs][:, 0])


@dataclass(frozen=True)
class FilmSplitOutputs:
    """What every film split reports (rigid rolls, a deformable cover). Lengths in R,
    pressure in mu V_B / R, fluxes in V_B R; ``film_a``/``film_b`` the films' flux
    thicknesses (``S film_a + film_b = flux``), ``thickness_a``/``thickness_b`` their
    thicknesses at the outflow lines; ``x_meniscus`` the tip of the air finger;
    ``p_min``/``x_p_min`` the sub-ambient loop on roll A; ``x_wall``/``p_wall`` the
    pressure on roll A from the inlet to film A's outflow; ``surface`` the free surface's
    nodes (n, 2) from film A to film B."""

    h0: float
    ca: float
    speed_ratio: float
    re: float
    flux: float
    q_star: float  # flux / 2, the submerged models' q*
    film_a: float
    film_b: float
    thickness_a: float
    thickness_b: float
    x_meniscus: float
    p_min: float
    x_p_min: float
    p_max: float
    x_p_max: float
    load: float
    converged: bool
    newton_iterations: int
    x_wall: np.ndarray = field(repr=False)
    p_wall: np.ndarray = field(repr=False)
    surface: np.ndarray = field(repr=False)

    @property
    def mass_balance(self) -> float:
        """``flux - (S film_a + film_b)`` (zero to solver precision)."""
        return self.flux - (self.speed_ratio * self.film_a + self.film_b)


def wall_and_meniscus(x_wall: np.ndarray, p_wall: np.ndarray, surface: np.ndarray
                      ) -> dict[str, Any]:
    """The outputs of the pressure on roll A and of the free surface: the peak and the
    sub-ambient loop (between the nodes), the load ``int p dx``, the meniscus tip: the
    :class:`FilmSplitOutputs` fields ``x_meniscus``, ``p_min``, ``x_p_min``, ``p_max``,
    ``x_p_max``, ``load``."""
    from ..numerics.profiles import parabolic_peak, wall_pressure_peak

    x_pk, p_pk = wall_pressure_peak(x_wall, p_wall)
    x_mn, p_neg = wall_pressure_peak(x_wall, -p_wall)
    k = int(np.argmin(surface[:, 0]))
    _, neg_x = parabolic_peak(np.arange(surface.shape[0], dtype=float), -surface[:, 0], k)
    return {"x_meniscus": -neg_x, "p_min": -p_neg, "x_p_min": x_mn, "p_max": p_pk,
            "x_p_max": x_pk,
            "load": float(np.sum(0.5 * (p_wall[1:] + p_wall[:-1]) * np.diff(x_wall)))}


@dataclass(frozen=True)
class FilmSplitResult(FilmSplitOutputs):
    """A solved film-splitting nip between rigid rolls (:class:`FilmSplitOutputs`)."""

    newton: NewtonResult | None = field(default=None, repr=False)
    n_unknowns: int = 0
    timings: dict[str, float] = field(default_factory=dict)
    state: np.ndarray | None = field(default=None, repr=False)
    problem: FilmSplitProblem | None = field(default=None, repr=False)
    #: the relative move of the films and the tip at the last rebuild of the mesh around
    #: the solution (inf: not rebuilt)
    remesh_change: float = math.inf

    def write_vtu(self, path: str) -> None:
        """The liquid (velocity, pressure) on the mesh with its free surface, a VTU."""
        if self.problem is None or self.state is None:
            raise InputError("vtu", "this result carries no solution fields")
        self.problem.write_vtu(path, self.state)

    @property
    def meniscus(self) -> Meniscus:
        """This meniscus, to build the mesh of a nearby case around."""
        return Meniscus(self.x_meniscus, self.thickness_a, self.thickness_b, self.surface,
                        self.ca)

def reynolds_guess(h0: float, speed_ratio: float) -> Meniscus:
    """A start for the meniscus: the tip where the gap is 2.5 times the films of
    Reynolds' separation condition (parabolic gap: q = 1.2257 (2 H0) (1 + S)/2), split
    S^0.65 (:mod:`rollnip.lubrication._outlet`)."""
    q = 1.2257 * 2.0 * h0 * 0.5 * (1.0 + speed_ratio)
    f_b = q / (speed_ratio ** 1.65 + 1.0)
    f_a = speed_ratio ** 0.65 * f_b
    x_tip = float(np.sqrt(max(2.5 * (f_a + f_b) - 2.0 * h0, 0.5 * h0)))
    return Meniscus(x_tip, f_a, f_b)


def _counts(mesh: str | tuple[int, int, int, int]) -> tuple[int, int, int, int]:
    if isinstance(mesh, str):
        if mesh not in FILM_SPLIT_MESHES:
            raise InputError("mesh", f"unknown mesh {mesh!r}; choose one of "
                                     f"{sorted(FILM_SPLIT_MESHES)} or give 4 counts")
        return FILM_SPLIT_MESHES[mesh]
    counts = tuple(int(v) for v in mesh)
    if len(counts) != 4:
        raise InputError("mesh", f"give (n_x, n_y, n_film, n_r), got {mesh}")
    return counts[0], counts[1], counts[2], counts[3]


@dataclass(frozen=True)
class _Setup:
    """What every solve of one case shares: the groups, the inlet, the film length."""

    h0: float
    speed_ratio: float
    re: float
    extent: float
    film_length: float | None
    options: NewtonOptions


def _solve_on(setup: _Setup, ca: float, counts: tuple[int, int, int, int],
              guess: Meniscus) -> tuple[FilmSplitProblem, NewtonResult]:
    """One solve on the mesh built around ``guess``: the flow in the guessed domain, then
    Newton with the free surface."""
    fm, h_guess = film_split_mesh(setup.h0, guess, extent=setup.extent, mesh=counts,
                                  film_length=setup.film_length)
    prob = FilmSplitProblem(fm, setup.speed_ratio, ca, setup.re)
    lin = prob.linear_solver()
    fixed, fixed_r = prob.with_fixed_heights(h_guess)
    start = newton(fixed_r, lambda y: fixed(y)[1], prob.initial_state(h_guess),
                   setup.options, linear_solver=lin, norm=vector_norm,
                   residual_and_jacobian=fixed)
    res = newton(prob.residual, prob.jacobian, start.x, setup.options, linear_solver=lin,
                 norm=vector_norm, admissible=prob.admissible,
                 residual_and_jacobian=prob.residual_and_jacobian)
    return prob, res


def _guess_from(prob: FilmSplitProblem, y: np.ndarray) -> Meniscus:
    """The meniscus of a solution (the next mesh's guess): its surface, tip and films."""
    h = prob.heights(y)
    surf = prob.nodes(y)[prob.mesh.surface_nodes]
    return Meniscus(float(surf[:, 0].min()), float(h[0]), float(h[-1]), surf, prob.ca)


def _try(setup: _Setup, ca: float, guess: Meniscus, why: list[str] | None = None
         ) -> tuple[FilmSplitProblem, NewtonResult] | None:
    """A solve on the start's mesh (:func:`_attempt`)."""
    return _attempt(setup, ca, START_MESH, guess, why)


#: the capillary numbers the start is solved at from Reynolds' guess (then continued)
START_CA = (1.0, 3.0)


def start_guess(setup: _Setup, ca: float, origin: Meniscus | None = None) -> Meniscus:
    """The meniscus for ``ca`` on the start's mesh (:data:`START_MESH`): from ``origin``
    (a computed meniscus of this nip at another Ca) if it converges there, else from
    :func:`reynolds_guess` at Ca in :data:`START_CA` (the one nearest ``ca`` first),
    remeshed around its own solution; then continued in log Ca (factors of 2 at most,
    halved on failure), remeshed at every step. Raises :class:`ConvergenceError` naming
    the Ca reached."""
    got = None
    if origin is not None and origin.ca is not None:
        got = _try(setup, origin.ca, origin)
        if got is not None:
            ca0, guess = origin.ca, _guess_from(got[0], got[1].x)
    for ca0 in () if got is not None else sorted(START_CA, key=lambda c: abs(np.log(c / ca))):
        got = _try(setup, ca0, reynolds_guess(setup.h0, setup.speed_ratio))
        if got is None:
            continue
        guess = _guess_from(got[0], got[1].x)
        for _ in range(2):  # the mesh around its own solution (the tip moves from the guess)
            again = _try(setup, ca0, guess)
            if again is None:
                break
            guess = _guess_from(again[0], again[1].x)
        break
    if got is None:
        raise ConvergenceError(f"the 2D film split found no meniscus from the lubrication "
                               f"guess at H0/R = {setup.h0:g}, S = {setup.speed_ratio:g} "
                               f"(tried at Ca = {' and '.join(f'{c:g}' for c in START_CA)}; "
                               f"{MEASURED_RANGE})")
    log_ca, target = np.log(ca0), np.log(ca)
    step = np.sign(target - log_ca) * np.log(2.0)
    why: list[str] = []
    while abs(target - log_ca) > 1e-12:
        if abs(step) < np.log(2.0) / 64:
            reason = f"{why[-1]}; " if why else ""
            raise ConvergenceError(f"ca: the meniscus was followed from Ca = {ca0:g} to "
                                   f"{np.exp(log_ca):.4g} only, not to {ca:g} (H0/R = "
                                   f"{setup.h0:g}, S = {setup.speed_ratio:g}: {reason}"
                                   f"{MEASURED_RANGE})")
        nxt = log_ca + step if abs(target - log_ca) > abs(step) else target
        got = _try(setup, float(np.exp(nxt)), guess, why)
        if got is None:
            step *= 0.5
            continue
        guess, log_ca = _guess_from(got[0], got[1].x), nxt
    return guess


def solve_film_split_fem(h0: float, ca: float, *, speed_ratio: float = 1.0, re: float = 0.0,
                         extent: float = 0.25,
                         mesh: str | tuple[int, int, int, int] = "default",
                         guess: Meniscus | None = None,
                         film_length: float | None = None, remesh: int = 6,
                         options: NewtonOptions | None = None) -> FilmSplitResult:
    """Steady Navier-Stokes between rigid rolls with a free film-splitting meniscus.

    ``h0`` half the gap at the nip over R (> 0), ``ca`` = mu V_B / sigma, ``speed_ratio``
    S = V_A / V_B (> 0), ``re`` = rho V_B R / mu, ``extent`` the inlet at ``x = -extent``,
    ``mesh`` a name of :data:`FILM_SPLIT_MESHES` or ``(n_x, n_y, n_film, n_r)``.
    The mesh is built around a guessed :class:`Meniscus` ``guess`` (default, or if Newton
    fails from it: :func:`start_guess`, the start mesh's solution), then rebuilt around
    the solution on it, up to ``remesh`` times, until the films and the tip move by less than
    :data:`REMESH_TOL` (relative; the last change is ``remesh_change``). Raises
    :class:`rollnip.ConvergenceError` if no meniscus is found, :class:`InputError` naming a
    bad parameter.
    """
    counts = _counts(mesh)
    if not (np.isfinite(h0) and h0 > 0.0):
        raise InputError("h0", f"rigid rolls need a positive gap h0 > 0, got {h0}")
    if not (np.isfinite(ca) and ca > 0.0):
        raise InputError("ca", f"the capillary number must be > 0 and finite, got {ca}")
    setup = _Setup(float(h0), float(speed_ratio), float(re), float(extent), film_length,
                   options or FILM_SPLIT_NEWTON)
    t0 = time.perf_counter()
    given = guess
    if guess is None:
        guess = start_guess(setup, float(ca))
    elif guess.ca is not None and abs(np.log(ca / guess.ca)) > np.log(2.0) + 1e-12:
        # a meniscus at a Ca more than a factor 2 away: continued to ca on the start's
        # mesh first (measured: a factor 3 down from Ca = 0.3 failed on the default mesh
        # after 11 iterations, 1.2 s, where the continuation took 0.5 s)
        with contextlib.suppress(ConvergenceError):
            guess = start_guess(setup, float(ca), origin=guess)
    t1 = time.perf_counter()
    got = _attempt(setup, float(ca), counts, guess)
    if got is None and given is not None:
        # the given meniscus too far from this one: continue to it on the start's mesh,
        # else start afresh from the lubrication guess
        for origin in (given, None):
            with contextlib.suppress(ConvergenceError):
                t1 = time.perf_counter()
                got = _attempt(setup, float(ca), counts,
                               start_guess(setup, float(ca), origin=origin))
            if got is not None:
                break
    if got is None:
        raise ConvergenceError(f"the film-split FEM found no meniscus at H0/R = {h0:g}, Ca = "
                               f"{ca:g}, S = {speed_ratio:g} on the {mesh} mesh, from the "
                               f"start's meniscus ({MEASURED_RANGE})")
    prob, res = got
    change = math.inf
    for _ in range(int(remesh)):
        # the mesh around the solution on it, until the meniscus stops moving (a fixed
        # point: the result does not depend on the guess); a rebuilt mesh on which Newton
        # fails is dropped, the last solution kept
        before = _guess_from(prob, res.x)
        again = _attempt(setup, float(ca), counts, before)
        if again is None:
            break
        prob, res = again
        after = _guess_from(prob, res.x)
        change = max(abs(after.t_a / before.t_a - 1.0), abs(after.t_b / before.t_b - 1.0),
                     abs(after.x_tip / before.x_tip - 1.0))
        if change < REMESH_TOL:
            break
    t2 = time.perf_counter()
    out = _result(prob, res.x, res, {"start": t1 - t0, "solve": t2 - t1, "total": t2 - t0})
    return dataclasses.replace(out, remesh_change=change)


def _attempt(setup: _Setup, ca: float, counts: tuple[int, int, int, int], guess: Meniscus,
             why: list[str] | None = None) -> tuple[FilmSplitProblem, NewtonResult] | None:
    """A solve on the mesh around ``guess``, or None if Newton fails or the guess does
    not give a mesh (a spine that misses its surface, ...: ``why`` gets the reason)."""
    try:
        prob, res = _solve_on(setup, ca, counts, guess)
    except InputError as exc:
        if why is not None:
            why.append(str(exc).split(": ", 1)[-1])
        return None
    return (prob, res) if res.converged else None


def _result(prob: FilmSplitProblem, y: np.ndarray, res: NewtonResult,
            timings: dict[str, float]) -> FilmSplitResult:
    h = prob.heights(y)
    t_a, t_b = float(h[0]), float(h[-1])
    flux = prob.inlet_flux(y)
    x_w, p_w = prob.wall_pressure_a(y)
    surf = prob.nodes(y)[prob.mesh.surface_nodes]
    return FilmSplitResult(
        h0=prob.mesh.h0, ca=prob.ca, speed_ratio=prob.speed_ratio, re=prob.re, flux=flux,
        q_star=0.5 * flux, film_a=t_a * (1 + 0.5 * t_a), film_b=t_b * (1 + 0.5 * t_b),
        thickness_a=t_a, thickness_b=t_b, **wall_and_meniscus(x_w, p_w, surf),
        converged=res.converged, newton_iterations=res.iterations, newton=res, x_wall=x_w,
        p_wall=p_w, surface=surf, n_unknowns=prob.n_dofs, timings=timings, state=y,
        problem=prob)
