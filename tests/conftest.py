import os

import pytest

from dobtsmc import load_scenario, simulate

HERE = os.path.dirname(__file__)


@pytest.fixture(scope="session")
def numerical_runs():
    """The paper's Section 4.1 setup, all three controllers, simulated once per session."""
    sc = load_scenario("numerical")
    return sc, {c: simulate(sc, c) for c in ("tsmc", "esosmc", "dobtsmc")}
