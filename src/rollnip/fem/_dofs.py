r"""The unknowns of a discrete problem and its prescribed values: one convention.

Every problem of the 2D model (the liquid, the cover, the coupled nip) describes its
unknowns with a :class:`DofMap`:

* **every unknown is in the state vector**: a field's values are
  ``state[dofmap.fields[name]]`` (an index array shaped like the field: velocity
  ``(nodes, 2)``, pressure ``(elements, 3)``, ...);
* **a prescribed unknown keeps its row** as ``u_i - g_i = 0`` (an identity row of the
  Jacobian; :meth:`DofMap.element_rows` drops the element contributions to it), so a
  state vector always holds every field, a prescribed value may depend on the
  problem's parameters (the liquid's sliding roll-A nodes), and a coupled problem
  is the concatenation of its parts (:meth:`DofMap.stack`);
* **a station key per unknown** (its node column along the strip, fractional keys
  break ties): sorting by it (:meth:`DofMap.band_order`) makes the Jacobian of a
  strip a narrow band, which the direct solver factorises in its natural order.

Example: two 1D linear elements on nodes 0-1-2, node 0 prescribed:

>>> import numpy as np
>>> m = DofMap.build({"u": np.arange(3)[:, None]}, stations=np.arange(3.0),
...                  prescribed=np.array([0]))
>>> m.n, m.element_rows(np.array([[0, 1], [1, 2]])).tolist()
(3, [[-1, 1], [1, 2]])
>>> m.prescribed_residual(np.array([5.0, 1.0, 2.0]), np.array([4.0]))
array([1.])
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["DofMap"]


@dataclass(frozen=True)
class DofMap:
    """Unknowns of a problem: named fields, station keys and the prescribed unknowns.

    ``n`` the size of the state; ``fields[name]`` the state indices of a field (any
    shape); ``stations (n,)`` the station key of every unknown; ``prescribed`` the
    indices of the prescribed unknowns, in the order of the problem's prescribed
    values (the values are the problem's, since they may move with its parameters).
    Build with :meth:`build` (checks that the fields cover ``0..n-1`` once each).
    """

    n: int
    fields: Mapping[str, np.ndarray]
    stations: np.ndarray
    prescribed: np.ndarray

    @classmethod
    def build(cls, fields: Mapping[str, np.ndarray], stations: np.ndarray,
              prescribed: np.ndarray | Sequence[int] = ()) -> DofMap:
        """A checked map: the fields' indices are a permutation of ``0..n-1``."""
        fields = {k: np.asarray(v, dtype=np.int64) for k, v in fields.items()}
        every = np.sort(np.concatenate([v.reshape(-1) for v in fields.values()]))
        n = int(every.size)
        if not np.array_equal(every, np.arange(n)):
            raise ValueError("the fields must number the unknowns 0..n-1 once each")
        stations = np.asarray(stations, dtype=float)
        if stations.shape != (n,):
            raise ValueError(f"need one station key per unknown ({n}), got {stations.shape}")
        fixed = np.asarray(prescribed, dtype=np.int64).reshape(-1)
        if fixed.size and (fixed.min() < 0 or fixed.max() >= n):
            raise ValueError(f"prescribed unknowns must be in [0, {n})")
        if np.unique(fixed).size != fixed.size:
            raise ValueError("an unknown is prescribed twice")
        return cls(n, fields, stations, fixed)

    @property
    def is_prescribed(self) -> np.ndarray:
        """``(n,)`` True where the unknown is prescribed."""
        mask = np.zeros(self.n, dtype=bool)
        mask[self.prescribed] = True
        return mask

    def element_rows(self, dofs: np.ndarray) -> np.ndarray:
        """Element row indices with the prescribed rows dropped (-1): what element
        residuals and Jacobians assemble into (the prescribed rows are ``u - g``)."""
        dofs = np.asarray(dofs)
        return np.where(self.is_prescribed[dofs], -1, dofs)

    def prescribed_residual(self, state: np.ndarray, values: np.ndarray) -> np.ndarray:
        """The prescribed rows ``u_p - g`` of the residual."""
        return np.asarray(state)[self.prescribed] - np.asarray(values)

    def field(self, state: np.ndarray, name: str) -> np.ndarray:
        """The values of field ``name`` in ``state`` (shaped like the field)."""
        return np.asarray(state)[self.fields[name]]

    def band_order(self) -> np.ndarray:
        """Permutation of the unknowns by station (stable): new position ``k`` holds
        unknown ``band_order()[k]``."""
        return np.argsort(self.stations, kind="stable")

    @staticmethod
    def stack(parts: Mapping[str, DofMap], tie_break: float = 0.5) -> DofMap:
        """The unknowns of a coupled problem: the parts' states one after the other.

        Field ``"part.name"`` is part's field ``name`` at its offset; part ``k``'s
        station keys get ``k * tie_break`` added (keep ``tie_break <= 1 / len(parts)``
        below the spacing of the keys), so within a station the parts keep their order
        in the band.
        """
        fields: dict[str, np.ndarray] = {}
        stations, prescribed = [], []
        offset = 0
        for k, (part, m) in enumerate(parts.items()):
            for name, idx in m.fields.items():
                fields[f"{part}.{name}"] = idx + offset
            stations.append(m.stations + k * tie_break)
            prescribed.append(m.prescribed + offset)
            offset += m.n
        return DofMap.build(fields, np.concatenate(stations), np.concatenate(prescribed))
