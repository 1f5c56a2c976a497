"""The examples in the docstrings run and give what they say."""
import doctest
import importlib

import pytest

MODULES = ["dobtsmc.controllers.spec", "dobtsmc.observers.dob", "dobtsmc.controllers.discrete", "dobtsmc.scenario",
           "dobtsmc.sim.result", "dobtsmc.export.fmu"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    mod = importlib.import_module(name)
    res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
    assert res.attempted > 0, f"{name} has no examples"
    assert res.failed == 0
