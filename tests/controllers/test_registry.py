"""The controller registry: one row per controller, held to the runs.

A row of controllers/params.py that a controller kind does not list in its ``reads`` must change
nothing in that controller's run (bit for bit), and the rows only some kinds read must change
theirs; the registry refuses a kind that reads an unknown row and a row no kind reads; the
consumers (the spec, the scenario, ``dobtsmc check``, studies, recipes) take their names from it.
"""

import numpy as np
import pytest

from dobtsmc import load_scenario, simulate
from dobtsmc.controllers import registry
from dobtsmc.controllers.params import PARAMS
from dobtsmc.errors import ConfigError, SimulationDiverged

# a valid value other than the numerical scenario's, for each row some kinds do not read
OTHER = {
    "alpha": "controller.alpha=[0.4, 0.7]",
    "dob_L": "observer.dob.L=7.0",
    "dob_lambda": "observer.dob.lambda=[4.0, 9.0, 5.0]",
    "dob_mu": "observer.dob.mu=[12.0, 5.0, 1.5]",
    "kalman_dob": "observer.kalman.replace_dob=true",
    "eso_a1": "observer.eso.a1=25.0",
    "eso_a2": "observer.eso.a2=10.0",
    "eso_b": "observer.eso.b=15.0",
    "c": "controller.c=[4.0, 6.0]",
    "T": "controller.T=0.2",
    "gain": "controller.gain=3.5",
    "sign": "controller.sign=exact",
    "sign_lag": "controller.sign_lag=2",
    "compensate": "controller.compensate_matched=true",
    "dob2_L": "observer.dob2.L=6.0",
    "dob2_lambda": "observer.dob2.lambda=[5.0, 10.0, 5.0]",
    "dob2_mu": "observer.dob2.mu=[15.0, 5.0, 1.5]",
    "kp": "controller.kp=2.0",
    "ki": "controller.ki=3.0",
    "kd": "controller.kd=0.5",
    "pid_filter": "controller.pid_filter=5.0",
    "pid_crossover": "controller.pid_crossover=1500.0",
    "pid_margin": "controller.pid_margin=50.0",
    "feedforward": "controller.feedforward=true",
}
# rows that act only with another setting (a sensor set's estimator, eq. (32)'s observer in use, gains by hand)
DORMANT = {"kalman_dob", "dob2_L", "dob2_lambda", "dob2_mu", "pid_filter"}
BASE = ["sim.t_end=5.5"]  # past the mismatched disturbance's switch-on at 5 s


def _run(name, extra=()):
    try:
        res = simulate(load_scenario("numerical", BASE + [f"controller.run=[{name!r}]"] + list(extra)), name)
    except SimulationDiverged as exc:  # (a PID gain given by hand beside the rule's two: a different run)
        return ("diverged", str(exc)), None
    return res.names, res.data


def _same(a, b):
    return a[0] == b[0] and (
        a[1] is b[1] or (a[1] is not None and b[1] is not None and np.array_equal(a[1], b[1], equal_nan=True))
    )


# the rows every controller reads: the loop around the law (written out here, not derived)
LOOP = {
    "Ts", "obs_substeps", "u_limit", "feedback", "out_L", "out_lambda", "out_mu", "measured", "estimator",
    "kalman_q", "kalman_bw", "kalman_keep", "reference", "ref_bandwidth", "u_rate_limit",
}  # fmt: skip


def test_the_rows_each_controller_reads():
    assert set(registry.common()) == LOOP
    smc = LOOP | {"c", "T", "gain", "sign", "sign_lag", "compensate", "dob2_L", "dob2_lambda", "dob2_mu"}
    assert set(registry.reads("tsmc")) == smc | {"alpha"}
    assert set(registry.reads("esosmc")) == smc | {"channels", "eso_a1", "eso_a2", "eso_b"}
    assert set(registry.reads("dobtsmc")) == smc | {"alpha", "channels", "dob_L", "dob_lambda", "dob_mu", "kalman_dob"}
    pid = {"kp", "ki", "kd", "pid_filter", "pid_crossover", "pid_margin", "feedforward", "pid_gains"}
    assert set(registry.reads("pid")) == LOOP | pid
    assert sorted({f for k in registry.KINDS for f in registry.reads(k.name)}) == sorted(p.field for p in PARAMS)
    assert set(OTHER) == {p.field for p in PARAMS} - set.intersection(
        *map(set, map(registry.reads, registry.NAMES))
    ) - {"channels", "pid_gains"}


@pytest.mark.parametrize("name", registry.NAMES)
def test_a_row_a_controller_does_not_read_changes_nothing_in_its_run_and_its_own_rows_do(name):
    base = _run(name)
    reads = registry.reads(name)
    for field, setting in OTHER.items():
        changed = not _same(_run(name, [setting]), base)
        if field not in reads:
            assert not changed, (name, field)
        elif field not in DORMANT:
            assert changed, (name, field)


def test_the_kernel_mode_and_the_names_come_from_the_registry():
    sc = load_scenario("numerical")
    assert tuple(sc.specs) == registry.NAMES
    for k in registry.KINDS:
        assert sc.spec(k.name).mode == k.mode
    with pytest.raises(ConfigError, match="must be one of tsmc, esosmc, dobtsmc, pid"):
        registry.kind("pi")
    from dobtsmc.analysis.check import check_design

    skipped = {i.name: i for i in check_design("numerical", ["sim.t_end=0.1"], "esosmc").items}["alpha"]
    assert skipped.status == "skipped" and "linear surface" in skipped.summary


def test_the_registry_refuses_an_unknown_row_and_a_shared_mode(monkeypatch):
    bad = registry.ControllerKind("pi", "PI", 9, "none", "no surface", ("kq",))
    monkeypatch.setattr(registry, "KINDS", registry.KINDS + (bad,))
    with pytest.raises(ValueError, match="unknown rows"):
        registry._check_rows()
    twin = registry.ControllerKind("pi", "PI", registry.KINDS[0].mode, "none", "no surface", ())
    monkeypatch.setattr(registry, "KINDS", registry.KINDS[:3] + (twin,))
    with pytest.raises(ValueError, match="kernel mode"):
        registry._check_rows()
