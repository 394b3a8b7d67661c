"""The ``>>>`` examples in the package's docstrings run and print what they say."""
from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import eyelens

MODULES = sorted(m.name for m in pkgutil.walk_packages(eyelens.__path__, "eyelens.") if not m.name.endswith("_core"))


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    mod = importlib.import_module(name)
    res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, verbose=False)
    assert res.failed == 0, f"{res.failed} of {res.attempted} examples in {name} failed (run python -m doctest -v)"


def test_there_are_examples():
    """Guards against the test above passing because nothing was collected."""
    finder = doctest.DocTestFinder()
    n = sum(len(t.examples) for m in MODULES for t in finder.find(importlib.import_module(m)))
    assert n >= 10, n
