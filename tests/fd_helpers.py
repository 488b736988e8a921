"""Central-difference derivatives, as the Jacobian tests compare them with exact ones."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def central_difference_jacobian(residual: Callable[[np.ndarray], np.ndarray], x: np.ndarray,
                                step: float | None = 1e-6, *, rel_step: float | None = None,
                                floor: float = 1e-6) -> np.ndarray:
    """``d residual / d x`` column by column, ``(r(x + h e_j) - r(x - h e_j)) / 2h``.

    ``h = step``, or with ``rel_step`` ``h = rel_step * max(|x_j|, floor)`` per unknown.
    """
    x = np.asarray(x, dtype=float)
    cols = []
    for j in range(x.size):
        h = rel_step * max(abs(x[j]), floor) if rel_step is not None else float(step)
        e = np.zeros(x.size)
        e[j] = h
        cols.append((residual(x + e) - residual(x - e)) / (2.0 * h))
    return np.column_stack(cols)
