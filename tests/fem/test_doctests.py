"""The examples in the docstrings of rollnip.fem run and give what they show."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = [
    "rollnip.fem._assembly", "rollnip.fem._element", "rollnip.fem._io", "rollnip.fem._mesh",
    "rollnip.fem._navier_stokes", "rollnip.fem._rigid", "rollnip.numerics.linear",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name: str) -> None:
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS, raise_on_error=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {name}"
