"""Method of manufactured solutions on a curved mapped mesh: optimal Q2/P1-disc rates."""

from __future__ import annotations

import numpy as np

from ._mms import errors, solve_mms


def test_manufactured_solution_converges_at_rates_3_2_2_on_curved_mesh():
    ns = np.array([4, 8, 16])
    errs = []
    for n in ns:
        prob, res = solve_mms(int(n), re=1.0)
        assert res.converged
        errs.append(errors(prob, res.x))
    e = np.array(errs)
    h = 1.0 / ns
    slope_v, slope_h1, slope_p = (np.polyfit(np.log(h), np.log(e[:, k]), 1)[0] for k in range(3))
    assert 2.8 < slope_v < 3.3, slope_v
    assert 1.85 < slope_h1 < 2.2, slope_h1
    assert 1.85 < slope_p < 2.3, slope_p
