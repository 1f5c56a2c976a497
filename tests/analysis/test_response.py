"""Step and disturbance responses (analysis/response.py, analysis/metrics.py) against closed forms, and on a
held-out tracking run: a third-order DC motor (docs/examples/servo.py) with a steps reference and a load step.
"""

from __future__ import annotations

import where  # tests/where.py: the tests folder and the repository
import json
import math
import os

import numpy as np
import pytest
from scipy.optimize import brentq

from dobtsmc.analysis import response

EXAMPLES = os.path.join(where.TESTS, "..", "docs", "examples")


def _second_order(zeta, wn):
    """The unit step response of wn^2 / (s^2 + 2 zeta wn s + wn^2), zeta < 1 (a closed form)."""
    wd = wn * math.sqrt(1 - zeta**2)
    return lambda t: 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t))


@pytest.mark.parametrize("zeta", [0.2, 0.5, 0.7])
def test_a_second_order_step_gives_its_closed_form_overshoot_and_rise_time(zeta):
    wn, dt = 3.0, 1e-4
    y = _second_order(zeta, wn)
    t = np.arange(0.0, 10.0, dt)
    over = response.overshoot(y(t), 1.0, 1.0)
    assert over == pytest.approx(math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)), abs=1e-7)  # at t = pi / wd
    # 10-90 %: the first crossings of 0.1 and 0.9, found on the closed form by a root finder
    wd = wn * math.sqrt(1 - zeta**2)
    t10 = brentq(lambda s: y(s) - 0.1, 0.0, math.pi / wd)
    t90 = brentq(lambda s: y(s) - 0.9, 0.0, math.pi / wd)
    assert response.rise_time(t, y(t), 0.0, 1.0) == pytest.approx(t90 - t10, abs=1e-8)  # linear interpolation
    # the same step downwards, from 2 to 1: the same rise time and overshoot
    assert response.rise_time(t, 2 - y(t), 2.0, 1.0) == pytest.approx(t90 - t10, abs=1e-8)
    assert response.overshoot(2 - y(t), 1.0, -1.0) == pytest.approx(over, abs=1e-12)


def test_a_first_order_step_rises_in_tau_ln_9_without_overshoot():
    tau, dt = 0.4, 1e-4
    t = np.arange(0.0, 5.0, dt)
    y = 1 - np.exp(-t / tau)
    assert response.rise_time(t, y, 0.0, 1.0) == pytest.approx(tau * math.log(9.0), abs=1e-7)
    assert response.overshoot(y, 1.0, 1.0) == 0.0
    assert math.isnan(response.rise_time(t[:10], y[:10], 0.0, 1.0))  # 90 % not reached


def test_the_integrals_of_an_exponential_are_its_closed_forms():
    tau, T, dt = 0.5, 3.0, 1e-3
    t = np.arange(0.0, T + dt / 2, dt)
    e = -np.exp(-t / tau)  # |e| = e^(-t/tau): the sign does not matter
    q = math.exp(-T / tau)

    def trap(df0, dfT):  # the trapezoidal rule's error, h^2 / 12 |f'(T) - f'(0)| (Euler-Maclaurin), with 2 % slack
        return 1.02 * dt**2 / 12 * abs(dfT - df0)

    assert response.iae(t, e) == pytest.approx(tau * (1 - q), abs=trap(-1 / tau, -q / tau))
    assert response.ise(t, e) == pytest.approx(tau / 2 * (1 - q * q), abs=trap(-2 / tau, -2 * q * q / tau))
    itae = tau**2 * (1 - q * (1 + T / tau))
    assert response.itae(t, e) == pytest.approx(itae, abs=trap(1.0, q * (1 - T / tau)))
    # a held input: sum u_k^2 dt is exact for the held signal: a geometric series
    u = np.exp(-t / tau)
    r = math.exp(-2 * dt / tau)
    n = t.size
    assert response.control_energy(t, u, T + dt) == pytest.approx(dt * (1 - r**n) / (1 - r), rel=1e-12)


def test_events_end_a_response():
    import dataclasses

    from dobtsmc import load_scenario
    from dobtsmc.scenario.sections import DisturbanceSection, ReferenceSection

    dist = DisturbanceSection({"d1": "sin(t)", "d2": "1", "d3": "0"}, {"d1": 2.5, "d2": 0.0, "d3": 3.0})
    ref = ReferenceSection("steps", steps=((1.0, 0.5), (4.0, 0.0)), bandwidth=5.0)
    data = dataclasses.replace(load_scenario("numerical").sections, disturbance=dist, reference=ref)
    assert response.switch_ons(data, 10.0) == [(2.5, "d1")]  # d2 is on from the start, d3 is 0
    times = response.event_times(data, 10.0)
    assert times == [1.0, 2.5, 4.0]
    assert response.next_event(times, 1.0) == 2.5 and response.next_event(times, 4.0) == math.inf


# ----------------------------------------------------------------------------- a held-out tracking run
STEPS = [[0.5, 0.3], [6.0, -0.2]]
LOAD_ON = 2.5  # the load torque switches on during the first step


@pytest.fixture(scope="module")
def motor(tmp_path_factory):
    """The servo arm following two prefiltered steps, its load torque switched on during the first."""
    from dobtsmc.runner import simulate_to_folder

    out = tmp_path_factory.mktemp("motor") / "run"
    sets = [
        "plant.x0=[0, 0, 0]",
        f"reference.steps={json.dumps(STEPS)}",
        "reference.bandwidth=10.0",
        f"disturbance.d2_on={LOAD_ON}",
        "disturbance.d2='2'",  # a load step (rad/s^2)
        "metrics.settle_until=[]",
        "metrics.settle_band=0.005",
        "sim.t_end=9.0",
    ]
    metrics = simulate_to_folder(
        os.path.join(EXAMPLES, "servo.toml"), controllers=["dobtsmc"], sets=sets, out=str(out), plots=False
    )
    from dobtsmc import SimulationResult

    return SimulationResult.from_parquet(str(out / "dobtsmc.parquet")), metrics["dobtsmc"], out


def test_the_switching_part_has_the_units_of_x_n_prime_in_the_parquet_metadata(motor):
    import pyarrow.parquet as pq

    res, m, out = motor
    schema = pq.read_schema(out / "dobtsmc.parquet")
    units = {f.name: (f.metadata or {}).get(b"units", b"").decode() for f in schema}
    # u = g^-1 (u_eq + u_n): u_n adds to x3' (rad/s^3); v = u_n' + T u_n in rad/s^4; u itself in volts
    assert units["un"] == "rad/s^3" and units["v"] == "rad/s^4" and units["u"] == "V"
    assert units["sigma"] == "rad/s^3" and units["sgn_used"] == "1"
    assert units["d2"] == units["d2_hat"] == "rad/s^2"  # channel 2: x2' = x3 + d2
    assert m["units"]["d1_error_band"] == "rad/s^2"  # the observed channel's (2) disturbance, not x1's per second
    assert m["units"]["u_energy"] == "V^2 s" and m["units"]["e1_iae"] == "rad s" and m["units"]["e1_itae"] == "rad s^2"


def test_the_first_steps_overshoot_is_the_steps_own_not_the_load_kicks(motor):
    res, m, _ = motor
    t, x1 = res.t, res["x1"]
    first = m["steps"][0]
    assert first["t_end"] == LOAD_ON  # the step's metrics end where the load switches on
    own = max(0.0, float((x1[(t >= 0.5) & (t < LOAD_ON)] - 0.3).max()))
    with_kick = max(0.0, float((x1[(t >= 0.5) & (t < 6.0)] - 0.3).max()))
    assert first["overshoot"] == pytest.approx(own, abs=0, rel=1e-15)
    assert with_kick > 10 * own + 1e-3  # the load kick would have been counted as the step's overshoot
    (event,) = m["events"]
    assert event["t"] == LOAD_ON and event["input"] == "d2" and event["t_end"] == 6.0
    span = (t >= LOAD_ON) & (t < 6.0)
    err = np.abs(res["e1"][span])
    assert event["peak"] == float(err.max()) > 5e-3  # beyond metrics.settle_band: it has to recover
    last_out = np.flatnonzero(err > 5e-3)[-1]
    assert event["recovery_time_s"] == pytest.approx(t[span][last_out + 1] - LOAD_ON, abs=1e-12)
    assert m["steps"][1]["t"] == 6.0 and m["steps"][1]["t_end"] == 9.0


def test_a_step_band_as_a_fraction_of_the_step(motor):
    from dobtsmc.analysis.metrics import step_metrics

    res, m, _ = motor
    data = json.loads(json.dumps(res.scenario))
    data["metrics"]["step_settle_fraction"] = 0.02  # 2 % of each step: 6 mm for the first, 10 mm for the second
    res2 = type(res)(res.data, res.names, res.controller, data)
    steps = step_metrics(res2, STEPS)
    x1, t = res["x1"], res.t
    for (t0, v), prev, st in zip(STEPS, (0.0, 0.3), steps):
        band = 0.02 * abs(v - prev)
        span = (t >= t0) & (t < st["t_end"])
        out = np.flatnonzero(np.abs(x1[span] - v) > band)
        want = t[span][out[-1] + 1] - t0 if out.size else 0.0  # reach and stay ...
        assert t[span][-1] - t0 - want >= data["metrics"]["settle_dwell"]  # ... for at least the dwell
        assert st["settle_command_s"] == pytest.approx(want, abs=1e-12)
    assert steps[0]["settle_command_s"] != m["steps"][0]["settle_command_s"]  # the absolute 3 mm band differs
