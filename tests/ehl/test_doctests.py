"""The examples in the docstrings of rollnip.ehl run and give what they show."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = [
    "rollnip.ehl._coupled", "rollnip.ehl._fields", "rollnip.ehl._liquid", "rollnip.ehl._load",
    "rollnip.ehl._solve",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name: str) -> None:
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS, raise_on_error=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {name}"
