"""simulate() reads a run plan resolved once; a resolved scenario takes drawn values as a typed override."""

import inspect
import json
import os

import numpy as np
import pytest

import where  # tests/where.py: the tests folder and the repository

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
    assert plan.bounds.shape == (len(plan.plant.state_names),)  # one per physical state: the loop's beyond() reads N_P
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
    {"sim.record_every": 2, "metrics.settle_band": 1e-3},
    {"plant.x0": [0.001, 0.0, 0.0, 0.0], "noise.level": [1e-6, 0.0, 1.0, 1.0]},
    {"controller.run": ["tsmc"], "description": "drawn"},
]


@pytest.mark.parametrize("values", VALUES)
def test_with_values_is_replace(values):
    sc = load_scenario("eha-position")
    new, full = sc.with_values(values), sc.replace(list(values.items()))
    _same_scenario(new, full)


SERVO = os.path.join(where.ROOT, "docs", "examples", "servo.toml")
USER_VALUES = [
    {"plant.variation_seed": 7, "noise.seed": 4},
    {"plant.params.J": 0.011, "disturbance.d3_on": 1.0},
    {"plant.x0": [0.2, 0.0, 0.0]},
    {"plant.nominal.K": 0.25},
]


@pytest.mark.parametrize("values", USER_VALUES)
def test_with_values_is_replace_for_a_user_plant(values):
    sc = load_scenario(SERVO, [("plant.variation", "random"), ("plant.variance.J", "10%")])
    _same_scenario(sc.with_values(values), sc.replace(list(values.items())))


def test_with_values_refuses_what_replace_refuses_with_the_same_message():
    sc = load_scenario(SERVO, [("plant.variation", "random")])
    for values in ({"plant.x0": [1.0, 2.0]}, {"noise.seed": 1.5}, {"plant.params.J": "x"}, {"plant.Jj": 1.0}):
        with pytest.raises(ConfigError) as fast:
            sc.with_values(values)
        with pytest.raises(ConfigError) as full:
            sc.replace(list(values.items()))
        assert str(fast.value) == str(full.value)


def _same_scenario(new, full):
    """Equal scenarios, the data in the same key order (a result stores them as JSON)."""
    assert json.dumps(new.data) == json.dumps(full.data)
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
    for kept in ("sim", "disturbance", "reference", "controller", "metrics"):  # sections the keys do not feed
        assert getattr(drawn.sections, kept) is getattr(sc.sections, kept), kept
    assert drawn.sections.plant is not sc.sections.plant and drawn.sections.noise is not sc.sections.noise
    assert not np.array_equal(drawn.p, sc.p) and np.array_equal(drawn.pn, sc.pn)
    assert drawn.sections.noise.seed == 9
    plain = load_scenario("numerical")
    moved = plain.with_values({"plant.x0": [0.5, 0.1], "noise.level": [1e-3, 1e-3]})
    assert moved.specs is plain.specs  # no sensor set: x0 and the noise feed no spec
    _same_scenario(moved, plain.replace([("plant.x0", [0.5, 0.1]), ("noise.level", [1e-3, 1e-3])]))
    sensed = load_scenario("eha-position")
    assert any(s.measured for s in sensed.specs.values())
    assert sensed.with_values({"plant.x0": [0.01, 0.0, 0.0, 0.0]}).specs is not sensed.specs  # the estimator's design
    channels = plain.with_values({"plant.mismatched_channels": []})
    assert channels.specs is not plain.specs
    gain = sc.with_values({"controller.dobtsmc.gain": 20000.0})
    assert gain.specs is not sc.specs and gain.plant is sc.plant and gain.spec("dobtsmc").gain == 20000.0
    with pytest.raises(ConfigError, match=r"noise\.sed.*did you mean 'noise\.seed'"):
        sc.with_values({"noise.sed": 1})
    with pytest.raises(ConfigError, match=r"noise\.seed = -1"):
        sc.with_values({"noise.seed": -1})


def test_a_result_carries_the_sections_of_its_run():
    from dobtsmc.scenario import read_sections

    sc = load_scenario(SERVO, [("sim.t_end", 0.5), ("metrics.window", [])]).with_values(
        {"noise.seed": 2, "metrics.settle_band": 0.01}
    )
    res = simulate(sc, "dobtsmc")
    assert res.sections is sc.sections and res.sections == read_sections(res.scenario)
