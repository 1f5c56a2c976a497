"""What a check's run rests on, for information: the nominal model the controller uses against the
simulated plant, and what a sensor set's Kalman estimator measures and models."""

from __future__ import annotations

from .report import INFO, CheckItem

__all__ = ["actuator_item", "estimator_item", "model_item", "pid_item"]


def pid_item(sc, controller: str) -> CheckItem:
    """INFO for the PID baseline: its gains as used and, on the sampled nominal chain linearised at the origin
    (the model of its design rule, :mod:`dobtsmc.controllers.pid`), the crossover and the phase margin they give."""
    import cmath
    import math

    import numpy as np

    from ...controllers import pid
    from ...scenario.specs import nominal_model

    spec = sc.spec(controller)
    kp, ki, kd, tf = spec.pid_gains
    a, b = pid.nominal_chain(nominal_model(sc.plant, spec.n, spec.channels), spec.n, sc.pn)
    delay = int(sc.sections.sim.delay)
    w = np.logspace(-3, math.log10(math.pi / spec.Ts), 4000)
    w = w[w < math.pi / spec.Ts]
    L = np.array([pid.loop_response((kp, ki, kd, tf), a, b, x, spec.Ts, delay) for x in w])
    cross = np.nonzero(np.diff(np.sign(np.abs(L) - 1.0)))[0]
    data = {"kp": kp, "ki": ki, "kd": kd, "tf": tf}
    txt = f"PID gains K_p = {kp:.6g}, K_i = {ki:.6g}, K_d = {kd:.6g}, T_f = {tf:.6g} s"
    if cross.size:
        k = int(cross[-1])
        pm = 180.0 + math.degrees(cmath.phase(L[k]))
        pm = (pm + 180.0) % 360.0 - 180.0
        data.update(crossover=float(w[k]), phase_margin_deg=pm)
        txt += f"; on the nominal chain: crossover {w[k]:.6g} rad/s, phase margin {pm:.3g} deg"
    return CheckItem("pid_design", INFO, txt, data)


def actuator_item(metrics: dict, t_run: float) -> "CheckItem | None":
    """INFO with ``plant.u_limit`` / ``plant.u_rate_limit`` set: the time the run's input spent at a limit (where
    the law's guarantees assume an unsaturated input); ``None`` without a limit."""
    parts, data = [], {}
    for key, what in (("u_at_limit_s", "at u_min or u_max (plant.u_limit)"), ("u_at_rate_limit_s", "at the slew "
                      "limit (plant.u_rate_limit)")):  # fmt: skip
        if key in metrics:
            parts.append(f"{metrics[key]:.6g} s ({100 * metrics[key] / t_run:.3g} % of the run) {what}")
            data[key] = metrics[key]
    if not parts:
        return None
    return CheckItem("actuator", INFO, "the input spent " + "; ".join(parts), data)


def model_item(sc) -> CheckItem:
    """The nominal model (``plant.nominal``: what the controller, its observers and these checks use)
    against the simulated plant (``plant.params`` and ``plant.variation``), parameter by parameter."""
    params = sc.plant.params
    if not params:
        return CheckItem("model", INFO, "the plant declares no parameters: the controller's model is the plant")
    diff = {
        q.name: {"nominal": float(sc.pn[i]), "plant": float(sc.p[i])}
        for i, q in enumerate(params)
        if float(sc.p[i]) != float(sc.pn[i])
    }
    if not diff:
        return CheckItem("model", INFO, "the simulated plant's parameters equal the nominal model (plant.nominal)")
    parts = []
    for name, v in diff.items():
        rel = f" ({(v['plant'] / v['nominal'] - 1) * 100:+.3g} %)" if v["nominal"] else ""
        parts.append(f"{name} = {v['plant']:.6g} vs {v['nominal']:.6g}{rel}")
    return CheckItem(
        "model",
        INFO,
        f"the simulated plant differs from the nominal model the controller uses in {len(diff)} of "
        f"{len(params)} parameters: {', '.join(parts)}; the mismatch is part of the measured lumped "
        "disturbances below",
        {"differ": diff},
    )


def estimator_item(sc, spec) -> CheckItem:
    """INFO with a sensor set's Kalman estimator (docs/sensing.md): what it measures, which disturbances are its
    states and which it leaves out.  A left-out one ends up in the estimate of the chain state it enters (the
    EHA in position only: x3's estimate is x3 + d, the output's x1''), so a channel DOB fed the estimates sees
    almost none of it and TSMC runs on the output's derivatives: say so, it changes what a comparison means."""
    labels = sc.plant.disturbance_labels()
    states = [f"x{i + 1}" for i in spec.kf_meas]
    kept = [labels[i] for i in spec.kf_chan]
    left = [labels[i] for i in sorted({*spec.channels, spec.n - 1} - set(spec.kf_chan))]
    txt = (
        f"sensors.measured = {list(spec.measured)}: the Kalman estimator measures {', '.join(states)} of the chain "
        f"and models {', '.join(kept) or 'no disturbance'} as {'disturbance states' if len(kept) > 1 else 'a disturbance state'}"
    )
    if left:
        txt += (
            f"; {', '.join(left)} {'is' if len(left) == 1 else 'are'} not, so its effect is in the estimate of the "
            "chain state it "
            "enters: a channel DOB fed the estimates sees almost none of it, and TSMC acts on the output's "
            "derivatives (docs/sensing.md, 'What the estimator's states are in position only')"
        )
    return CheckItem("estimator", INFO, txt, {"measured": states, "disturbance_states": kept, "left_out": left})
