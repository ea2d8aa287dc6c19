"""Every docstring example in the package runs as a test, so examples cannot rot."""

import doctest
import importlib
import pkgutil

import pytest

import bridges

MODULES = [
    importlib.import_module(info.name)
    for info in pkgutil.walk_packages(bridges.__path__, prefix="bridges.")
]
EXAMPLES = [test for module in MODULES for test in doctest.DocTestFinder().find(module)
            if test.examples]


def test_the_package_has_docstring_examples():
    assert EXAMPLES


@pytest.mark.parametrize("example", EXAMPLES, ids=[test.name for test in EXAMPLES])
def test_docstring_example(example):
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    runner.run(example)
    assert runner.failures == 0, f"{example.name} failed, see the output above"
