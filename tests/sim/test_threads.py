"""``simulate`` of several controllers runs them at once in threads (runner.run_controllers: the compiled loop
releases the GIL); each run must be what it is alone, bit for bit."""

import where  # tests/where.py: the tests folder and the repository
import os

import numpy as np
import pytest

from dobtsmc import load_scenario, simulate
from dobtsmc.runner import run_controllers

EXAMPLES = os.path.join(where.ROOT, "docs", "examples")


@pytest.mark.parametrize(
    "source, sets",
    [
        # a plant file: its disturbance and reference expressions read by the expression machine, whose
        # stack is in the engine's dc array (a dc shared by the threads gave each run another's numbers)
        (os.path.join(EXAMPLES, "servo.toml"), ["sim.t_end=2", "metrics.window=[1, 2]", 'sim.expressions="auto"']),
        ("numerical-tracking", ["sim.t_end=2"]),  # the compiled expressions
    ],
)
def test_runs_in_threads_are_the_runs_alone(source, sets):
    sc = load_scenario(source, sets)
    alone = {c: simulate(sc, c) for c in sc.controllers}
    for _ in range(3):  # a race shows in some tries, not every one
        together = run_controllers(sc, threads=3)
        for c, res in together.items():
            np.testing.assert_array_equal(res.data, alone[c].data, err_msg=c)
