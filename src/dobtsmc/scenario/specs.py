"""The controller specs of a scenario: one :class:`~dobtsmc.controllers.spec.ControllerSpec` per controller,
each value from its row of :mod:`dobtsmc.controllers.params` (``controller.<kind>.<name>`` over the shared
key), and, with a sensor set that leaves states out, its estimator's design (:mod:`dobtsmc.sensors`)."""

from __future__ import annotations

import types

import numpy as np

from ..controllers.params import ESTIMATORS, KEEPS, PARAMS, kalman_q, lookup
from ..controllers.spec import CONTROLLERS, ControllerSpec
from ..errors import ConfigError
from ..validate import choice, number, number_list, str_list

__all__ = ["controller_specs", "controller_spec", "z0_list"]


def controller_specs(data: dict, plant, dt: float, channels, reference, sensing) -> dict:
    """``{kind: ControllerSpec}`` for every controller; ``reference = (kind, bandwidth)``, ``sensing = (plant, x0,
    pn, std, quantum)``."""
    return {
        kind: controller_spec(data, kind, plant.n, dt, channels, plant.nphys, reference, sensing)
        for kind in CONTROLLERS
    }


def controller_spec(data, kind, n, dt, channels, nphys, reference=("none", 0.0), sensing=None) -> ControllerSpec:
    """The :class:`ControllerSpec` of ``kind``: one value per row of ``controllers/params.py``
    (``controller.<kind>.<name>`` wins over ``controller.<name>``, :func:`~dobtsmc.controllers.params.lookup`);
    the spec checks every value once, under the key it came from.  ``sensing = (plant, x0, pn, std, quantum)``: the
    sensor set (:mod:`dobtsmc.sensors`) and, when it leaves states out, the estimator's design."""
    obs = data["observer"]
    values, keys = {}, {}
    for p in PARAMS:
        if p.scenario:
            keys[p.field], values[p.field] = lookup(data, kind, p)
    values.update(_estimator(values, n, dt, channels, sensing))
    if kind == "pid":
        values["pid_gains"] = _pid_gains(data, values, n, dt, channels, sensing)
    return ControllerSpec(
        kind=kind,
        n=n,
        Ts=dt,
        channels=channels,
        **values,
        dob_z0=z0_list("observer.dob.z0", obs["dob"]["z0"], n + 1, len(channels)),
        eso_z0=z0_list("observer.eso.z0", obs["eso"]["z0"], 2, len(channels)),
        ny=nphys,
        reference=reference[0],
        ref_bandwidth=reference[1],
        keys=tuple(keys.items()),
    )


def _pid_gains(data, values: dict, n: int, dt: float, channels, sensing) -> tuple:
    """The PID's ``(K_p, K_i, K_d, T_f)``: gains given by hand with ``T_f = K_d / (N K_p)``; ``"auto"`` ones from
    the design rule of :mod:`dobtsmc.controllers.pid` on the nominal chain (``sensing``'s plant and ``pn``), whose
    ``T_f`` is kept when every gain is the rule's.  A rule that fails (a plant numba cannot compile, a crossover
    the PID cannot have) is an error only when ``controller.run`` runs the PID (else its gains are 0: the others'
    scenario loads, and reports, as before)."""
    from ..controllers import pid

    given = [values[k] for k in ("kp", "ki", "kd")]
    N = number("controller.pid_filter", values["pid_filter"], positive=True)
    rule = (0.0, 0.0, 0.0, 0.0)
    if any(g == "auto" for g in given) and sensing is not None:
        try:
            rule = _pid_rule(pid, data, values, n, dt, channels, sensing)
        except Exception:  # noqa: BLE001 (a plant numba cannot compile, a rule that cannot serve it)
            if "pid" in data["controller"]["run"]:
                raise
            rule = (0.0, 0.0, 0.0, 0.0)  # not run by default: the others' scenario loads (and reports) as before
    kp, ki, kd = (float(r) if g == "auto" else float(g) for g, r in zip(given, rule))
    tf = rule[3] if all(g == "auto" for g in given) else pid.hand_filter(kp, kd, N)
    return (kp, ki, kd, tf)


def _pid_rule(pid, data, values, n, dt, channels, sensing) -> tuple:
    """The design rule's ``(K_p, K_i, K_d, T_f)`` on the nominal chain of ``sensing``'s plant and ``pn``."""
    plant, _, pn = sensing[:3]  # (plant, x0, pn, noise std, noise quantum)
    a, b = pid.nominal_chain(nominal_model(plant, n, channels), n, pn)
    crossover = number("controller.pid_crossover", values["pid_crossover"], nonneg=True)
    margin = number("controller.pid_margin", values["pid_margin"], positive=True)
    delay = int(data["sim"].get("delay", 0))
    return pid.design(a, b, dt, delay=delay, crossover=crossover, margin=margin)


def _estimator(values: dict, n: int, dt: float, channels, sensing) -> dict:
    """The spec's sensor-set fields: the output chain for ``levant``; the Kalman design's ``kf_*`` for ``kalman``."""
    from .. import sensors

    names = tuple(str_list("sensors.measured", values["measured"]))
    estimator = choice("observer.estimator", values["estimator"], ESTIMATORS)
    q = kalman_q("observer.kalman.q", values["kalman_q"], n)
    if sensing is None or (not names and values["feedback"] != "output"):
        if estimator == "kalman":
            raise ConfigError("observer.estimator", estimator, "needs sensors.measured to leave a state out")
        return {}
    plant, x0, pn, std, *rest = sensing
    quantum = np.asarray(rest[0], dtype=np.float64) if rest else None
    if values["feedback"] == "output" and not names:  # today's output feedback: the Levant chain, nothing to design
        if estimator == "kalman":
            raise ConfigError(
                "observer.estimator", estimator, "is not for controller.feedback = 'output' (the Levant chain)"
            )
        return {}
    model = nominal_model(plant, n, channels)
    sset = sensors.resolve(plant, names, estimator, values["feedback"], x0, pn, model)
    if sset.estimator == "levant":
        return {"feedback": "output"}
    if sset.complete:
        if estimator == "kalman":
            raise ConfigError("observer.estimator", estimator, "needs sensors.measured to leave a state out")
        return {}
    kq = tuple(float(x) for x in q)
    like = types.SimpleNamespace(
        n=n,
        Ts=dt,
        channels=channels,
        kalman_bw=values["kalman_bw"],
        kalman_keep=choice("observer.kalman.keep", values["kalman_keep"], KEEPS),
    )
    try:
        est = sensors.kalman(plant, like, sset, np.asarray(std, dtype=np.float64), x0, pn, model, kq, quantum)
    except np.linalg.LinAlgError as exc:  # the Riccati equation has no stabilising solution at these numbers
        raise ConfigError(
            "observer.kalman.bandwidth",
            values["kalman_bw"],
            f"gives no Kalman design at sim.dt = {dt:g} ({exc}): a lower bandwidth or an explicit observer.kalman.q",
        ) from None
    return {"kf_meas": est.meas, "kf_chan": est.chan, "kf_gain": est.gain}


def nominal_model(plant, n: int, channels) -> object:
    """The kernel module of a plain state-feedback structure: its ``plant_canonical``, ``plant_f``, ``plant_g``."""
    from ..controllers.kernel import load_kernel
    from ..controllers.layout import Layout

    return load_kernel(Layout(n, plant.nphys, tuple(channels)), plant)


def z0_list(key, v, N, nch) -> "tuple | None":
    """``observer.*.z0``: ``[]`` (Remark 4) or ``N`` numbers per observed channel, as a tuple of tuples."""
    if v == []:
        return None
    if not isinstance(v, list):
        raise ConfigError(key, v, f"must be [] (Remark 4) or a list of {N} numbers")
    rows = v if v and isinstance(v[0], list) else [v]
    if len(rows) != nch:
        raise ConfigError(key, v, f"must hold one list of {N} numbers per observed channel ({nch})")
    return tuple(tuple(number_list(key, r, N)) for r in rows)
