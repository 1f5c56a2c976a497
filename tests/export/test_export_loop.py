"""The exported C in the closed loop (dobtsmc.export.cloop): double = the simulator, single costs little.

With a double export, ``run_c_in_loop`` is the simulator's discrete-observer loop with the
C step in place of the numba kernel: same libm calls in the same order, ISO C without FMA
contraction, so ``x1`` and ``u`` must agree to 1e-12 (they agree bit for bit here).

Single precision: float32's relative resolution is 2^-24.  The Remark-3 sign is
``sgn(h_k - h_{k-1})`` with ``h = x_n + int q dt``; a difference of two rounded ``h`` is
off by up to one ulp, ``2^-23 |h|``, so a sliding variable ``sigma = dh/dt`` below
``d_sigma = 2^-23 |h| / Ts`` is not resolved.  On the surface the x1 term is
``c_1 |x1|^alpha_1``: an unresolved ``sigma`` of ``d_sigma`` holds ``|x1|`` up to
``x_q = (d_sigma / c_1)^(1 / alpha_1)``.  The other float32 roundings (observer states of
the order of ``d``, relative 6e-8) are about 1 % of the forward-Euler observer's own
error at Ts, which is what sets the double band of the discrete loop.  Hence the bound
``band_single <= 1.25 band_double + 2 x_q`` (25 % slack on a ~1 % effect; the drift of
the float32 integral itself does not enter, only its per-sample differences do).
"""

import math
import shutil

import numpy as np
import pytest

from dobtsmc import load_scenario, simulate
from dobtsmc.errors import ConfigError
from dobtsmc.export import export_controller
from dobtsmc.export.cloop import read_header, run_c_in_loop

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc")


def band(res: dict, t0: float) -> float:
    """max - min of the true x1 over t >= t0."""
    x1 = res["x1"][res["t"] >= t0]
    return float(x1.max() - x1.min())


def loops(tmp_path_factory, name: str, sets: list) -> tuple:
    sc = load_scenario(name, sets)
    out = {}
    for precision in ("double", "single"):
        d = str(tmp_path_factory.mktemp(f"{name}-{precision}") / "c")
        export_controller(sc, "dobtsmc", d, precision=precision, samples=2000)
        out[precision] = run_c_in_loop(sc, "dobtsmc", d)
        out[precision]["dir"] = d
    return sc, out


@pytest.fixture(scope="module")
def eha(tmp_path_factory):
    """EHA, Remark-3 sign, the scenario's noise, 30 s (the EHA reports' window is [15, 30] s)."""
    return loops(tmp_path_factory, "eha", ["controller.sign=remark3", "sim.t_end=30"])


@pytest.fixture(scope="module")
def numerical(tmp_path_factory):
    """The numerical example as it stands: 20 s at 1e-4 s, no noise."""
    return loops(tmp_path_factory, "numerical", [])


@pytest.mark.parametrize("case", ["eha", "numerical"])
def test_double_c_loop_is_the_discrete_simulator(case, request):
    sc, runs = request.getfixturevalue(case)
    ref = simulate(sc, "dobtsmc", observer="discrete")
    c = runs["double"]
    assert c["real"] == "double"
    np.testing.assert_allclose(c["x1"], ref["x1"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(c["u"], ref["u"], rtol=0, atol=1e-12 * np.max(np.abs(ref["u"])))


def test_eha_single_precision_band_within_twice_double(eha):
    _, runs = eha
    assert runs["single"]["real"] == "float"
    bd, bs = band(runs["double"], 15.0), band(runs["single"], 15.0)
    assert math.isfinite(bs) and bd > 0
    assert bs <= 2.0 * bd, (bs, bd)


def test_numerical_single_precision_band_bounded_by_float32_resolution(numerical):
    sc, runs = numerical
    spec = sc.spec("dobtsmc")
    k = spec.layout.constants()
    h = max(abs(runs["double"]["state"][k["S_HBUF"]]), abs(runs["single"]["state"][k["S_HBUF"]]), 1.0)  # h (lag 1)
    d_sigma = 2.0**-23 * h / sc.dt
    x_q = (d_sigma / spec.c[0]) ** (1.0 / spec.alpha[0])
    bd, bs = band(runs["double"], 10.0), band(runs["single"], 10.0)
    assert math.isfinite(bs) and np.all(np.isfinite(runs["single"]["u"]))
    assert bs <= 1.25 * bd + 2.0 * x_q, (bs, bd, x_q)


def test_header_and_mismatch_are_checked(numerical, tmp_path):
    sc, runs = numerical
    hd = read_header(runs["single"]["dir"])
    assert hd["real"] == "float" and hd["ny"] == 2 and hd["ts"] == pytest.approx(sc.dt)
    with pytest.raises(ConfigError, match="P_TS|_TS"):
        run_c_in_loop(sc.replace([("sim.dt", 2e-4), ("sim.t_end", 0.01)]), "dobtsmc", runs["single"]["dir"])
    with pytest.raises(ConfigError, match="export"):
        run_c_in_loop(sc, "dobtsmc", str(tmp_path))


# ----------------------------------------------------------------------------- with a reference
@pytest.mark.parametrize(
    "name,sets",
    [
        ("numerical-tracking", ["sim.t_end=3", 'sim.observer="discrete"']),  # the expression reference, in C
        ("eha-steps", ["sim.t_end=10"]),  # steps at 1 s and 8 s: the command input through the C prefilter
    ],
)
def test_double_c_loop_with_a_reference_is_the_discrete_simulator(name, sets, tmp_path):
    sc = load_scenario(name, sets)
    d = str(tmp_path / "c")
    export_controller(sc, "dobtsmc", d, samples=2000)
    c = run_c_in_loop(sc, "dobtsmc", d)
    ref = simulate(sc, "dobtsmc", observer="discrete")
    assert np.array_equal(c["x1"], ref["x1"]) and np.array_equal(c["u"], ref["u"])  # bit for bit here
    e1 = c["x1"] - ref["r"]
    assert np.max(np.abs(ref["r"])) > 0.04 and np.max(np.abs(e1[c["t"] >= 0.6 * sc.t_end])) < 0.01  # it follows


def test_an_export_and_a_scenario_that_disagree_on_the_command_are_refused(numerical, tmp_path):
    sc, runs = numerical
    steps = load_scenario("numerical", ["reference.steps=[[0.1, 0.4]]", "reference.bandwidth=8.0", "sim.t_end=0.2"])
    with pytest.raises(ConfigError, match="step-command"):
        run_c_in_loop(steps, "dobtsmc", runs["double"]["dir"])  # a regulation export, a steps scenario
    export_controller(steps, "dobtsmc", str(tmp_path / "s"), samples=100)
    assert read_header(str(tmp_path / "s"))["command"] and not read_header(runs["double"]["dir"])["command"]
    with pytest.raises(ConfigError, match="step-command"):
        run_c_in_loop(sc.replace([("sim.t_end", 0.01)]), "dobtsmc", str(tmp_path / "s"))
