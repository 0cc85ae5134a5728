"""Every docstring example of the core runs: doctest over each module of ``polyprims``, imported as such."""

import doctest
import importlib
import pkgutil

import pytest

import polyprims

MODULES = sorted(
    m.name for m in pkgutil.walk_packages(polyprims.__path__, "polyprims.") if m.name != "polyprims.__main__"
)


@pytest.mark.parametrize("name", ["polyprims", *MODULES])
def test_docstring_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {name} (output above)"
