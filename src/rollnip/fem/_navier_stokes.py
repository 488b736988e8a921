r"""Steady Navier-Stokes in the nip gap: Q2 velocity, P1-disc pressure, Newton.

Dimensionless (lengths R, velocity V = V_B, stress mu V / R, Re = rho V R / mu)::

    Re v . grad(v) = div(T) + f,   T = -p I + grad(v) + grad(v)^T,   div(v) = 0

Weak form on the (moving) mapped mesh, for all test functions ``w`` (Q2, zero on
the rolls) and ``q`` (P1-disc)::

    int Re (grad(v) v) . w + (grad v + grad v^T) : grad w - p div w - f . w
        - int_{in,out} (T n) . w ds = 0,          - int q div v = 0.

Boundary conditions:

* rolls: no slip, ``v`` given at the roll A and roll B nodes (Dirichlet rows
  ``v - g = 0``). For rigid rolls ``g`` is the rigid rotation, which the
  isoparametric Q2 interpolation reproduces *exactly* on the discrete walls
  (it is linear in x), so no liquid leaks through them; roll B's nodal
  velocity is an input so the coupled model can pass the cover's.
* inlet/outlet, ``outflow="traction_free"`` (default, docs/physics.md, section 3.2):
  ``T n = -p_amb n``, the natural condition of the symmetric-stress form;
  ``p_amb = 0`` at both ends (fully submerged rolls). It also sets the shear
  stress to zero there, a thin boundary layer in the sheared film far from the
  nip (its effect on q* against the alternative: docs/fem.md).
  ``outflow="fully_developed"``: the "do-nothing" condition
  ``grad(v) n - p n = -p_amb n`` (``p = p_amb``, ``dv/dn = 0``), i.e. the boundary
  term ``T n = grad(v)^T n - p_amb n``, which fully developed
  Couette-Poiseuille flow satisfies exactly. With the symmetric form this term
  is not adjoint-consistent (div v_h = 0 only weakly): it costs the velocity's
  L2 rate on the manufactured solution (docs/fem.md), which is why it is not the
  default.

The wall reactions (rows of the Dirichlet dofs before they are replaced) are
the true liquid traction ``T n`` in the default form, which the coupled model
needs on the cover.

The pressure is P1 in physical coordinates (:mod:`._element`). The weak form is
stated once, at a quadrature point (:func:`navier_stokes_integrand`,
:func:`end_traction_integrand`); the element residuals and their exact Jacobians are
derived from it (:class:`._forms.WeakForm`) and run over all elements in JAX
(:mod:`._assembly`). The
unknowns are numbered along the strip (station by station, the pressures of an
element column after its middle node column), so the Jacobian is a narrow band.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import jax.numpy as jnp
import numpy as np
import scipy.sparse as sp

from .._errors import InputError
from . import (
    _jax,  # noqa: F401
    _outputs,
)
from ._assembly import ElementKernel, assemble_vector, build_scatter
from ._dofs import DofMap
from ._element import (
    Q2,
    gauss_legendre,
    map_to_physical,
    shape_q2,
    shape_q2_grad,
)
from ._forms import Field, Fields, Point, WeakForm, edge_quadrature, volume_quadrature
from ._mesh import GapMesh

Outflow = Literal["fully_developed", "traction_free"]
N_DOF_E = 21  # 9 nodes x 2 velocity components + 3 pressure coefficients


# --------------------------------------------------------------------- the weak form
#: the liquid's fields: Q2 velocity, P1-disc pressure (its gradient never enters)
FIELDS = (Field("v", (2,), "q2"), Field("p", (), "p1", gradient=False))


def navier_stokes_integrand(u: Fields, point: Point, params: dict[str, Any]
                            ) -> dict[str, tuple[Any, Any]]:
    """The Navier-Stokes weak form at one quadrature point (the module docstring):
    ``Re (grad v) v - f`` tested by ``w``, the stress ``grad v + grad v^T - p I`` by
    ``grad w``, ``-div v`` by ``q``. ``point.data["force"]`` is the body force,
    ``params["re"]`` the Reynolds number."""
    v, grad_v, p = u.value["v"], u.grad["v"], u.value["p"]
    stress = grad_v + grad_v.T - p * jnp.eye(2)
    return {"v": (params["re"] * grad_v @ v - point.data["force"], stress),
            "p": (-jnp.trace(grad_v), None)}


def end_traction_integrand(u: Fields, point: Point, params: dict[str, Any]
                           ) -> dict[str, tuple[Any, Any]]:
    """The inlet/outlet term ``-(T n) . w`` at one point of an end edge, with the
    traction ``T n = fd (grad v)^T n - p_amb n + g`` (``fd = params["fully_developed"]``,
    1 or 0; ``point.data``: the ambient pressure ``"p_amb"`` and an extra prescribed
    traction ``"traction"``, zero in the nip, for manufactured solutions)."""
    n = point.normal
    traction = (params["fully_developed"] * u.grad["v"].T @ n - point.data["p_amb"] * n
                + point.data["traction"])
    return {"v": (-traction, None)}


#: the volume and end-edge forms: element residuals and Jacobians derived from them
NAVIER_STOKES = WeakForm(FIELDS, navier_stokes_integrand, volume_quadrature, ("force",))
END_TRACTION = WeakForm(FIELDS, end_traction_integrand, edge_quadrature, ("p_amb", "traction"))

#: element residual ``(21,)`` of ``ue = [v_0x, v_0y, ..., v_8x, v_8y, p_0, p_1, p_2]``
#: with named data ``{"x": nodes (9, 2), "force": body force at the 3x3 Gauss points
#: (9, 2)}`` and ``params = {"re": Re, ...}``
ns_element_residual = NAVIER_STOKES.residual
#: the same residual and its exact Jacobian ``(21, 21)``, derived from the integrand
ns_element_residual_and_jacobian = NAVIER_STOKES.residual_and_jacobian
#: inlet/outlet element residual ``(21,)``; data ``{"x", "side" (-1 inlet, +1 outlet),
#: "p_amb" (3,), "traction" (3, 2)}`` at the edge's 3 Gauss points
edge_element_residual = END_TRACTION.residual

_VOLUME = ElementKernel(NAVIER_STOKES.residual, NAVIER_STOKES.residual_and_jacobian)
_EDGE = ElementKernel(END_TRACTION.residual, END_TRACTION.residual_and_jacobian)


# --------------------------------------------------------------------- problem
@dataclass(frozen=True)
class FlowOptions:
    """Liquid model options (validated at construction)."""

    re: float = 0.0
    outflow: Outflow = "traction_free"
    p_inlet: float = 0.0
    p_outlet: float = 0.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.re) and self.re >= 0.0):
            raise InputError("re", f"the Reynolds number must be >= 0 and finite, got {self.re}")
        if self.outflow not in ("fully_developed", "traction_free"):
            raise InputError("outflow", f"must be 'fully_developed' or 'traction_free', "
                                        f"got {self.outflow!r}")
        for name in ("p_inlet", "p_outlet"):
            if not np.isfinite(getattr(self, name)):
                raise InputError(name, "must be finite")


def rigid_rotation(points: np.ndarray, centre: tuple[float, float], omega: float) -> np.ndarray:
    """Velocity ``omega e_z x (x - c)`` at ``points (n, 2)``."""
    d = np.asarray(points) - np.asarray(centre)
    return omega * np.column_stack([-d[:, 1], d[:, 0]])


def rigid_roll_velocities(mesh: GapMesh, h0: float, speed_ratio: float = 1.0,
                          radius_a: float = 1.0,
                          bottom: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Nodal wall velocities of rigid rolls (A: surface speed S, B: 1, both +x at the nip)."""
    va = rigid_rotation(mesh.top, (0.0, h0 + radius_a), speed_ratio / radius_a)
    vb = rigid_rotation(mesh.bottom if bottom is None else bottom, (0.0, -h0 - 1.0), -1.0)
    return va, vb


class NavierStokesProblem:
    """Discrete steady Navier-Stokes on a :class:`GapMesh` (residual, exact Jacobians, outputs).

    Parameters
    ----------
    mesh:
        The gap (:func:`nip_mesh`, :func:`channel_mesh`, or a :class:`GapMesh`).
    velocity_a, velocity_b:
        Nodal no-slip velocities ``(2 n_x + 1, 2)`` on roll A (top) and roll B
        (bottom), in V; ``velocity_b`` may be None when ``impose_roll_b=False``.
    options:
        :class:`FlowOptions` (Re, outflow form, ambient pressures in mu V / R).
    body_force, edge_traction:
        ``f(x) -> (..., 2)`` and ``t(x, n) -> (..., 2)`` (extra traction on the
        inlet/outlet, :func:`edge_element_residual`): manufactured solutions.
    impose_roll_b:
        False leaves roll B's velocity dofs free (their rows hold the plain weak
        form, i.e. minus the nodal liquid force there): a coupled model then closes
        them itself, e.g. with the interface traction multiplier.

    The state ``u`` holds all dofs (numbering: :attr:`velocity_dofs`,
    :attr:`pressure_dofs`, along the strip); Dirichlet rows are ``u - g``. Methods
    take ``bottom`` (roll B's boundary nodes ``(2 n_x + 1, 2)``, default the mesh's)
    so a coupled model can move roll B without rebuilding the problem. Units:
    lengths R, velocity V, pressure and stress mu V / R, forces per unit width mu V.

    Couette flow between plates 0.1 apart, the top plate moving at speed 1:

    >>> from rollnip.fem import FlowOptions, channel_mesh
    >>> from rollnip.numerics.newton import newton
    >>> mesh = channel_mesh(0.4, 0.1, 4, 2)
    >>> top = np.tile([1.0, 0.0], (mesh.n_columns, 1))
    >>> problem = NavierStokesProblem(mesh, top, np.zeros_like(top),
    ...                               FlowOptions(outflow="fully_developed"))
    >>> u = newton(problem.residual, problem.jacobian, problem.initial_state()).x
    >>> round(float(problem.section_fluxes(u)[0]), 12)  # Q = V h / 2
    0.05
    """

    def __init__(self, mesh: GapMesh, velocity_a: np.ndarray, velocity_b: np.ndarray | None,
                 options: FlowOptions | None = None, *,
                 body_force: Callable[[np.ndarray], np.ndarray] | None = None,
                 edge_traction: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
                 impose_roll_b: bool = True) -> None:
        self.mesh = mesh
        self.impose_roll_b = bool(impose_roll_b)
        self.options = options or FlowOptions()
        nn, ne = mesh.n_nodes, mesh.n_elements
        self.n_dofs = 2 * nn + 3 * ne
        # numbering along the strip
        col = np.arange(nn) // mesh.n_rows
        key = np.concatenate([np.repeat(2 * col, 2), np.repeat(2 * (2 * (np.arange(ne)
                                                                    // mesh.n_y) + 1) + 1, 3)])
        order = np.argsort(key, kind="stable")
        new = np.empty(self.n_dofs, dtype=np.int64)
        new[order] = np.arange(self.n_dofs)
        velocity_dofs = new[: 2 * nn].reshape(nn, 2)
        pressure_dofs = new[2 * nn:].reshape(ne, 3)
        # Dirichlet dofs: roll A then roll B nodes, (x, y) per node (the order of g)
        self.dirichlet_nodes = (np.concatenate([mesh.roll_a_nodes, mesh.roll_b_nodes])
                                if self.impose_roll_b else mesh.roll_a_nodes.copy())
        stations = np.empty(self.n_dofs)
        stations[velocity_dofs] = col[:, None]
        stations[pressure_dofs] = (2 * (np.arange(ne) // mesh.n_y) + 1.25)[:, None]
        #: the unknowns (``velocity (nodes, 2)``, ``pressure (elements, 3)``), their
        #: stations (already the numbering's order) and the no-slip dofs
        self.dofmap = DofMap.build({"velocity": velocity_dofs, "pressure": pressure_dofs},
                                   stations, velocity_dofs[self.dirichlet_nodes].reshape(-1))
        self.velocity_dofs = velocity_dofs
        self.pressure_dofs = pressure_dofs
        self.dofs = np.concatenate([velocity_dofs[mesh.elements].reshape(ne, 18),
                                    pressure_dofs], axis=1)
        self.dirichlet = self.dofmap.prescribed
        self.rows = self.dofmap.element_rows(self.dofs)
        self.set_wall_velocity(velocity_a, velocity_b)
        # inlet/outlet edge elements
        e_in, e_out = mesh.inlet_elements, mesh.outlet_elements
        self.edge_elements = np.concatenate([e_in, e_out])
        n_in, n_out = e_in.size, e_out.size
        self._edge_side = np.concatenate([np.full(n_in, -1.0), np.full(n_out, 1.0)])
        self._edge_pamb = np.repeat(np.concatenate([np.full(n_in, self.options.p_inlet),
                                                    np.full(n_out, self.options.p_outlet)]
                                                   )[:, None], 3, axis=1)
        self._body_force = body_force
        self._edge_traction = edge_traction
        self._params = {"re": jnp.asarray(float(self.options.re)),
                        "fully_developed": jnp.asarray(
                            1.0 if self.options.outflow == "fully_developed" else 0.0)}
        # sparsity: volume + edge element matrices, identity on Dirichlet rows
        rows_all = np.concatenate([self.rows, self.rows[self.edge_elements]])
        cols_all = np.concatenate([self.dofs, self.dofs[self.edge_elements]])
        self.scatter = build_scatter(rows_all, cols_all, (self.n_dofs, self.n_dofs),
                                     self.dirichlet, self.dirichlet)
        self._ones = np.ones(self.dirichlet.size)
        self._shape_scatter: Any = None
        self._shape_columns: np.ndarray | None = None
        self._cache_bottom: Any = None

    # ---------------------------------------------------------------- state helpers
    def set_wall_velocity(self, velocity_a: np.ndarray, velocity_b: np.ndarray | None) -> None:
        """Set the no-slip nodal velocities (each ``(2 n_x + 1, 2)``; B unused if not imposed)."""
        ncol = self.mesh.n_columns
        va = np.asarray(velocity_a, dtype=float)
        vb = np.zeros((ncol, 2)) if velocity_b is None else np.asarray(velocity_b, dtype=float)
        if va.shape != (ncol, 2) or vb.shape != (ncol, 2):
            raise InputError("velocity", f"wall velocities must have shape ({ncol}, 2)")
        if velocity_b is None and self.impose_roll_b:
            raise InputError("velocity", "roll B's velocity is needed when it is imposed")
        g = np.concatenate([va, vb]) if self.impose_roll_b else va
        self.g = g.reshape(-1)

    def initial_state(self) -> np.ndarray:
        """Zero flow with the wall velocities on the Dirichlet dofs."""
        u = np.zeros(self.n_dofs)
        u[self.dirichlet] = self.g
        return u

    def velocity(self, u: np.ndarray) -> np.ndarray:
        return np.asarray(u)[self.velocity_dofs]

    def pressure_coefficients(self, u: np.ndarray) -> np.ndarray:
        return np.asarray(u)[self.pressure_dofs]

    def element_nodes(self, bottom: np.ndarray | None = None) -> np.ndarray:
        nodes = self.mesh.nodes if bottom is None else self.mesh.nodes_for(np.asarray(bottom))
        return nodes[self.mesh.elements]

    def _data(self, bottom: np.ndarray | None) -> tuple[dict[str, np.ndarray],
                                                         dict[str, np.ndarray]]:
        """Named kernel data of the volume and the end-edge elements (cached per ``bottom``)."""
        key = None if bottom is None else np.asarray(bottom).tobytes()
        if self._cache_bottom is not None and self._cache_bottom[0] == key:
            return self._cache_bottom[1]
        xe = self.element_nodes(bottom)
        if self._body_force is None:
            fq = np.zeros((xe.shape[0], Q2.n_points, 2))
        else:
            xq = np.asarray(map_to_physical(xe, Q2.shape, Q2.dshape)[0])
            fq = np.asarray(self._body_force(xq), dtype=float)
        xb = xe[self.edge_elements]
        if self._edge_traction is None:
            gq = np.zeros((xb.shape[0], 3, 2))
        else:
            s, _ = gauss_legendre(3)
            out_end = self._edge_side[:, None, None] > 0
            tables = [(shape_q2(p), shape_q2_grad(p)[..., 1]) for p in
                      (np.column_stack([np.full(3, side), s]) for side in (-1.0, 1.0))]
            nsh = np.where(out_end, tables[1][0], tables[0][0])  # (n_edge, 3, 9)
            dsh = np.where(out_end, tables[1][1], tables[0][1])
            xq = np.einsum("eqa,eai->eqi", nsh, xb)
            t = np.einsum("eqa,eai->eqi", dsh, xb)
            n = self._edge_side[:, None, None] * np.stack([t[..., 1], -t[..., 0]], axis=-1)
            n = n / np.linalg.norm(n, axis=-1, keepdims=True)
            gq = np.asarray(self._edge_traction(xq, n), dtype=float)
        volume = {"x": xe, "force": fq}
        edge = {"x": xb, "side": self._edge_side, "p_amb": self._edge_pamb, "traction": gq}
        out = (volume, edge)
        self._cache_bottom = (key, out)
        return out

    # ---------------------------------------------------------------- equations
    def element_residuals(self, u: np.ndarray, bottom: np.ndarray | None = None
                          ) -> tuple[np.ndarray, np.ndarray]:
        volume, edge = self._data(bottom)
        rv = _VOLUME.residual(u, self.dofs, volume, self._params)
        rb = _EDGE.residual(u, self.dofs[self.edge_elements], edge, self._params)
        return rv, rb

    def residual(self, u: np.ndarray, bottom: np.ndarray | None = None) -> np.ndarray:
        """Global residual; ``bottom`` moves roll B's boundary nodes (default: the mesh's)."""
        rv, rb = self.element_residuals(u, bottom)
        r = assemble_vector(np.concatenate([rv, rb]),
                            np.concatenate([self.rows, self.rows[self.edge_elements]]),
                            self.n_dofs)
        r[self.dirichlet] = self.dofmap.prescribed_residual(u, self.g)
        return r

    def residual_and_element_jacobians(self, u: np.ndarray, bottom: np.ndarray | None = None
                                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Global residual and the element Jacobians: volume ``(ne, 21, 21)`` and edge
        ``(n_edge, 21, 21)``, rows :attr:`rows` (-1: Dirichlet), columns :attr:`dofs`
        (for a coupled model that assembles them into its own matrix)."""
        volume, edge = self._data(bottom)
        rv, kv = _VOLUME.residual_and_jacobian(u, self.dofs, volume, self._params)
        rb, kb = _EDGE.residual_and_jacobian(u, self.dofs[self.edge_elements], edge,
                                             self._params)
        r = assemble_vector(np.concatenate([rv, rb]),
                            np.concatenate([self.rows, self.rows[self.edge_elements]]),
                            self.n_dofs)
        r[self.dirichlet] = self.dofmap.prescribed_residual(u, self.g)
        return r, kv, kb

    def residual_and_jacobian(self, u: np.ndarray, bottom: np.ndarray | None = None,
                              timings: dict[str, float] | None = None
                              ) -> tuple[np.ndarray, sp.csr_matrix]:
        import time

        t0 = time.perf_counter()
        r, kv, kb = self.residual_and_element_jacobians(u, bottom)
        t1 = time.perf_counter()
        jac = self.scatter.assemble([kv, kb], self._ones)
        t2 = time.perf_counter()
        if timings is not None:
            timings["element_jacobian"] = timings.get("element_jacobian", 0.0) + t1 - t0
            timings["assembly"] = timings.get("assembly", 0.0) + t2 - t1
        return r, jac

    def jacobian(self, u: np.ndarray, bottom: np.ndarray | None = None,
                 timings: dict[str, float] | None = None) -> sp.csr_matrix:
        return self.residual_and_jacobian(u, bottom, timings)[1]

    def spine_chain(self, bottom: np.ndarray | None = None) -> np.ndarray:
        """``d x_(a,i) / d b_(col(a),c)`` at every element node, ``(ne, 9, 2, 2)``.

        Straight spines, ``x_ij = (1 - s_j) b_i + s_j a_i`` with roll A's nodes fixed:
        ``(1 - s_j) I``. A mesh whose spines move otherwise overrides this.
        """
        mesh = self.mesh
        weight = 1.0 - mesh.s[mesh.elements % mesh.n_rows]  # (ne, 9)
        chain = np.zeros(mesh.elements.shape + (2, 2))
        chain[..., 0, 0] = weight
        chain[..., 1, 1] = weight
        return chain

    @property
    def shape_columns(self) -> np.ndarray:
        """``(ne + n_edge, 6)`` bottom-coordinate columns ``2 c + k`` of
        :meth:`shape_element_jacobians` (element column ``c`` = local nodes ``c, c+3, c+6``)."""
        if self._shape_columns is None:
            mesh = self.mesh
            col = mesh.elements // mesh.n_rows  # (ne, 9)
            ecol = col[:, :3]
            if not np.array_equal(col, np.tile(ecol, 3)):
                raise ValueError("local node a must lie on element column a % 3")
            cols = np.stack([2 * ecol, 2 * ecol + 1], axis=-1).reshape(-1, 6)
            self._shape_columns = np.concatenate([cols, cols[self.edge_elements]])
        return self._shape_columns

    def shape_element_jacobians(self, u: np.ndarray, bottom: np.ndarray | None = None
                                ) -> np.ndarray:
        """``d r_e / d b`` per volume and edge element, ``(ne + n_edge, 21, 6)``.

        Each element's nodes move with the bottom nodes of its 3 spine columns
        (:meth:`spine_chain`), so 6 directions per element (column ``c``,
        component ``k``: the nodal tangents ``chain[e, a, :, k]`` on the nodes of
        column ``c``) give the whole shape derivative (one JVP each, JAX).
        Columns: :attr:`shape_columns`.
        """
        volume, edge = self._data(bottom)
        chain = self.spine_chain(bottom)  # (ne, 9, 2, 2)
        on_col = (np.arange(9)[None, :] % 3 == np.arange(3)[:, None]).astype(float)  # (c, a)
        tang = np.einsum("ca,eaik->eckai", on_col, chain).reshape(-1, 6, 9, 2)
        dv = _VOLUME.data_directional("x", tang, u, self.dofs, volume, self._params)
        db = _EDGE.data_directional("x", tang[self.edge_elements], u,
                                    self.dofs[self.edge_elements], edge, self._params)
        return np.concatenate([dv, db])

    def shape_dirichlet(self, bottom: np.ndarray | None = None
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """COO ``(rows, bottom columns, values)`` of ``d (u - g) / d b`` on the Dirichlet
        rows: none here (the wall data do not move with the mesh)."""
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0)

    def shape_derivative(self, u: np.ndarray, db: np.ndarray, bottom: np.ndarray | None = None,
                         mats: np.ndarray | None = None) -> np.ndarray:
        """``(d residual / d bottom) @ db`` without assembling the matrix.

        ``mats``: :meth:`shape_element_jacobians` at the same ``u`` and ``bottom`` if
        the caller has them (a coupled model's Jacobian just computed them).
        """
        if mats is None:
            mats = self.shape_element_jacobians(u, bottom)
        db = np.asarray(db, dtype=float).reshape(-1)
        d = assemble_vector(np.einsum("erc,ec->er", mats, db[self.shape_columns]),
                            np.concatenate([self.rows, self.rows[self.edge_elements]]),
                            self.n_dofs)
        d_rows, d_cols, d_vals = self.shape_dirichlet(bottom)
        np.add.at(d, d_rows, d_vals * db[d_cols])
        return d

    def shape_jacobian(self, u: np.ndarray, bottom: np.ndarray | None = None) -> sp.csr_matrix:
        """``d residual / d bottom`` ``(n_dofs, 2 (2 n_x + 1))``.

        Column ``2 i + c`` is component ``c`` of roll B boundary node ``i``:
        :meth:`shape_element_jacobians` assembled, plus :meth:`shape_dirichlet`.
        """
        mats = self.shape_element_jacobians(u, bottom)
        d_rows, d_cols, d_vals = self.shape_dirichlet(bottom)
        if self._shape_scatter is None:
            self._shape_scatter = build_scatter(
                np.concatenate([self.rows, self.rows[self.edge_elements]]), self.shape_columns,
                (self.n_dofs, 2 * self.mesh.n_columns), d_rows, d_cols)
        return self._shape_scatter.assemble(mats, d_vals)

    # ---------------------------------------------------------------- outputs
    # functions of a state (rollnip.fem._outputs); the methods are kept as shorthands
    def section_fluxes(self, u: np.ndarray, bottom: np.ndarray | None = None) -> np.ndarray:
        """:func:`rollnip.fem._outputs.section_fluxes`."""
        return _outputs.section_fluxes(self, u, bottom)

    def wall_pressure_a(self, u: np.ndarray, bottom: np.ndarray | None = None
                        ) -> tuple[np.ndarray, np.ndarray]:
        """:func:`rollnip.fem._outputs.wall_pressure_a`."""
        return _outputs.wall_pressure_a(self, u, bottom)

    def load_a(self, u: np.ndarray, bottom: np.ndarray | None = None) -> float:
        """:func:`rollnip.fem._outputs.load_a`."""
        return _outputs.load_a(self, u, bottom)

    def wall_force(self, u: np.ndarray, wall: Literal["a", "b"] = "a",
                   bottom: np.ndarray | None = None) -> np.ndarray:
        """:func:`rollnip.fem._outputs.wall_force`."""
        return _outputs.wall_force(self, u, wall, bottom)

    def roll_b_traction(self, u: np.ndarray, bottom: np.ndarray | None = None
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:func:`rollnip.fem._outputs.roll_b_traction`."""
        return _outputs.roll_b_traction(self, u, bottom)

    def nodal_pressure(self, u: np.ndarray, bottom: np.ndarray | None = None) -> np.ndarray:
        """:func:`rollnip.fem._outputs.nodal_pressure`."""
        return _outputs.nodal_pressure(self, u, bottom)

    def admissible(self, bottom: np.ndarray | None = None) -> bool:
        from ._mesh import mesh_is_valid

        nodes = self.mesh.nodes if bottom is None else self.mesh.nodes_for(np.asarray(bottom))
        return mesh_is_valid(nodes, self.mesh.elements)
