"""The chain form derived from a physical plant file (plants/physical), checked against independent references.

References: hand derivations (the DC motor's map, f, g and channels; the maglev's), the EHA's hand-written
eq. (47) in plants/eha.py, scipy's transfer-function zeros of a linear plant, and the identities of the chain
along a trajectory integrated from the file's own Python (finite differences, no Jacobian of ours).
test_physical_codegen.py checks the generated module (numba and C).
"""

import os
import subprocess
import sys
import time

import numpy as np
import pytest
import sympy
from physical_common import DATA, DC, EHA, EXAMPLES, MAGLEV, eha_states
from physical_common import symbols as R

from dobtsmc.errors import ConfigError
from dobtsmc.plants import eha
from dobtsmc.plants.physical import check_singular, choose_branch, derive, describe, emit_module, zero_dynamics
from dobtsmc.plants.physical.derive import clear_memory, derive_traced
from dobtsmc.plants.physical.names import reserved
from dobtsmc.plants.physical.numeric import evaluator
from dobtsmc.plants.physical.trace import load_plain, trace


# ------------------------------------------------------------------ the DC motor (hand derivation)


def _dc_hand():
    J, b, Kt, Ke, Rr, L = R("J", "b", "Kt", "Ke", "R", "L")
    theta, omega, i, tau, v = R("theta", "omega", "i", "tau_load", "v_off")
    x3 = (Kt * i - b * omega) / J
    # x3' = (Kt/J) i' - (b/J) omega' with i' = (V - R i - Ke omega)/L and omega' = x3 (nominal)
    f = Kt / (J * L) * (-Rr * i - Ke * omega) - b / J * x3
    g = Kt / (J * L)
    d = [0, -tau / J, Kt * v / (J * L) + b * tau / J**2]  # the hand derivation
    return [theta, omega, x3], f, g, d, (tau, v)


def test_dc_motor_is_the_hand_derivation():
    t0 = time.perf_counter()
    chain = derive_traced(trace(DC))
    print(f"\nDC motor: derived in {time.perf_counter() - t0:.3f} s (r = {chain.r})")
    zmap, f, g, d, w = _dc_hand()
    assert chain.r == 3 and chain.internal == 0 and chain.mismatched == (1,)
    for got, want in zip(chain.map, zmap):
        assert sympy.simplify(got - want) == 0
    assert sympy.simplify(chain.f - f) == 0 and sympy.simplify(chain.g - g) == 0
    for k in range(3):
        lumped = sum((c * wj for c, wj in zip(chain.channels[k], w)), sympy.Integer(0))
        assert sympy.simplify(lumped - d[k]) == 0
    # numerically at random states (the hand formulas evaluated on their own)
    args = (*chain.x, *w, *chain.p)
    ours = evaluator(args, [*chain.map, chain.f, chain.g, *(sum(c * v for c, v in zip(r, w)) for r in chain.channels)])
    hand = evaluator(args, [*zmap, f, g, *d])
    rng = np.random.default_rng(3)
    for _ in range(50):
        pt = (*rng.uniform(-5, 5, 3), *rng.uniform(-1, 1, 2), *(chain.nominal * rng.uniform(0.8, 1.2, 6)))
        np.testing.assert_allclose(ours(*pt), hand(*pt), rtol=1e-12, atol=1e-300)


def test_dc_motor_in_the_chain_state_is_the_hand_canonical_file(compiled):
    chain, _, mod = compiled["dc"]
    canon = load_plain(os.path.join(EXAMPLES, "dc_motor_canonical.py"))
    assert chain.in_chain[0].available and len(chain.in_chain) == 1
    rng = np.random.default_rng(4)
    pn = chain.nominal
    for _ in range(100):
        xc = rng.uniform(-1, 1, 3) * [1.0, 50.0, 5e3]
        assert mod.f_nom(xc, 0.0, pn) == pytest.approx(canon.f(xc, 0.0), rel=1e-12, abs=1e-9)
        assert mod.g_nom(xc, 0.0, pn) == pytest.approx(canon.g(xc, 0.0), rel=1e-13)


def test_dc_motor_physical_and_hand_canonical_runs_agree():
    """RK4 is affine-covariant: with a linear map, the physics and the hand-derived chain form integrate to the same
    trajectory up to round-off (the premise of comparing a physical plant with its canonical file)."""
    plain = load_plain(DC)
    canon = load_plain(os.path.join(EXAMPLES, "dc_motor_canonical.py"))
    u = lambda t: 2.0 * np.sin(10.0 * t) + 0.5  # noqa: E731
    h, steps = 1e-4, 5000
    xs = _rk4(plain.dynamics, [0.1, -2.0, 0.3], u, {}, h, steps, 2)

    def chain_rhs(xc, uu, w, t):
        return [xc[1], xc[2], canon.f(np.array(xc), t) + canon.g(np.array(xc), t) * uu]

    J, b, Kt = 2e-4, 1e-4, 0.05
    zs = _rk4(chain_rhs, [0.1, -2.0, (Kt * 0.3 - b * -2.0) / J], u, {}, h, steps, 0)
    assert np.max(np.abs(xs[:, 0])) > 0.5  # it moved
    assert np.max(np.abs(xs[:, 0] - zs[:, 0])) <= 1e-9
    np.testing.assert_allclose(
        (Kt * xs[:, 2] - b * xs[:, 1]) / J, zs[:, 2], rtol=1e-9, atol=1e-9 * np.max(np.abs(zs[:, 2]))
    )


def test_describe_prints_the_hand_formulas():
    text = describe(derive(DC))
    zmap, f, g, d, w = _dc_hand()
    lines = text.splitlines()
    assert "x3 = " + sympy.sstr(zmap[2]) in lines
    assert "d2 = " + sympy.sstr(d[1]) in lines and "d3 = " + sympy.sstr(d[2]) in lines
    assert "g = " + sympy.sstr(g) in lines and "# mismatched channels (observed by default): 2" in lines
    assert "relative degree r = 3" in lines[0]


# ------------------------------------------------------------------ the maglev: a nonlinear map


def test_maglev_nonlinear_map_and_its_branches(compiled):
    chain, _, mod = compiled["maglev"]
    m, k, Rr, L, g0 = R("m", "k", "R", "L", "g0")
    x, xdot, i, f_ext, v_off = R("x", "xdot", "i", "f_ext", "v_off")
    assert chain.r == 3 and chain.mismatched == (1,)
    assert sympy.simplify(chain.map[2] - (g0 - (k / m) * i**2 / x**2)) == 0
    f_hand = 2 * k * i**2 * xdot / (m * x**3) + 2 * k * Rr * i**2 / (m * L * x**2)
    assert sympy.simplify(chain.f - f_hand) == 0
    assert sympy.simplify(chain.g - (-2 * k * i / (m * L * x**2))) == 0
    assert sympy.simplify(chain.channels[1][0] - 1 / m) == 0
    assert sympy.simplify(chain.channels[2][1] - (-2 * k * i / (m * L * x**2))) == 0
    # two roots for i; x0 with i > 0 picks the one the hand file (maglev_canonical.py) uses
    assert len(chain.in_chain) == 2
    b = choose_branch(chain, [0.01, 0.0, 0.7], chain.nominal)
    assert choose_branch(chain, [0.01, 0.0, -0.7], chain.nominal) == 1 - b
    canon = load_plain(os.path.join(EXAMPLES, "maglev_canonical.py"))
    rng = np.random.default_rng(5)
    for _ in range(100):
        xc = np.array([rng.uniform(0.003, 0.03), rng.uniform(-1, 1), rng.uniform(-20, 9.0)])
        assert mod.f_nom(xc, 0.0, chain.nominal) == pytest.approx(canon.f(xc, 0.0), rel=1e-12)
        assert mod.g_nom(xc, 0.0, chain.nominal) == pytest.approx(canon.g(xc, 0.0), rel=1e-12)


def test_maglev_at_zero_current_is_singular():
    chain = derive(MAGLEV)
    check_singular(chain, [0.01, 0.0, 0.7], chain.nominal)
    with pytest.raises(ConfigError, match=r"plant\.x0 = .*singular there: g = L_b x3 = 0") as err:
        check_singular(chain, [0.01, 0.0, 0.0], chain.nominal)
    assert "\n" not in str(err.value)


# ------------------------------------------------------------------ the EHA written as physics (eqs. 42-47)


def test_eha_physical_gives_eq47(compiled):
    chain, _, mod = compiled["eha"]
    assert chain.param_names == eha.PARAM_NAMES and np.array_equal(chain.nominal, eha.NOMINAL)
    assert chain.r == 3 and chain.internal == 1 and chain.mismatched == (1,)
    assert chain.labels == ("d_x1", "d1", "d2") and chain.in_chain[0].available
    assert chain.chain_units == ("m", "m/s", "m/s^2")  # eq. (46): position, velocity, acceleration
    rng = np.random.default_rng(6)
    xc, xe = np.zeros(3), np.zeros(3)
    for xp in eha_states(rng, 200):
        pn = eha.perturbed("random", rng=rng)
        mod.canonical(xp, pn, xc)
        eha.canonical(xp, pn, xe)
        np.testing.assert_allclose(xc, xe, rtol=1e-14)
        assert mod.f_nom(xc, 0.0, pn) == pytest.approx(eha.f_nom(xe, 0.0, pn), rel=1e-12)
        assert mod.g_nom(xc, 0.0, pn) == pytest.approx(eha.g_nom(xe, 0.0, pn), rel=1e-12)
        assert mod.f_phys(xp, 0.0, pn) == pytest.approx(eha.f_nom(xe, 0.0, pn), rel=1e-12)
        # the channels: d1 = (fFr + delta2)/m, d2 = leakage + delta31, delta32 terms (eq. 47)
        w_e = rng.uniform(-1e3, 1e3, 3)
        w_p = np.array([eha.friction(xp[1], pn), w_e[0], pn[eha.I_CLI] * (xp[2] - xp[3]), w_e[1], w_e[2]])
        c = np.zeros(15)
        mod.channels(xp, 0.3, 0.0, pn, c)
        d = c.reshape(3, 5) @ w_p
        assert d[0] == 0.0
        assert d[1] == pytest.approx(eha.d1_eq47(xp, pn, w_e), rel=1e-12)
        assert d[2] == pytest.approx(eha.d2_eq47(xp, pn, w_e), rel=1e-12)


def test_eha_zero_dynamics_is_one_integrator():
    chain = derive(EHA)
    zd = zero_dynamics(chain, eha.NOMINAL, 0.05, [0.0, 0.0, 3e6, 4e6])
    assert zd.status == "marginal" and len(zd.eigenvalues) == 1
    assert abs(zd.eigenvalues[0]) <= 1e-9 * zd.scale and zd.scale > 100.0  # the hydraulic mode sets the scale
    x, xdot, P1, P2 = zd.x_eq
    A1, A2 = eha.NOMINAL[eha.I_A1], eha.NOMINAL[eha.I_A2]
    assert x == pytest.approx(0.05, abs=1e-12) and abs(xdot) < 1e-12 and zd.u_eq == pytest.approx(0.0, abs=1e-9)
    assert P1 * A1 == pytest.approx(P2 * A2, rel=1e-10)  # x3 = 0: a pressure level, free: the integrator
    assert "marginal" in zd.message and "\n" not in zd.message


# ------------------------------------------------------------------ zero dynamics against scipy, non-minimum phase


def test_linear_plant_zeros_are_its_transfer_function_zeros():
    from scipy.signal import ss2tf

    chain = derive(os.path.join(DATA, "linear4.py"))
    assert chain.r == 2 and chain.internal == 2
    a, c = 0.5, 0.3
    A = np.array([[-1, a, 1, 0], [c, -2, 0, 1], [0, 0, -1, 1], [0, 1, -0.2, -3]], dtype=float)
    B = np.array([[0.0], [0.0], [1.0], [0.5]])
    num, _ = ss2tf(A, B, np.array([[1.0, 0, 0, 0]]), np.zeros((1, 1)))
    zeros = np.roots(np.trim_zeros(np.round(num[0], 12), "f"))
    zd = zero_dynamics(chain, chain.nominal, 0.3, [0.0, 0.0, 0.0, 0.0])
    assert zd.status == "ok" and np.all(zeros.real < 0)
    np.testing.assert_allclose(np.sort_complex(np.array(zd.eigenvalues)), np.sort_complex(zeros), rtol=1e-9)


def test_non_minimum_phase_plant_fails():
    chain = derive(os.path.join(DATA, "nonminphase.py"))
    zd = zero_dynamics(chain, chain.nominal, 1.0, [0.0, 0.0, 0.0])
    assert zd.status == "fail" and "FAIL: non-minimum phase" in zd.message
    assert zd.eigenvalues[0] == pytest.approx(2.0, rel=1e-12)  # the zero s = c of the file's docstring
    assert zd.x_eq[2] == pytest.approx(-0.5)  # q' = c q + p = 0 at p = y = 1: q = -1/c
    ok = zero_dynamics(chain, [2.0, 3.0, -2.0], 1.0, [0.0, 0.0, 0.0])  # c = -2: minimum phase
    assert ok.status == "ok" and ok.eigenvalues[0] == pytest.approx(-2.0)
    assert zero_dynamics(derive(DC), derive(DC).nominal, 1.0, [0, 0, 0]).status == "none"


# ------------------------------------------------------------------ bad input: one line each


def _refused(file, *patterns):
    with pytest.raises(ConfigError) as err:
        derive(file)
    text = str(err.value)
    assert "\n" not in text, text
    for p in patterns:
        assert p in text, text
    return text


@pytest.mark.parametrize(
    "name, patterns",
    [
        ("reldeg1.py", ["relative degree from F to the output is 1", "reldeg1.py:"]),
        ("unreachable.py", ["never reaches the output", "undefined"]),
        ("nonaffine_u.py", ["not affine in the input F", "equation of pdot"]),
        ("nonaffine_w.py", ["not affine in the disturbance input gust", "gust^2"]),
        ("branch.py", ["branch.py:7", "branches on a symbolic value", "`if pdot > 0.0:`", "tanh", "sqrt"]),
        ("hidden_branch.py", ["differs from its Python value", "branches on a value"]),
    ],
)
def test_bad_plants_are_refused(name, patterns):
    _refused(os.path.join(DATA, name), *patterns)


GOOD = 'STATES = {"p": "m", "q": "m/s"}\nINPUT = {"F": "N"}\nDISTURBANCES = {"w1": "N"}\n'
BODY = "def dynamics(x, u, w, t, k=1.0):\n    p, q = x\n    (w1,) = w\n    return [q, -k * p + u + w1]\n\n\ndef output(x, t):\n    return x[0]\n"


@pytest.mark.parametrize(
    "text, patterns",
    [
        (GOOD.replace('STATES = {"p": "m", "q": "m/s"}\n', "") + BODY, ["must define STATES"]),
        (GOOD.replace('DISTURBANCES = {"w1": "N"}\n', "") + BODY, ["must define DISTURBANCES"]),
        (GOOD.replace('"F": "N"', '"F": "N", "G": "N"') + BODY, ["exactly one input"]),
        (GOOD.replace('"p": "m"', '"sigma": "m"').replace("p, q = x", "sigma, q = x").replace("k * p", "k * sigma")
         + BODY.replace("p, q = x", "sigma, q = x").replace("k * p", "k * sigma"), ["'sigma'", "collides with a record column"]),
        (GOOD.replace('"p": "m"', '"x1": "m"') + BODY.replace("p, q = x", "x1, q = x").replace("k * p", "k * x1"),
         ["'x1'", "collides"]),
        (GOOD + BODY.replace("p, q = x", "q, p = x"), ["unpacks x as (q, p) but STATES declares (p, q)", ":5"]),
        (GOOD + BODY.replace("return [q, -k * p + u + w1]", "return [q]"), ["must return a list of 2 derivatives"]),
        (GOOD + BODY.replace("p, q = x", "p, q, r2 = x"), ["unpacks x as (p, q, r2)"]),
        (GOOD + BODY.replace("k=1.0", "k"), ["parameter 'k' must be a keyword argument with its nominal value"]),
        (GOOD + BODY.replace("k=1.0", "sigma=1.0, e=2.0").replace("k * p", "sigma * p"), ["'e'", "collides with a name of the expressions"]),
        ("import math\n" + GOOD + BODY.replace("-k * p", "-k * math.floor(p)"), ["math.floor is not differentiable"]),
        ("import numpy as np\n" + GOOD + BODY.replace("-k * p", "-k * np.sin(p)"), ["turns a symbolic value into a number"]),
        (GOOD + "LABELS = ('a', 'b', 'c')\n" + BODY, ["must name the 2 chain channels"]),
        (GOOD + "LIMITS = {'z': (0, 1)}\n" + BODY, ["is not a state"]),
        (GOOD + "LIMITS = {'p': (1, 0)}\n" + BODY, ["lo < hi"]),
        (GOOD + "STATE_SCALE = [1.0]\n" + BODY, ["2 positive numbers"]),
        (GOOD + BODY.replace("return [q, -k * p + u + w1]", "return [q, -k * p + u * w1 * w1]"), ["not affine in the disturbance input w1"]),
        (GOOD + BODY + "\ndef dynamics2(:\n", ["is not valid Python"]),
        (GOOD + BODY.replace("return x[0]", "return x[0] + 0.1 * abs(x[0])"), ["differentiates a non-smooth function"]),
    ],
)  # fmt: skip
def test_bad_declarations_are_refused(tmp_path, text, patterns):
    file = tmp_path / "plant.py"
    file.write_text(text)
    _refused(str(file), *patterns)


def test_a_missing_file_is_refused(tmp_path):
    _refused(str(tmp_path / "nope.py"), "plant.file", "must be an existing Python file")


# ------------------------------------------------------------------ what the trace accepts


def test_trace_rebinds_math_names_numba_helpers_and_float_powers(tmp_path):
    file = tmp_path / "forms.py"
    file.write_text(
        "import math as m\nfrom math import sin, pi\nfrom numba import njit\n\n"
        'STATES = {"p": "m", "q": "m/s"}\nINPUT = {"F": "N"}\nDISTURBANCES = {}\n\n\n'
        "@njit\ndef spring(p, k):\n    return -k * p**3.0 - m.pow(p, 2) * 0.0 + sin(pi * p) * 0.1\n\n\n"
        "@njit\ndef dynamics(x, u, w, t, k=1.0):\n    p, q = x\n    return [q, spring(p, k) + m.sqrt(1.0 + q**2) * 0.0 + u * abs(1.0 + p * p)**0.5]\n\n\n"
        "def output(x, t):\n    return x[0]\n"
    )
    chain = derive(str(file))
    p, q, F, k = R("p", "q", "F", "k")
    assert chain.F[1] == -k * p**3 + sympy.Float(0.1) * sympy.sin(sympy.pi * p) + F * sympy.sqrt(1 + p**2)
    assert chain.r == 2


def test_time_in_the_output_and_a_u_times_w_term(compiled):
    chain = derive(os.path.join(DATA, "timed.py"))
    p, pdot, F, g_err, t, k = R("p", "pdot", "F", "gain_err", "t", "k")
    assert chain.r == 2 and chain.time_varying
    assert chain.map[1] == pdot - sympy.Float(0.1)  # z2 = L_a z1 + dz1/dt
    assert sympy.simplify(chain.f - (-k * p + sympy.sin(3 * t) / 2)) == 0 and chain.g == 1
    assert chain.channels[1][0] == F and chain.mismatched == ()  # the coefficient of gain_err is u: allowed
    with pytest.raises(ConfigError, match="the chain map depends on t"):
        emit_module(chain)
    assert "def rhs(" in emit_module(chain, strict=False)
    # the identities hold with the time derivative in: z1' = z2, z2' = f + g u along the file's own dynamics
    plain, h = load_plain(chain.file), 1e-4
    u = lambda t: np.cos(7.0 * t)  # noqa: E731
    xs = _rk4(plain.dynamics, [0.2, -0.1], u, {"k": 2.0}, h, 2000, 1)
    ts = np.arange(len(xs)) * h
    zf = evaluator((*chain.x, chain.t, *chain.p), [*chain.map, chain.f, chain.g])
    z = np.array([zf(*xp, tt, 2.0) for xp, tt in zip(xs, ts)])
    dz = (z[2:, :2] - z[:-2, :2]) / (2 * h)
    assert np.max(np.abs(dz[:, 0] - z[1:-1, 1])) <= 1e-6
    assert np.max(np.abs(dz[:, 1] - (z[1:-1, 2] + z[1:-1, 3] * u(ts[1:-1])))) <= 1e-6


# ------------------------------------------------------------------ the chain identities along a trajectory


def _rk4(dyn, x0, u_of_t, kw, h, steps, nw):
    xs, x = [np.array(x0, dtype=float)], np.array(x0, dtype=float)
    w = [0.0] * nw
    F = lambda t, x: np.array(dyn(list(x), u_of_t(t), w, t, **kw), dtype=float)  # noqa: E731
    for k in range(steps):
        t = k * h
        k1 = F(t, x)
        k2 = F(t + h / 2, x + h / 2 * k1)
        k3 = F(t + h / 2, x + h / 2 * k2)
        k4 = F(t + h, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        xs.append(x)
    return np.array(xs)


@pytest.mark.parametrize(
    "name, x0, u, h, steps",
    [
        ("dc", [0.0, 0.0, 0.0], lambda t: 1.0 + 2.0 * np.sin(500.0 * t), 2e-6, 2000),
        ("maglev", [0.01, 0.0, 0.7], lambda t: 7.0 + 2.0 * np.sin(300.0 * t), 2e-6, 2000),
        ("eha", [0.0, 0.0, 3e6, 3e6 * 1.9635e-3 / 1.2566e-3], lambda t: 2.0 * np.sin(60.0 * t), 1e-6, 3000),
    ],
)
def test_chain_identities_along_the_physics(compiled, name, x0, u, h, steps):
    """z_k' = z_(k+1) (k < r) and z_r' = f + g u on a trajectory of the file's own dynamics (nominal = true, w = 0)."""
    chain, _, mod = compiled[name]
    plain = load_plain(chain.file)
    pn = chain.nominal
    xs = _rk4(getattr(plain.dynamics, "py_func", plain.dynamics), x0, u, dict(zip(chain.param_names, pn)), h, steps,
              len(chain.w))  # fmt: skip
    z = np.zeros((len(xs), chain.r))
    for k, xp in enumerate(xs):
        mod.canonical(xp, pn, z[k])
    dz = (z[2:] - z[:-2]) / (2 * h)  # central differences at the inner samples
    inner = xs[1:-1]
    t = np.arange(1, len(xs) - 1) * h
    for k in range(chain.r - 1):
        err = np.max(np.abs(dz[:, k] - z[1:-1, k + 1]))
        assert err <= 1e-6 * np.max(np.abs(z[1:-1, k + 1])), (k, err)
    model = np.array([mod.f_nom(zc, tt, pn) + mod.g_nom(zc, tt, pn) * u(tt) for zc, tt in zip(z[1:-1], t)])
    phys = np.array([mod.f_phys(xp, tt, pn) + mod.g_phys(xp, tt, pn) * u(tt) for xp, tt in zip(inner, t)])
    assert np.max(np.abs(dz[:, -1] - model)) <= 1e-5 * np.max(np.abs(model))
    np.testing.assert_allclose(model, phys, rtol=1e-10, atol=1e-12 * np.max(np.abs(phys)))


# ------------------------------------------------------------------ cache, determinism, import cost


def test_the_derivation_is_cached_in_memory_and_on_disk(tmp_path, monkeypatch):
    monkeypatch.setenv("DOBTSMC_CACHE_DIR", str(tmp_path / "cache"))
    clear_memory()
    for file in (DC, MAGLEV, EHA):
        t0 = time.perf_counter()
        first = derive(file)
        t1 = time.perf_counter()
        assert first.origin == "derived" and derive(file) is first  # memory
        clear_memory()
        t2 = time.perf_counter()
        again = derive(file)  # as a new process would: from the disk
        t3 = time.perf_counter()
        assert again.origin == "disk" and again.r == first.r and again.f == first.f
        print(f"\n{os.path.basename(file)}: first load {t1 - t0:.3f} s (derivation {first.seconds:.3f} s), "
              f"from the disk cache {t3 - t2:.3f} s")  # fmt: skip
    code = f"from dobtsmc.plants.physical import derive; print(derive({EHA!r}).origin)"
    env = {**os.environ, "DOBTSMC_CACHE_DIR": str(tmp_path / "cache")}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "disk"


def test_import_dobtsmc_and_the_cli_load_no_sympy():
    code = "import sys, dobtsmc, dobtsmc.cli\nprint('sympy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_reserved_names_cover_every_record_column():
    """Every column of the records of the built-in plants (each controller, feedback, sign, estimator, reference)
    is a reserved name, a physical state's plant_<name> or a chain disturbance's label (and its estimate)."""
    from dobtsmc import load_scenario
    from dobtsmc.controllers.signals import record_signals

    variants = [[], ["controller.feedback=output"], ["controller.sign=observer"], ['reference.r="0.05*sin(t)"']]
    eha_only = [['sensors.measured=["x"]', "observer.estimator=kalman"], ['sensors.measured=["x", "P1", "P2"]']]
    for name, extra in (("numerical", []), ("eha", eha_only)):
        for sets in variants + extra:
            sc = load_scenario(name, sets)
            labels = set(sc.plant.disturbance_labels())
            for controller in ("tsmc", "esosmc", "dobtsmc"):
                for sig in record_signals(sc.plant, sc.spec(controller)):
                    col = sig.name
                    ok = (
                        reserved(col) or col.startswith("plant_") or col in labels or col.removesuffix("_hat") in labels
                    )
                    assert ok, (name, sets, controller, col)


# ------------------------------------------------------------------ what the chain state gives, and what it does not


def test_f_through_a_combination_the_chain_state_gives():
    """z3 = a1 - a2 recovers neither a1 nor a2, but f = -2 (a1 - a2) = -2 x3 (eliminated through z3's equation)."""
    chain = derive(os.path.join(DATA, "combination.py"))
    (x3,) = R("x3")
    br = chain.in_chain[0]
    assert chain.r == 3 and chain.internal == 1 and [i for i, _ in br.recovered] == [0, 1]
    assert br.available and br.f == -2 * x3 and br.g == 2 and br.missing == ""
    zd = zero_dynamics(chain, chain.nominal, 0.5, [0.0, 0.0, 1.0, 1.0])
    assert zd.status == "marginal"  # a1 + a2 is conserved: (a1 + a2)' = 0


def test_f_of_an_internal_state_is_only_physical(tmp_path):
    """The EHA with its leakage in the nominal model: f depends on P1 - P2, which x3 = (A1 P1 - A2 P2)/m does not give."""
    text = open(EHA).read().replace("- q_leak - Qcv1", "- CLi * (P1 - P2) - q_leak - Qcv1")
    text = text.replace("+ q_leak + Qcv2", "+ CLi * (P1 - P2) + q_leak + Qcv2")
    file = tmp_path / "eha_leak.py"
    file.write_text(text)
    chain = derive(str(file))
    br = chain.in_chain[0]
    assert br.f is None and br.g is not None and not br.available
    assert br.missing == "f depends on P1, P2, which the chain state does not determine"
    with pytest.raises(ConfigError, match="f and g cannot be computed from the chain state: f depends on P1, P2"):
        emit_module(chain)
    src = emit_module(chain, strict=False)
    assert "def f_phys(" in src and "def f_nom(" not in src and "def g_nom(" in src
    assert "# not in the chain state: f depends on P1, P2" in describe(chain)
