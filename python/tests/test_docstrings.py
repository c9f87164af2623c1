"""The examples in the docstrings run and print what they claim (doctest)."""

import doctest

import numpy as np
import pytest

import paboc

# Docstrings whose examples are complete (the others show fragments on a `r`).
DOCUMENTED = [paboc, paboc.Scenario, paboc.check, paboc.design, paboc.run, paboc.solve_care, paboc.SignedDigraph]


@pytest.mark.parametrize("obj", DOCUMENTED, ids=lambda o: getattr(o, "__name__", str(o)))
def test_docstring_examples(obj):
    finder = doctest.DocTestFinder(recurse=False)
    tests = finder.find(obj, globs={"paboc": paboc, "np": np})
    examples = sum(len(t.examples) for t in tests)
    assert examples > 0, "no examples found"
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    for t in tests:
        runner.run(t)
    res = runner.summarize(verbose=False)
    assert res.failed == 0, f"{res.failed} of {res.attempted} examples failed (output above)"
