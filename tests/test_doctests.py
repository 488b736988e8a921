"""The examples in rollnip's docstrings run and give what they show."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = [
    "rollnip._case", "rollnip._models", "rollnip.numerics.progress", "rollnip.numerics.linear",
    "rollnip.numerics.threads",
    "rollnip.fem._assembly", "rollnip.fem._compiled", "rollnip.fem._dofs",
    "rollnip.fem._element", "rollnip.fem._forms", "rollnip.fem._io",
    "rollnip.fem._mesh",
    "rollnip.fem._navier_stokes", "rollnip.fem._rigid",
    "rollnip.cover._christensen", "rollnip.cover._laws", "rollnip.cover._rolling",
    "rollnip.ehl._coupled", "rollnip.ehl._fields", "rollnip.ehl._liquid", "rollnip.ehl._load",
    "rollnip.ehl._solve",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name: str) -> None:
    if name.startswith(("rollnip.fem", "rollnip.cover", "rollnip.ehl")):
        pytest.importorskip("jax")
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS, raise_on_error=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {name}"
