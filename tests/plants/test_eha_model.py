"""Equation tests for the EHA plant (paper Section 4.2, eqs. 42-47, Table 4)."""

import math

import numpy as np
import pytest

from dobtsmc.plants import eha
from dobtsmc.plants.eha import (
    NOMINAL,
    P_MAX,
    PARAM_NAMES,
    STROKE,
    VARIANCE,
    canonical,
    canonical_dot,
    d1_eq47,
    d2_eq47,
    f_nom,
    g_nom,
    params_from_dict,
    perturbed,
    project,
    rhs,
)


def _random_point(rng):
    xp = np.array(
        [
            rng.uniform(-0.1, 0.1),
            rng.uniform(-0.05, 0.05),
            rng.uniform(1e5, 1e7),
            rng.uniform(1e5, 1e7),
        ]
    )
    u = rng.uniform(-5.0, 5.0)
    w = np.array([rng.uniform(-2000, 2000), rng.uniform(-2000, 2000), rng.uniform(-2000, 2000)])
    return xp, u, w


# 1. Justification: eq. (47) is claimed to follow from (42)-(45) through the
# state map of eq. (46).  If f, g or d2 (or rhs) contained a sign/area/volume
# error, x3dot computed from the physical rhs would not equal f + g u + d2.
# The check is algebraic (same parameters), so only roundoff is allowed.
def test_canonical_form_matches_physical_rhs():
    rng = np.random.default_rng(12345)
    pn = np.array(NOMINAL)
    out = np.empty(4)
    xc = np.empty(3)
    xcd = np.empty(3)
    for _ in range(500):
        xp, u, w = _random_point(rng)
        t = rng.uniform(0.0, 10.0)
        rhs(t, xp, u, pn, w, out)
        canonical(xp, pn, xc)
        canonical_dot(xp, out, pn, xcd)
        # eq. (46) first row: x1' = x2
        assert xcd[0] == pytest.approx(xc[1], rel=1e-12, abs=0.0)
        # eq. (46) second row: x2' = x3 + d1
        rhs2 = xc[2] + d1_eq47(xp, pn, w)
        assert xcd[1] == pytest.approx(rhs2, rel=1e-10, abs=1e-9 * (abs(xc[2]) + 1.0))
        # eq. (46) third row: x3' = f + g u + d2.  The individual terms are
        # large (~1e5..1e6) so tolerance is relative to their magnitude.
        f = f_nom(xc, t, pn)
        g = g_nom(xc, t, pn)
        d2 = d2_eq47(xp, pn, w)
        scale = abs(f) + abs(g * u) + abs(d2) + abs(out[2]) * pn[1] / pn[0]
        assert abs(xcd[2] - (f + g * u + d2)) <= 1e-10 * scale
        assert xcd[2] == pytest.approx(f + g * u + d2, rel=1e-10, abs=1e-10 * scale)

        # g by finite difference in u: x3dot is affine in u, so the slope
        # between two inputs must equal g exactly up to roundoff.
        out_b = np.empty(4)
        xcd_b = np.empty(3)
        du = 1.0
        rhs(t, xp, u + du, pn, w, out_b)
        canonical_dot(xp, out_b, pn, xcd_b)
        g_fd = (xcd_b[2] - xcd[2]) / du
        # differencing two ~scale-sized numbers: absolute error ~1e-16*scale
        assert g_fd == pytest.approx(g, rel=1e-6)


# 2. Justification: test 1 checks internal consistency only; a mistake
# shared by rhs and eq. (47) (e.g. wrong V2t sign) would pass it.  This
# writes eqs. (42)-(45) out by hand, with literal Table 4 numbers.
def test_hand_computed_point():
    x, xd, P1, P2 = 0.02, -0.01, 3.0e6, 4.0e6
    u = 1.5
    d2, d31, d32 = 100.0, -200.0, 300.0
    m, A1, A2 = 9.32, 1.9635e-3, 1.2566e-3
    V10, V20, beta = 4.375e-4, 2.88e-4, 5.34e8
    Kdr, D1, CLi = 10.0 * math.pi, 5.83e-7, 1.51e-15
    b1, b2, g2, g3 = 258.0, 532.0, 10.0, 15.0

    # eq. (43), paper's tanh definition
    th = (1.0 - math.exp(-g2 * xd)) / (1.0 + math.exp(-g2 * xd))
    fFr = -b1 * xd - b2 * th
    # eq. (42)
    xdd = (P1 * A1 - P2 * A2 + fFr + d2) / m
    # eq. (45)
    sm_neg = 1.0 / (1.0 + math.exp(-g3 * (-xd)))
    sm_pos = 1.0 / (1.0 + math.exp(-g3 * xd))
    Qcv1 = -xd * (A1 - A2) * sm_neg
    Qcv2 = xd * (A1 - A2) * sm_pos
    # eq. (44)
    V1t = V10 + A1 * x
    V2t = V20 - A2 * x
    P1d = (beta * (D1 * Kdr * u - A1 * xd - CLi * (P1 - P2) - Qcv1) + d31) / V1t
    P2d = (beta * (-D1 * Kdr * u + A2 * xd + CLi * (P1 - P2) + Qcv2) + d32) / V2t

    out = np.empty(4)
    rhs(0.3, np.array([x, xd, P1, P2]), u, np.array(NOMINAL), np.array([d2, d31, d32]), out)
    np.testing.assert_allclose(out, [xd, xdd, P1d, P2d], rtol=1e-12)


# 3. Justification: friction must dissipate energy (fFr opposes velocity),
# otherwise the plant would be artificially destabilised; and the paper's
# "tanh" of eq. (43) is literally (1-e^{-g x})/(1+e^{-g x}) = tanh(g x / 2),
# which we must reproduce (also for huge arguments, without overflow).
def test_friction_sign_and_tanh_definition():
    p = np.array(NOMINAL)
    for v in [-10.0, -0.5, -1e-3, -1e-8, 1e-8, 1e-3, 0.5, 10.0]:
        f = eha.friction(v, p)
        assert f * v < 0.0
    assert eha.friction(0.0, p) == 0.0
    for v in np.linspace(-2.0, 2.0, 41):
        assert eha.th(v, 10.0) == pytest.approx(math.tanh(10.0 * v / 2.0), rel=1e-12, abs=1e-15)
        # paper's literal expression
        lit = (1.0 - math.exp(-10.0 * v)) / (1.0 + math.exp(-10.0 * v))
        assert eha.th(v, 10.0) == pytest.approx(lit, rel=1e-12, abs=1e-15)
    # overflow safety: exp(-gamma*v) would overflow for v = -1e3 in the naive form
    assert eha.th(-1e3, 10.0) == -1.0
    assert eha.th(1e3, 10.0) == 1.0
    assert eha.sm(-1e3, 15.0) == 0.0
    assert eha.sm(1e3, 15.0) == 1.0
    assert eha.sm(0.0, 15.0) == 0.5


# 4. Justification: Section 4.2 limits pressures to [0, 150 bar] (relief
# valve) and position to +-0.15 m (stroke); violating states must be mapped
# back, while admissible states must be untouched.
def test_project_limits():
    p = np.array(NOMINAL)
    xp = np.array([0.2, 0.3, -5.0e5, 2.0e7])
    project(xp, p)
    np.testing.assert_array_equal(xp, [STROKE, 0.0, 0.0, P_MAX])

    xp = np.array([-0.2, -0.3, 1.0e6, 1.6e7])
    project(xp, p)
    np.testing.assert_array_equal(xp, [-STROKE, 0.0, 1.0e6, P_MAX])

    # at the stop but moving away from it: velocity kept
    xp = np.array([0.2, -0.1, 1.0e6, 2.0e6])
    project(xp, p)
    np.testing.assert_array_equal(xp, [STROKE, -0.1, 1.0e6, 2.0e6])

    # admissible state untouched
    xp = np.array([0.05, 0.1, 1.0e6, 2.0e6])
    project(xp, p)
    np.testing.assert_array_equal(xp, [0.05, 0.1, 1.0e6, 2.0e6])


# 5. Justification: parameter uncertainty of the simulation (Table 4) must be
# reproducible (seeded) and bounded by the printed variance; a bad mode must
# not silently fall back to nominal.
def test_perturbed_modes():
    np.testing.assert_array_equal(perturbed("nominal"), NOMINAL)
    np.testing.assert_array_equal(perturbed("listed"), NOMINAL + VARIANCE)

    a = perturbed("random", rng=np.random.default_rng(7))
    b = perturbed("random", rng=np.random.default_rng(7))
    np.testing.assert_array_equal(a, b)
    assert np.all(a >= NOMINAL - VARIANCE) and np.all(a <= NOMINAL + VARIANCE)
    # parameters with variance actually move
    assert np.any(a != NOMINAL)
    # zero-variance parameters stay nominal
    zero = VARIANCE == 0.0
    np.testing.assert_array_equal(a[zero], NOMINAL[zero])

    signs = np.zeros(len(PARAM_NAMES))
    signs[0] = -1.0
    signs[1] = 1.0
    s = perturbed("signs", signs=signs)
    assert s[0] == NOMINAL[0] - VARIANCE[0]
    assert s[1] == NOMINAL[1] + VARIANCE[1]
    np.testing.assert_array_equal(s[2:], NOMINAL[2:])
    with pytest.raises(ValueError):
        perturbed("signs", signs=[1.0, -1.0])

    with pytest.raises(ValueError, match="bogus"):
        perturbed("bogus")


# 6. Justification: non-physical (non-positive) parameters must be rejected
# with a message that tells the user which one and what value.
def test_params_from_dict_validation():
    with pytest.raises(ValueError) as ei:
        params_from_dict({"m": -1})
    msg = str(ei.value)
    assert "m" in msg and "-1" in msg and "> 0" in msg

    with pytest.raises(ValueError) as ei:
        params_from_dict({"mass": 1.0})
    assert "mass" in str(ei.value) and "beta_e" in str(ei.value)

    p = params_from_dict({"b1": 300.0})
    assert p[PARAM_NAMES.index("b1")] == 300.0
    others = [i for i, n in enumerate(PARAM_NAMES) if n != "b1"]
    np.testing.assert_array_equal(p[others], NOMINAL[others])


# Justification: Table 4 values are the foundation of every EHA result; a
# transcription error would go unnoticed by the algebraic tests above.
def test_table4_values():
    d = dict(zip(PARAM_NAMES, NOMINAL))
    assert d["m"] == 9.32 and d["A1"] == 1.9635e-3 and d["A2"] == 1.2566e-3
    assert d["V10"] == 4.375e-4 and d["V20"] == 2.88e-4 and d["beta_e"] == 5.34e8
    assert d["Kdr"] == pytest.approx(10 * math.pi) and d["D1"] == 5.83e-7
    assert d["CLi"] == 1.51e-15 and d["b1"] == 258 and d["b2"] == 532
    assert d["gamma2"] == 10 and d["gamma3"] == 15
    v = dict(zip(PARAM_NAMES, VARIANCE))
    assert v["m"] == 0.46 and v["gamma3"] == 0.75 and v["D1"] == 0.29e-7
    # variance is ~5 % of nominal where listed (Section 4.2)
    listed = VARIANCE > 0
    np.testing.assert_allclose(VARIANCE[listed] / NOMINAL[listed], 0.05, atol=0.001)


def test_end_stop_contact_holds_the_piston():
    # At +STROKE at rest, a net force into the stop gives no acceleration (the stop reacts);
    # a force away from it accelerates the piston normally.  Symmetric at -STROKE.
    p = np.array(eha.NOMINAL)
    w = np.zeros(3)
    out = np.empty(4)
    eha.rhs(0.0, np.array([eha.STROKE, 0.0, 100e5, 10e5]), 0.0, p, w, out)  # P1 A1 >> P2 A2: pushes +
    assert out[0] == 0.0 and out[1] == 0.0
    eha.rhs(0.0, np.array([eha.STROKE, 0.0, 10e5, 100e5]), 0.0, p, w, out)  # pushes -: leaves the stop
    assert out[1] < 0.0
    eha.rhs(0.0, np.array([-eha.STROKE, 0.0, 10e5, 100e5]), 0.0, p, w, out)
    assert out[0] == 0.0 and out[1] == 0.0
    eha.rhs(0.0, np.array([0.0, 0.0, 100e5, 10e5]), 0.0, p, w, out)  # mid-stroke: free
    assert out[1] > 0.0
