"""The sensor set: which signals are measured, and the estimator that gives the law the rest.

The paper assumes every state is measured (Sec. 2); its future work (Sec. 5) is a plant
measured by fewer sensors in a noisy environment.  ``sensors.measured`` names the measured
physical signals (a physical plant's ``state_names``, e.g. the EHA's ``["x", "P1", "P2"]``;
``x1..xn`` for a canonical plant); ``[]`` means every state (the paper's setting).

A canonical state ``x_k`` of eq. (33) is *measured* when the plant's canonical map gives it
from measured signals alone (its row of the map's Jacobian is zero on every unmeasured
signal): the EHA's ``x3 = (A1 P1 - A2 P2) / m`` (eq. 46) needs both pressures.  The others
come from the estimator (``observer.estimator``):

* ``"kalman"`` (the default, ``"auto"``, when a state is left out): the stationary Kalman
  filter of :mod:`dobtsmc.observers.kalman` on the nominal model linearised at the
  set-point ``x = 0``, with the sensors' noise (``noise.level`` mapped through the
  canonical map) and a process noise per modelled disturbance (``observer.kalman.q``);
* ``"levant"``: the output-chain observer (``controller.feedback = "output"``: ``x1`` only).

The modelled disturbances are the observed mismatched channels and the matched ``d_n``.  A
``d_i`` that the sensors cannot tell from the chain and the channels before it (the EHA measured in
position only: a constant force is an offset of ``x3``) is *folded*: not a state of the estimator
(its effect enters the chain's estimate: the EHA's x3 estimate is x3 + d, the output's x1'', so the
channel DOB fed the estimates sees almost none of it; tests/observers/test_folded_disturbance.py).  When a mismatched
``d_i`` and the matched ``d_n`` cannot both be states (the numerical example in position only),
``observer.kalman.keep`` says which stays: ``"mismatched"`` (channel order) or ``"matched"``;
``"auto"`` (choice, measured on the numerical example, position only): ``"mismatched"`` with
noisy sensors (Fig. 6 noise, median band 0.215 against 0.461 keeping d2), ``"matched"`` with
noise-free ones (max abs x1 over [10, 20] s 4.7e-10 against 1.1e-5 keeping d1).  A sensor set
that leaves a state of the chain itself unobservable is refused, naming the states.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass

import numpy as np

from . import linalg as la
from .errors import ConfigError
from .observers.kalman import chain_model, design, unobservable

__all__ = ["KEY", "AUTO_BANDWIDTH", "suggest", "SensorSet", "jacobian", "resolve", "Estimator", "kalman", "default_q"]

KEY = "sensors.measured"
# choice: the default disturbance bandwidth with noisy sensors (rad/s): the EHA's position-only sweep (discrete loop,
# seeds 0-9, worst x1) is flat from 16 to 20 (0.150 .. 0.169 mm), the numerical example's Fig. 6 noise from 5 to 20
AUTO_BANDWIDTH = 20.0


def suggest(word: str, choices) -> str:
    """``" (did you mean 'x'?)"`` for the closest of ``choices``, else ``""``."""
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


@dataclass(frozen=True)
class SensorSet:
    """A resolved sensor set.

    Attributes
    ----------
    physical : tuple of int
        0-based indices of the measured physical signals (``state_names`` order).
    canonical : tuple of int
        0-based canonical states they give (eq. 33).
    estimator : str
        ``"none"`` (every canonical state measured), ``"kalman"`` or ``"levant"``.
    """

    physical: tuple
    canonical: tuple
    estimator: str

    @property
    def complete(self) -> bool:
        return self.estimator == "none"


def jacobian(fn, point: np.ndarray, rows: int, pn: np.ndarray, t: "float | None" = None) -> np.ndarray:
    """Central-difference Jacobian of ``fn(x, pn, out)`` (``t`` given: ``fn(x, t, pn)``, a scalar) at ``point``."""
    point = np.asarray(point, dtype=np.float64)
    J = np.zeros((rows, point.size))
    for j in range(point.size):
        h = 1e-6 * max(1.0, abs(point[j]))
        up, dn = point.copy(), point.copy()
        up[j] += h
        dn[j] -= h
        if t is None:
            a, b = np.zeros(rows), np.zeros(rows)
            fn(up, pn, a)
            fn(dn, pn, b)
        else:
            a, b = np.array([fn(up, t, pn)]), np.array([fn(dn, t, pn)])
        J[:, j] = (a - b) / (2.0 * h)
    return J


def map_jacobian(model, x0: np.ndarray, rows: int, pn: np.ndarray) -> np.ndarray:
    """``d Phi / dx`` of the canonical map at ``x0``: a physical plant file's exact one (its generated
    ``canonical_jacobian``, bound as ``plant_jacobian``), else central differences of ``plant_canonical``."""
    exact = getattr(model, "plant_jacobian", None)
    if exact is None:
        return jacobian(model.plant_canonical, x0, rows, pn)
    x0 = np.ascontiguousarray(x0, dtype=np.float64)
    out = np.zeros(rows * x0.size)
    exact(x0, pn, out)
    return out.reshape(rows, x0.size)


def set_point(model, n: int, pn: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """The chain state the estimator's model is linearised at: ``x = 0``, or, where the nominal f, g are not finite
    there (a maglev's gap), the output of ``x0`` at rest (``x1 = Phi_1(x0)``, the rest 0)."""
    zero = np.zeros(n)
    try:
        if np.isfinite(model.plant_f(zero, 0.0, pn)) and np.isfinite(model.plant_g(zero, 0.0, pn)):
            return zero
    except ArithmeticError:
        pass
    z = np.zeros(n)
    model.plant_canonical(np.ascontiguousarray(x0, dtype=np.float64), pn, z)
    zero[0] = z[0]
    return zero


def resolve(plant, names: tuple, estimator: str, feedback: str, x0: np.ndarray, pn: np.ndarray, model) -> SensorSet:
    """The :class:`SensorSet` of ``sensors.measured = names`` (``model``: the kernel module with the plant's
    ``plant_canonical``).  Errors name ``sensors.measured`` or ``observer.estimator``."""
    every = tuple(plant.state_names)
    for name in names:
        if name not in every:
            raise ConfigError(
                KEY, name, f"is not a signal of this plant{suggest(name, every)} (signals: {', '.join(every)})"
            )
    physical = tuple(sorted(every.index(nm) for nm in names)) if names else tuple(range(len(every)))
    J = map_jacobian(model, x0, plant.n, pn)
    unmeasured = [j for j in range(len(every)) if j not in physical]
    canonical = tuple(
        k for k in range(plant.n) if np.any(J[k, list(physical)] != 0.0) and np.all(J[k, unmeasured] == 0.0)
    )
    if feedback == "output":  # the Levant chain reads x1 alone: a set that gives more is a contradiction
        if estimator == "kalman" or canonical != (0,):
            raise ConfigError(
                "observer.estimator" if estimator == "kalman" else KEY,
                estimator if estimator == "kalman" else list(names),
                "with controller.feedback = 'output' (the Levant chain on x1 alone) must be x1 alone: "
                "use sensors.measured without controller.feedback",
            )
        return SensorSet(physical, canonical, "levant")
    if len(canonical) == plant.n:
        return SensorSet(physical, canonical, "none")
    if not canonical:
        raise ConfigError(KEY, list(names), "gives no canonical state of eq. (33) on its own: measure more signals")
    kind = "kalman" if estimator in ("auto", "kalman") else "levant"
    if kind == "levant" and canonical != (0,):
        raise ConfigError(
            "observer.estimator",
            "levant",
            f"needs x1 alone measured (the output chain); this set measures "
            f"{', '.join(f'x{k + 1}' for k in canonical)}: use 'kalman'",
        )
    return SensorSet(physical, canonical, kind)


@dataclass(frozen=True)
class Estimator:
    """The Kalman estimator of a scenario: its structure and gain (``M`` row-major), and what it folded."""

    meas: tuple
    chan: tuple
    gain: tuple
    folded: tuple
    design: object


def _scale(plant, x0: np.ndarray) -> np.ndarray:
    """A typical magnitude per physical state (``plant.scale``, else ``max(1, |x0|)``)."""
    if plant.scale:
        return np.asarray(plant.scale, dtype=np.float64)
    return np.maximum(1.0, np.abs(np.asarray(x0, dtype=np.float64)))


def kalman(
    plant, spec_like, sensors: SensorSet, std: np.ndarray, x0: np.ndarray, pn: np.ndarray, model, q
) -> Estimator:
    """Design the Kalman estimator for ``sensors`` (``spec_like``: ``n``, ``Ts``, ``channels``, ``kalman_r``).

    ``q``: the process noise per channel ``d_1..d_n`` (``observer.kalman.q``).  The noise
    of the measured canonical states is the sensors' (``std``, per physical signal, a
    noise-free one at ``kalman_r`` times its scale) through the canonical map's Jacobian.
    """
    n, Ts = plant.n, spec_like.Ts
    J = map_jacobian(model, x0, n, pn)
    floor = spec_like.kalman_r * _scale(plant, x0)
    sd = np.where(std > 0, std, floor)
    Jm = J[list(sensors.canonical)][:, list(sensors.physical)]
    R = la.matmul(la.matmul(Jm, np.diag(sd[list(sensors.physical)] ** 2)), Jm.T)  # fixed order: no BLAS
    zero = set_point(model, n, pn, x0)
    a = jacobian(model.plant_f, zero, 1, pn, t=0.0)[0]
    b = float(model.plant_g(zero, 0.0, pn))
    C = np.zeros((len(sensors.canonical), n))
    for row, k in enumerate(sensors.canonical):
        C[row, k] = 1.0
    A0, _, _, names0 = chain_model(n, a, b, ())
    lost = unobservable(A0, C, names0)
    if lost:
        raise ConfigError(
            KEY,
            [plant.state_names[j] for j in sensors.physical],
            f"leaves {', '.join(lost)} of the chain (eq. 33) unobservable: measure more signals",
        )
    noisy = bool(np.any(std[list(sensors.physical)] > 0))
    keep = spec_like.kalman_keep if spec_like.kalman_keep != "auto" else ("mismatched" if noisy else "matched")
    order = sorted(set(spec_like.channels) | {n - 1})
    if keep == "matched":
        order = [n - 1] + order[:-1] if order[-1] == n - 1 else order
    chan, folded = [], []
    for i in order:  # a d_i that cannot be told apart from the chain and the d_j kept before it is folded
        A, _, _, names = chain_model(n, a, b, chan + [i])
        Cx = np.hstack([C, np.zeros((C.shape[0], A.shape[0] - n))])
        (folded if unobservable(A, Cx, names) else chan).append(i)
    chan.sort()
    bw = spec_like.kalman_bw or (AUTO_BANDWIDTH if noisy else np.pi / (10 * Ts))
    qs = {i: float(q[i]) for i in chan} if q else default_q(chan, sensors.canonical, R, bw)
    d = design(n, a, b, Ts, list(sensors.canonical), R, qs)
    return Estimator(tuple(sensors.canonical), tuple(chan), tuple(d.M.ravel()), tuple(folded), d)


def default_q(chan, measured, R: np.ndarray, bandwidth: float) -> dict:
    """The default process noise (``observer.kalman.q = []``): ``q_i = min_k R_kk w^(2 m_ik)``.

    For a measured ``x_k`` (``k <= i``) the white noise driving ``d_i''`` reaches ``x_k``
    through ``m_ik = i - k + 3`` integrators (``r_i``, ``d_i``, ``x_i``, ..., ``x_k``), and
    the stationary filter of such a chain measured with noise ``R_kk`` has the bandwidth
    ``(q / R_kk)^(1 / (2 m_ik))``: this ``q`` puts the disturbance estimate's bandwidth at
    ``w = observer.kalman.bandwidth`` (rad/s) as seen from the most direct sensor.  The power is
    a product (:func:`dobtsmc.linalg.ipow`), not libm's ``pow``, so ``q`` has the same bits everywhere.
    """
    out = {}
    for i in chan:
        reach = [R[row, row] * la.ipow(bandwidth, 2 * (i - k + 3)) for row, k in enumerate(measured) if k <= i]
        out[i] = float(min(reach)) if reach else float(R[0, 0] * la.ipow(bandwidth, 6))
    return out
