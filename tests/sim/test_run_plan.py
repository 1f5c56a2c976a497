"""simulate() reads a run plan resolved once; a resolved scenario takes drawn values as a typed override."""

import inspect

import numpy as np
import pytest

from dobtsmc import load_scenario, simulate
from dobtsmc.errors import ConfigError
from dobtsmc.sim import engine
from dobtsmc.sim.plan import run_plan


@pytest.mark.parametrize(
    "name,sets,controller",
    [
        ("numerical-tracking", ["sim.t_end=1"], "dobtsmc"),
        ("eha-steps", ["sim.t_end=2", "sim.record_every=2"], "dobtsmc"),
        ("numerical", ["sim.t_end=1", "noise.level=[0.01, 0.01]", "sim.delay=1"], "esosmc"),
    ],
)
def test_a_plan_runs_the_same_as_simulate(name, sets, controller):
    sc = load_scenario(name, sets)
    plan = run_plan(sc, controller)
    a, b = engine.run(plan), simulate(sc, controller)
    assert a.equals(b) and a.names == plan.names and a.data.shape == (plan.rows, 1 + len(plan.names))
    assert plan.dt == sc.dt and plan.nsteps == sc.nsteps and plan.every == sc.sections.sim.record_every
    assert np.array_equal(plan.on[: len(sc.switch_on)], sc.switch_on) and len(plan.on) == len(sc.switch_on) + len(
        sc.reference
    )


def test_the_run_reads_the_plan_alone():
    assert "scenario" not in inspect.getsource(engine.run)
    plan = run_plan(load_scenario("eha-steps", ["sim.t_end=2"]), "dobtsmc")
    assert plan.commands.shape == (plan.nsteps + 1,) and plan.commands[-1] == 0.05  # the step at t = 1 s
    assert plan.bound_cols == tuple(1 + plan.names.index(f"plant_{s}") for s in plan.plant.state_names)
    with pytest.raises(ConfigError, match="sim.observer"):
        run_plan(load_scenario("numerical"), "dobtsmc", observer="hybrid")


VALUES = [
    {"noise.seed": 3},
    {"plant.variation": "random", "plant.variation_seed": 11, "noise.seed": 5},
    {"controller.dobtsmc.gain": 20000.0},
    {"sim.t_end": 2.0},
    {"disturbance.delta2": "-1000*sin(t)"},
    {"plant.nominal.m": 9.0},
    {"observer.kalman.bandwidth": 12.0},
    {"reference.r": "0.01*sin(t)"},
]


@pytest.mark.parametrize("values", VALUES)
def test_with_values_is_replace(values):
    sc = load_scenario("eha-position")
    new, full = sc.with_values(values), sc.replace(list(values.items()))
    assert new.data == full.data and new.sections == full.sections and new.plant == full.plant
    for field in ("x0", "p", "pn", "switch_on", "noise_std", "quantum"):
        assert np.array_equal(getattr(new, field), getattr(full, field)), field
    assert new.expressions == full.expressions and new.reference == full.reference and new.nsteps == full.nsteps
    for c in ("tsmc", "esosmc", "dobtsmc"):
        assert np.array_equal(new.spec(c).params(), full.spec(c).params()), c
        assert new.spec(c) == full.spec(c), c


def test_with_values_redoes_only_what_the_keys_feed():
    sc = load_scenario("eha-position")
    drawn = sc.with_values({"plant.variation": "random", "plant.variation_seed": 3, "noise.seed": 9})
    assert drawn.specs is sc.specs and drawn.plant is sc.plant  # the Kalman design and the model kept
    assert not np.array_equal(drawn.p, sc.p) and np.array_equal(drawn.pn, sc.pn)
    assert drawn.sections.noise.seed == 9
    gain = sc.with_values({"controller.dobtsmc.gain": 20000.0})
    assert gain.specs is not sc.specs and gain.plant is sc.plant and gain.spec("dobtsmc").gain == 20000.0
    with pytest.raises(ConfigError, match=r"noise\.sed.*did you mean 'noise\.seed'"):
        sc.with_values({"noise.sed": 1})
    with pytest.raises(ConfigError, match=r"noise\.seed = -1"):
        sc.with_values({"noise.seed": -1})
