"""The worked examples in the docstrings (published values) run as doctests."""

from __future__ import annotations

import doctest

import hydroact.physics


def test_physics_doctests() -> None:
    # numba dispatchers hide docstrings from doctest's finder; check each function
    failures = 0
    attempted = 0
    for name in hydroact.physics.__all__:
        fn = getattr(hydroact.physics, name)
        finder = doctest.DocTestFinder()
        for test in finder.find(fn.py_func, name, globs=vars(hydroact.physics)):
            r = doctest.DocTestRunner().run(test)
            failures += r.failed
            attempted += r.attempted
    assert attempted >= 2
    assert failures == 0
