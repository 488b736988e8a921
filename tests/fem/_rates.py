"""Fitted convergence rates as a table (as scikit-fem's convergence test classes do).

A :class:`Rate` row names what converges, how its errors are measured for a
sequence of refinement parameters, and the expected slope of log(error) against
log(parameter) for each measured quantity; :func:`check_rate` fits and checks.
A new case is one row, usually a new parameter set or option of an existing
error function. Tables: ``tests/fem/test_manufactured.py`` (the liquid),
``tests/cover/test_rates.py`` (the cover).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pytest

Errors = Callable[[np.ndarray], dict[str, np.ndarray]]


@dataclass(frozen=True)
class Rate:
    """One row of a rate table.

    ``errors(parameters) -> {quantity: errors}``: errors against an exact solution at
    every parameter, or differences of successive solutions (one fewer; a difference
    belongs to the coarser parameter). ``rates``: quantity -> ``(low, high)`` bounds of
    the fitted slope. ``finest``: quantity -> bound of its last error. ``check``:
    further assertions on the returned dict (which may carry more than the errors).
    """

    name: str
    errors: Errors
    parameters: tuple[float, ...]
    rates: dict[str, tuple[float, float]]
    finest: dict[str, float] = field(default_factory=dict)
    check: Callable[[dict[str, np.ndarray]], None] | None = None
    slow: bool = False

    def param(self) -> object:
        marks = [pytest.mark.slow] if self.slow else []
        return pytest.param(self, id=self.name, marks=marks)


def fitted_rate(parameters: np.ndarray, errors: np.ndarray) -> float:
    """Least-squares slope of ``log(errors)`` against ``log(parameters)``."""
    p = np.asarray(parameters, dtype=float)[: np.size(errors)]
    return float(np.polyfit(np.log(p), np.log(np.asarray(errors, dtype=float)), 1)[0])


def check_rate(row: Rate) -> None:
    """Measure the row's errors, fit each rate and check it and the finest errors."""
    params = np.asarray(row.parameters, dtype=float)
    out = row.errors(params)
    for quantity, (low, high) in row.rates.items():
        err = np.asarray(out[quantity], dtype=float)
        assert err.size >= 2 and np.all(err > 0), (quantity, err)
        rate = fitted_rate(params, err)
        assert low < rate < high, (row.name, quantity, rate, err)
    for quantity, bound in row.finest.items():
        assert float(np.asarray(out[quantity])[-1]) < bound, (row.name, quantity, out[quantity])
    if row.check is not None:
        row.check(out)


ANY = math.inf  # an open upper bound: "at least this rate"
