"""Extrema of nodal profiles between the nodes (pure functions).

* :func:`parabolic_peak`: the vertex of the parabola through a node and its two
  neighbours (the lubrication models' pressure peak);
* :func:`wall_pressure_peak`: the peak of a P1-disc pressure sampled at the nodes of
  Q2 edges (the 2D models' wall pressure);
* :func:`film_minimum`: the minimum of a continuous piecewise-quadratic profile (the
  2D models' film).
"""

from __future__ import annotations

import numpy as np


def parabolic_peak(x: np.ndarray, f: np.ndarray, k: int) -> tuple[float, float]:
    """Position and value of the maximum of the parabola through nodes k-1, k, k+1."""
    if k == 0 or k == x.size - 1:
        return float(x[k]), float(f[k])
    x0, x1, x2 = x[k - 1: k + 2]
    f0, f1, f2 = f[k - 1: k + 2]
    # Newton divided differences
    a1 = (f1 - f0) / (x1 - x0)
    a2 = ((f2 - f1) / (x2 - x1) - a1) / (x2 - x0)
    if a2 >= 0.0:
        return float(x1), float(f1)
    xs = 0.5 * (x0 + x1) - a1 / (2.0 * a2)
    xs = min(max(xs, x0), x2)
    return float(xs), float(f0 + a1 * (xs - x0) + a2 * (xs - x0) * (xs - x1))



def wall_pressure_peak(x: np.ndarray, p: np.ndarray) -> tuple[float, float]:
    """``(x_p_max, p_max)`` of the wall pressure at the nodes of Q2 edges (``2 n + 1``).

    The P1-disc pressure is linear along each element's edge: its nodal profile is
    piecewise linear with vertices at the element ends (nodes ``0, 2, 4, ...``, the two
    elements' values averaged there) and the midpoints on the chords. The peak is the
    vertex of the parabola through the largest element-end value and the neighbouring
    element ends (:func:`rollnip.lubrication._reynolds._parabolic_peak` on the ends).
    Through a node and its neighbouring *midpoints* the estimate jumps by about one node
    spacing when the largest node moves to the next element end (the parabolas through
    two equal end values put the vertex at their middle, so on the ends it is
    continuous). If a midpoint exceeds that value (jumps at the element ends), the
    parabola through the largest node and its neighbours is used, so ``p_max`` is never
    below the largest nodal value.
    """
    x = np.asarray(x, dtype=float)
    p = np.asarray(p, dtype=float)
    xe, pe = x[0::2], p[0::2]
    xs, ps = parabolic_peak(xe, pe, int(np.argmax(pe)))
    if ps < float(np.max(p)):
        xs, ps = parabolic_peak(x, p, int(np.argmax(p)))
    return xs, ps



def film_minimum(x: np.ndarray, h: np.ndarray) -> tuple[float, float]:
    """``(x_h_min, h_min)``: the minimum of a continuous piecewise-quadratic profile.

    ``h`` at the nodes of Q2 edges (element ``e``: nodes ``2e, 2e + 1, 2e + 2``): the
    smallest of the minima over every element of the parabola through the element's
    own three nodes (:func:`rollnip.lubrication._reynolds._parabolic_peak` of ``-h``
    centred on the midpoints, the vertex clipped to the element) and the nodal values.
    Where the film has a kink at an element end (both neighbours rise, as at the
    exit constriction of the coarse mesh) the minimum is that node: the parabola
    through the node and its neighbouring midpoints would dip below every nodal
    value there (measured at the coarse base case: 2.82e-3 against the discrete
    minimum 2.968e-3). The film can also dip between the nodes of an element that
    does not hold the smallest node (coarse, H0/R = -1.6e-3: 3.198e-3 against the
    smallest nodal film 3.233e-3).
    """
    x = np.asarray(x, dtype=float)
    h = np.asarray(h, dtype=float)
    k = int(np.argmin(h))
    best = (float(x[k]), float(h[k]))
    for m in range(1, h.size - 1, 2):
        xm, neg = parabolic_peak(x, -h, m)
        if -neg < best[1]:
            best = (xm, -neg)
    return best
