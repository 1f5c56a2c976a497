import os
import signal

import pytest

from dobtsmc import load_scenario, simulate
from documented import DocumentedScripts

HERE = os.path.dirname(__file__)

# A test suite started in the background by a non-interactive shell (`cmd &`, nohup) inherits
# SIGINT *ignored*, and Python then installs no KeyboardInterrupt handler, neither here nor in
# the subprocesses the Ctrl-C tests start (an ignored signal stays ignored across exec).  Those
# tests are about how dobtsmc answers Ctrl-C, so give this process Python's own handler: a
# handled signal is reset to the default in every child on exec.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(scope="session")
def numerical_runs():
    """The paper's Section 4.1 setup, all three controllers, simulated once per session."""
    sc = load_scenario("numerical")
    return sc, {c: simulate(sc, c) for c in ("tsmc", "esosmc", "dobtsmc")}


@pytest.fixture(scope="session")
def documented_scripts(tmp_path_factory):
    """The docs' commands that two tests check (tests/documented.py, :data:`SHARED_COMMANDS`), each run once per
    session: :class:`DocumentedScripts` in a folder every xdist worker of the session shares."""
    base = tmp_path_factory.getbasetemp()
    root = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "documented-scripts"
    root.mkdir(exist_ok=True)
    return DocumentedScripts(root)
