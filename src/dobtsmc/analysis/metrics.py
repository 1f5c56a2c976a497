"""Performance metrics of one run: settle time, bands, estimation error, chattering, peaks, the step and
disturbance responses (:mod:`.response`).  Each metric is a row of :mod:`.metric_table` (unit, meaning)."""

from __future__ import annotations

import numpy as np

from . import response
from .actuator import actuator_metrics

__all__ = [
    "settle_entry",
    "settle_time",
    "window_mask",
    "band",
    "total_variation_per_s",
    "default_window",
    "settle_until",
    "settle_dwell",
    "matched_label",
    "compute_metrics",
    "step_band",
    "step_metrics",
    "STEP_FIELDS",
    "SEGMENT_FIELDS",
    "BLOCK_FIELDS",
    "segment_metrics",
    "step_columns",
    "flat_steps",
    "event_metrics",
    "run_response_metrics",
    "tracking_metrics",
    "ESTIMATION_KEYS",
    "moving_average",
    "reach_time",
    "estimation_error_metrics",
    "explain_metrics",
]


def settle_entry(t, x, band, until=None) -> float:
    """First time after which ``|x| <= band`` holds up to ``until`` (reach *and* stay), with no
    minimum time in the band; ``nan`` if ``|x| > band`` at the last sample before ``until``."""
    t = np.asarray(t)
    x = np.asarray(x)
    m = t <= (t[-1] if until is None else until)
    out = np.abs(x[m]) > band
    if not out.any():
        return float(t[0])
    last = int(np.nonzero(out)[0][-1])
    if last + 1 >= m.sum():
        return float("nan")
    return float(t[last + 1])


def settle_time(t, x, band, until=None, dwell: float = 0.0) -> float:
    """:func:`settle_entry`, if ``|x|`` then stays in the band for at least ``dwell`` seconds
    (``metrics.settle_dwell``) before the check ends; else ``nan``.

    An oscillation that is in the band only for the last moments of the check is not settled.
    """
    ts = settle_entry(t, x, band, until)
    t = np.asarray(t)
    end = float(t[t <= (t[-1] if until is None else until)][-1])
    if ts == ts and end - ts < dwell * (1.0 - 1e-12):  # (a relative slack for the float grid)
        return float("nan")
    return ts


def window_mask(t, window) -> np.ndarray:
    """Boolean mask of ``t`` in ``[t0, t1]``."""
    return (t >= window[0]) & (t <= window[1])


def band(x, mask) -> list:
    """``[min, max]`` of ``x`` over the mask."""
    v = np.asarray(x)[mask]
    return [float(v.min()), float(v.max())]


def total_variation_per_s(t, u, mask) -> float:
    """Chattering index: total variation of ``u`` per second over the mask."""
    tt = t[mask]
    uu = np.asarray(u)[mask]
    dur = float(tt[-1] - tt[0]) if tt.size > 1 else float("nan")
    return float(np.abs(np.diff(uu)).sum() / dur)


def default_window(sec, t_end) -> list:
    """``metrics.window`` of the scenario's sections ``sec`` (:class:`~dobtsmc.scenario.Sections`), or the last
    half of the run."""
    w = sec.metrics.window
    return [0.5 * t_end, t_end] if not w else [float(w[0]), float(w[1])]


def settle_until(sec, t_end) -> float:
    """``metrics.settle_until`` or the first disturbance switch-on after 0 (else ``t_end``)."""
    s = sec.metrics.settle_until
    if s is not None:
        return float(s)
    ons = [float(v) for v in sec.disturbance.on.values() if float(v) > 0]
    return min(ons) if ons else t_end


def settle_dwell(sec) -> float:
    """``metrics.settle_dwell``: the least time (s) ``|x1|`` must stay in the band for a settle time."""
    return float(sec.metrics.settle_dwell)


def matched_label(names) -> str:
    """Name of the recorded matched disturbance d_n (the last lumped disturbance column) among a record's ``names``."""
    n = sum(1 for nm in names if nm[:1] == "x" and nm[1:].isdigit())  # canonical x1..xn lead
    return names[names.index("sigma_est") + n]  # lumped d_1..d_n follow sigma_est


@np.errstate(over="ignore", invalid="ignore")  # a run diverged to the float limit: inf / nan metrics, no warnings
def compute_metrics(result) -> dict:
    """Metrics of a :class:`~dobtsmc.SimulationResult` as a JSON-ready dict.

    Keys: ``settle_time_s`` (``|x1|`` within ``metrics.settle_band``, reach and stay, checked up to
    :func:`settle_until`), ``x1_band``, ``x2_band``, ``d1_error_band`` (estimate minus true value of the first
    observed mismatched disturbance; ``None`` for TSMC), ``sigma_band``, ``u_band``, ``u_tv_per_s``, ``x1_peak``
    (max ``|x1|`` in the window), ``u_peak`` (max ``|u|`` over the run), ``window_s``, ``sign_agreement`` (fraction
    of window samples where the sign used equals the exact ``sgn(sigma)``), ``dn_error_band`` (eq. 32's estimate of
    the matched ``d_n`` minus the true one, when that observer runs); with output feedback ``sign_agreement`` is
    left out (the exact sigma of the output chain needs derivatives of the disturbances) and ``yhat_error_band`` /
    ``ydot_error_band`` give the output observer's error on ``y = x1`` and on ``y' = x2 + d1``; physical plants
    ``<state>_range`` (whole run); a reference :func:`tracking_metrics`; and the whole run's responses,
    :func:`run_response_metrics` (IAE, ISE, ITAE, control energy, the initial response). Units and meanings:
    :mod:`.metric_table`; the disturbance responses: :func:`event_metrics`.
    """
    sec, t = result.sections, result.t
    t_end = float(t[-1])
    win = default_window(sec, t_end)
    m = window_mask(t, win)
    if not m.any():
        raise ValueError(f"metrics.window = {win} holds no sample of the run [0, {t_end}]")
    x1 = result["x1"]
    out = {
        "settle_time_s": settle_time(
            t, x1, float(sec.metrics.settle_band), settle_until(sec, t_end), settle_dwell(sec)
        ),
        "x1_band": band(x1, m),
        "x2_band": band(result["x2"], m),
        "d1_error_band": None,
        "sigma_band": band(result["sigma"], m),
        "u_band": band(result["u"], m),
        "u_tv_per_s": total_variation_per_s(t, result["u"], m),
        "x1_peak": float(np.abs(x1[m]).max()),
        "u_peak": float(np.abs(result["u"]).max()),
        "window_s": win,
    }
    output = "Dhat" in result.names  # output feedback: the output-chain observer's estimates
    if output:
        out["yhat_error_band"] = band(result["yhat_d0"] - x1, m)
        d1 = result[result.names[result.names.index("sigma_est") + 1]]  # channel 1's lumped d as the model sees it
        out["ydot_error_band"] = band(result["yhat_d1"] - (result["x2"] + d1), m)
    if "sgn_used" in result and not output:  # how often the deployed sign source agrees with the exact sgn(sigma)
        out["sign_agreement"] = float(np.mean(result["sgn_used"][m] == np.sign(result["sigma"][m])))
    hats = [n for n in result.names if n.endswith("_hat")]
    if hats:
        true = hats[0][:-4]
        out["d1_error_band"] = band(result[hats[0]] - result[true], m)
    zn = [nm for nm in result.names if nm.startswith("z5_ch")]  # eq. (32): z5 = dhat_n
    if zn:
        out["dn_error_band"] = band(result[zn[0]] - result[matched_label(result.names)], m)
    for name in result.names:
        if name.startswith("plant_"):
            v = result[name]
            out[f"{name[6:]}_range"] = [float(v.min()), float(v.max())]
    if "e1" in result.names:
        out.update(tracking_metrics(result, m))
    out.update(run_response_metrics(result))
    return out


def step_band(sec, size: float) -> float:
    """The settle band of a step of ``size``: ``metrics.step_settle_fraction`` of ``|size|`` when it is set
    (> 0), else ``metrics.settle_band`` (absolute, in x1's unit); ``sec``: the scenario's sections (checked
    there: a finite number >= 0)."""
    frac = float(sec.metrics.step_settle_fraction)
    return frac * abs(size) if frac > 0 and size != 0 else float(sec.metrics.settle_band)


def step_metrics(result, steps: list) -> list:
    """Per step ``[t_i, v_i]`` of a steps reference, from ``t_i`` up to the next event (the next step or a
    disturbance switch-on, whichever comes first; :func:`~.response.event_times`), the last to the end:

    ``t``, ``value``, ``t_end`` (where the step's metrics end); ``overshoot`` (how far ``x1`` goes past
    ``v_i`` in the step's direction, in x1's unit, >= 0) and ``overshoot_pct`` (of the step
    ``|v_i - v_(i-1)|``, ``v_(-1) = 0``); ``rise_time_s`` (10-90 % of the way from ``x1(t_i)``, where the
    step finds it, to ``v_i``);
    ``settle_time_s``, from ``t_i``, of ``e1 = x1 - r`` (the prefiltered reference) into the step's band
    (:func:`step_band`) by the rule of :func:`settle_time` (reach, stay, at least ``metrics.settle_dwell``
    before the step's end), and ``settle_command_s`` the same of ``x1 - v_i`` (the command itself);
    ``iae``, ``ise``, ``itae`` of ``x1 - v_i`` and ``u_energy`` (``int u^2 dt``) over the step.
    """
    sec, t = result.sections, result.t
    dwell = settle_dwell(sec)
    x1, e1, u = result["x1"], result["e1"], result["u"]
    t_run = float(t[-1])
    events = response.event_times(sec, t_run)
    out, prev = [], 0.0
    for t0, v in steps:
        t1 = response.next_event(events, float(t0))
        m = (t >= t0) & (t < t1)
        if not m.any():
            break
        size = float(v) - prev
        over = response.overshoot(x1[m], float(v), size)
        band_ = step_band(sec, size)
        tr, err = t[m], x1[m] - float(v)
        out.append(
            {
                "t": float(t0),
                "value": float(v),
                "t_end": min(float(t1), t_run),
                "overshoot": over,
                "overshoot_pct": 100.0 * over / abs(size) if size else None,
                "rise_time_s": response.rise_time(tr, x1[m], float(x1[m][0]), float(v)),
                "settle_time_s": settle_time(tr - t0, e1[m], band_, None, dwell),
                "settle_command_s": settle_time(tr - t0, err, band_, None, dwell),
                "iae": response.iae(tr, err),
                "ise": response.ise(tr, err),
                "itae": response.itae(tr, err, float(t0)),
                "u_energy": response.control_energy(tr, u[m], min(float(t1), t_run)),
            }
        )
        prev = float(v)
    return out


# per step: the study table's columns (steps_<i>_<field>), the first four as they have always been
STEP_FIELDS = (
    "overshoot",
    "overshoot_pct",
    "settle_time_s",
    "settle_command_s",
    "rise_time_s",
    "iae",
    "ise",
    "itae",
    "u_energy",
)
# per segment of a profile: the step's fields and the tracking error of x1 against the profile itself
SEGMENT_FIELDS = STEP_FIELDS + ("track_max", "track_rms")
BLOCK_FIELDS = {"steps": STEP_FIELDS, "segments": SEGMENT_FIELDS}  # the per-block metrics a study flattens


def segment_metrics(result, points: list) -> list:
    """Per segment of a profile reference ``[[t_0, r_0], ...]``: segment ``i`` runs from ``t_i`` up to the next
    event (the next point or a disturbance switch-on), the last to the end, and goes from ``r_i`` (``start``)
    to ``r_(i+1)`` (``value``; the last: ``r_i``, a hold).  ``kind``: ``"ramp"`` or ``"hold"``; the fields of
    :func:`step_metrics` with the command ``c(t)`` the profile itself (``settle_command_s``, ``iae``, ``ise``,
    ``itae`` of ``x1 - c``) and the segment's size ``value - start`` (a hold: the change of the segment
    before it, whose overshoot and settling it shows); ``track_max`` and ``track_rms``: max and RMS of
    ``|x1 - c|`` over the segment (a ramp's tracking error over the ramp)."""
    from ..controllers.prefilter import profile_at

    sec, t = result.sections, result.t
    dwell = settle_dwell(sec)
    x1, e1, u = result["x1"], result["e1"], result["u"]
    err_all = x1 - profile_at(points, t)
    t_run = float(t[-1])
    events = response.event_times(sec, t_run)
    out = []
    for i, (t0, v0) in enumerate(points):
        t0, v0 = float(t0), float(v0)
        t1 = response.next_event(events, t0)
        m = (t >= t0) & (t < t1)
        if not m.any():
            break
        value = float(points[i + 1][1]) if i + 1 < len(points) else v0
        size = value - v0 if value != v0 else v0 - (float(points[i - 1][1]) if i else v0)
        over = response.overshoot(x1[m], value, size)
        band_ = step_band(sec, size)
        tr, err = t[m], err_all[m]
        out.append(
            {
                "t": t0,
                "start": v0,
                "value": value,
                "kind": "ramp" if value != v0 else "hold",
                "t_end": min(float(t1), t_run),
                "overshoot": over,
                "overshoot_pct": 100.0 * over / abs(size) if size else None,
                "rise_time_s": response.rise_time(tr, x1[m], float(x1[m][0]), value),
                "settle_time_s": settle_time(tr - t0, e1[m], band_, None, dwell),
                "settle_command_s": settle_time(tr - t0, err, band_, None, dwell),
                "iae": response.iae(tr, err),
                "ise": response.ise(tr, err),
                "itae": response.itae(tr, err, t0),
                "u_energy": response.control_energy(tr, u[m], min(float(t1), t_run)),
                "track_max": float(np.max(np.abs(err))),
                "track_rms": float(np.sqrt(np.mean(err * err))),
            }
        )
    return out


def step_columns(count: int, block: str = "steps") -> tuple:
    """The flat names of :func:`step_metrics` (``block`` ``"segments"``: :func:`segment_metrics`) for ``count``
    steps: ``<block>_<i>_<field>`` (``i`` the index in ``reference.steps`` / ``.profile``, from 0; ``field``
    one of :data:`BLOCK_FIELDS` ``[block]``), as a study's table holds them."""
    return tuple(f"{block}_{i}_{f}" for i in range(count) for f in BLOCK_FIELDS[block])


def flat_steps(steps: list, count: int, block: str = "steps") -> dict:
    """:func:`step_metrics`' (or :func:`segment_metrics`') list as :func:`step_columns` (``None`` for a step
    the run did not reach, and for ``overshoot_pct`` of a step of size 0)."""
    out = dict.fromkeys(step_columns(count, block))
    for i, s in enumerate(steps[:count]):
        for f in BLOCK_FIELDS[block]:
            out[f"{block}_{i}_{f}"] = None if s.get(f) is None else float(s[f])
    return out


def _tracked_error(result) -> np.ndarray:
    """The error a response is judged on: ``e1`` with a reference, else ``x1`` (regulation to 0)."""
    return result["e1"] if "e1" in result.names else result["x1"]


def event_metrics(result) -> list:
    """Per disturbance switch-on during the run (:func:`~.response.switch_ons`), up to the next event: ``t``,
    ``input``, ``t_end``, ``peak`` (max ``|error|``, the error of :func:`_tracked_error`), ``peak_time_s``
    (from the switch-on), ``recovery_time_s`` (from the switch-on, ``|error|`` back within
    ``metrics.settle_band`` by the rule of :func:`settle_time`) and ``iae`` (``int |error| dt``)."""
    sec, t = result.sections, result.t
    t_run = float(t[-1])
    events = response.event_times(sec, t_run)
    err = _tracked_error(result)
    band_, dwell = float(sec.metrics.settle_band), settle_dwell(sec)
    out = []
    for t0, name in response.switch_ons(sec, t_run):
        t1 = response.next_event(events, t0)
        m = (t >= t0) & (t < t1)
        if not m.any():
            continue
        tr, e = t[m], err[m]
        k = int(np.nanargmax(np.abs(e))) if np.isfinite(e).any() else 0
        out.append(
            {
                "t": t0,
                "input": name,
                "t_end": min(float(t1), t_run),
                "peak": float(np.abs(e[k])),
                "peak_time_s": float(tr[k] - t0),
                "recovery_time_s": settle_time(tr - t0, e, band_, None, dwell),
                "iae": response.iae(tr, e),
            }
        )
    return out


def run_response_metrics(result) -> dict:
    """Over the whole run: IAE, ISE, ITAE of ``x1`` (regulation) or ``e1`` (a reference) and the control
    energy ``u_energy``, the time at an input limit (:func:`actuator_metrics`); in regulation from ``x1(0) != 0``
    the initial response up to the first event: ``x1_rise_time_s`` (from 90 % to 10 % of ``x1(0)``), ``x1_overshoot`` (past 0) and ``x1_overshoot_pct``."""
    t = result.t
    sig = "e1" if "e1" in result.names else "x1"
    e = result[sig]
    out = {
        f"{sig}_iae": response.iae(t, e),
        f"{sig}_ise": response.ise(t, e),
        f"{sig}_itae": response.itae(t, e, float(t[0])),
        "u_energy": response.control_energy(t, result["u"]),
        **actuator_metrics(result),
    }
    x0 = float(e[0])
    if sig == "x1" and x0 != 0.0 and np.isfinite(x0):
        t1 = response.next_event(response.event_times(result.sections, float(t[-1])), float(t[0]))
        m = t < t1
        over = response.overshoot(e[m], 0.0, -x0)
        out["x1_rise_time_s"] = response.rise_time(t[m], e[m], x0, 0.0)
        out["x1_overshoot"] = over
        out["x1_overshoot_pct"] = 100.0 * over / abs(x0)
    return out


def tracking_metrics(result, mask) -> dict:
    """With a reference: ``e1_band`` (``[lo, hi]`` of ``e1 = x1 - r`` over the window ``mask``, as ``x1_band``
    is of ``x1``), ``e1_rms`` (its root mean square there), ``e1_settle_time_s`` (the rule of
    ``settle_time_s`` on ``e1``), with a steps reference ``steps`` (:func:`step_metrics`), with a profile
    ``segments`` (:func:`segment_metrics`)."""
    sec, e1 = result.sections, result["e1"]
    e, t_end = e1[mask], float(result.t[-1])
    band_ = float(sec.metrics.settle_band)
    out = {
        "e1_band": band(e1, mask),
        "e1_rms": float(np.sqrt(np.mean(e * e))),
        "e1_settle_time_s": settle_time(result.t, e1, band_, settle_until(sec, t_end), settle_dwell(sec)),
    }
    steps = sec.reference.steps
    if steps:
        out["steps"] = step_metrics(result, steps)
    if sec.reference.profile:
        out["segments"] = segment_metrics(result, sec.reference.profile)
    return out


# ----------------------------------------------------------------------------- estimation error
ESTIMATION_KEYS = ("est_conv_time_s", "est_peak", "est_overshoot", "est_noise_rms", "est_noise_band")


def moving_average(x, width) -> np.ndarray:
    """Centred moving average over ``width`` samples (``width <= 1``: ``x`` itself).

    The ends are averaged over the samples that exist (no zero padding).
    """
    x = np.asarray(x, dtype=np.float64)
    width = int(width)
    if width <= 1 or x.size == 0:
        return x
    k = np.ones(width)
    s = np.convolve(x, k, mode="same")
    c = np.convolve(np.ones_like(x), k, mode="same")
    return s / c


def reach_time(t, x, tol, t0, t1=None) -> float:
    """Time from ``t0`` until ``|x| <= tol`` first holds (first passage, not "reach and stay").

    Under measurement noise a "reach and stay" criterion measures the noise, not the
    convergence; the first entry into the band is the convergence time of finite-time
    observer theory.  Returns ``nan`` if the band is not reached in ``[t0, t1]``.
    """
    t = np.asarray(t)
    m = (t >= t0) & (t <= (t[-1] if t1 is None else t1))
    inside = np.abs(np.asarray(x)[m]) <= tol
    if not inside.any():
        return float("nan")
    return float(t[m][int(np.argmax(inside))] - t0)


def estimation_error_metrics(
    result, *, t0=0.0, horizon=1.0, conv_band=None, band_frac=0.1, smooth_s=0.0, late=None
) -> dict:
    """Transient and noise metrics of the first disturbance estimation error (Fig. 6 study).

    The error is ``e = <label>_hat - <label>`` of the first observed channel.

    Parameters
    ----------
    result : SimulationResult
    t0, horizon : float
        The transient examined is ``[t0, t0 + horizon]`` (s); ``t0`` e.g. 0 (the observer's
        initial mismatch) or a disturbance switch-on time.
    conv_band : float, optional
        Convergence band on ``|e|``; default ``band_frac * |e(t0)|`` (the first sample at
        or after ``t0``).
    band_frac : float
        See ``conv_band``.
    smooth_s : float
        Width (s) of a centred moving average applied to ``e`` from ``t0`` on, before the
        convergence test only (0: none).  Peaks and noise figures use the raw error.
    late : [t0, t1], optional
        Window of the noise figures; default the scenario's metrics window.

    Returns
    -------
    dict
        ``est_conv_time_s`` (:func:`reach_time` of the smoothed error into the band,
        ``nan`` if never), ``est_peak`` (max ``|e|`` in the transient window, initial
        error and noise included), ``est_overshoot`` (largest excursion of ``e`` beyond
        zero against the sign of ``e(t0)`` in the window: the observer's own peaking),
        ``est_noise_rms`` (RMS of ``e`` over ``late``) and ``est_noise_band``
        (``[min, max]`` of ``e`` over ``late``).  All ``None`` for a controller without an
        estimate (TSMC).
    """
    hats = [n for n in result.names if n.endswith("_hat")]
    if not hats:
        return {k: None for k in ESTIMATION_KEYS}
    t, t1 = result.t, t0 + horizon
    e = result[hats[0]] - result[hats[0][:-4]]
    win = (t >= t0) & (t <= t1)
    if not win.any():
        raise ValueError(f"estimation window [{t0}, {t1}] holds no sample of the run [0, {float(t[-1])}]")
    i0 = int(np.argmax(win))
    e0 = float(e[i0])
    b = float(conv_band) if conv_band is not None else band_frac * abs(e0)
    dt = float(t[1] - t[0]) if t.size > 1 else 1.0
    # smoothed from t0 on only: samples before the transient (e.g. before a jump) do not leak in
    es = moving_average(e[i0:], (int(round(smooth_s / dt)) | 1) if smooth_s > 0 else 1)  # odd: centred
    lw = default_window(result.sections, float(t[-1])) if late is None else [float(late[0]), float(late[1])]
    lm = window_mask(t, lw)
    if not lm.any():
        raise ValueError(f"estimation late window {lw} holds no sample of the run [0, {float(t[-1])}]")
    return {
        "est_conv_time_s": reach_time(t[i0:], es, b, float(t[i0]), t1),
        "est_peak": float(np.abs(e[win]).max()),
        "est_overshoot": float(max(0.0, (-(1.0 if e0 >= 0 else -1.0) * e[win]).max())),  # against sgn e(t0)
        "est_noise_rms": float(np.sqrt(np.mean(e[lm] ** 2))),
        "est_noise_band": band(e, lm),
    }


# ----------------------------------------------------------------------------- plain explanations
def _settle_end_reason(sec, t_end):
    """Why the settle check ends where it does (the key that decided it)."""
    s = sec.metrics.settle_until
    if s is not None:
        return f"metrics.settle_until = {float(s):g}"
    ons = {f"{name}_on": float(v) for name, v in sec.disturbance.on.items() if float(v) > 0}
    if ons:
        key = min(ons, key=ons.get)
        return (
            f"metrics.settle_until = [] means the first disturbance switch-on after t = 0: "
            f"disturbance.{key} = {ons[key]:g}; switch-on times of 0 do not end it"
        )
    return "metrics.settle_until = [] and no disturbance switches on after t = 0: the end of the run"


def explain_metrics(result, metrics: dict) -> list:
    """Plain-language notes on metrics that are NaN (which window, which switch-on time).

    Parameters
    ----------
    result : SimulationResult
    metrics : dict
        What :func:`compute_metrics` returned for it.

    Returns
    -------
    list of str
        Empty when every metric is a number.
    """
    sec = result.sections
    t = result.t
    t_end = float(t[-1])
    notes = []
    # with a reference x1 follows r and need not settle: only e1's settle time is explained (a choice)
    pairs = (("e1_settle_time_s", "e1"),) if "e1_settle_time_s" in metrics else (("settle_time_s", "x1"),)
    for key, sig in pairs:
        st = metrics.get(key)
        if isinstance(st, float) and np.isnan(st):
            notes.append(_settle_note(result, sec, t_end, sig))
    notes += _response_notes(sec, t_end, metrics)
    win = metrics.get("window_s") or default_window(sec, t_end)
    for key, value in metrics.items():
        if key in ("settle_time_s", "e1_settle_time_s", "x1_rise_time_s") or not isinstance(value, (float, list)):
            continue
        vals = value if isinstance(value, list) else [value]
        if any(isinstance(v, float) and np.isnan(v) for v in vals):
            n_in = int(window_mask(t, win).sum())
            why = (
                (
                    f"the metrics window [{win[0]:g}, {win[1]:g}] s holds {n_in} recorded sample"
                    f"{'' if n_in == 1 else 's'}"
                )
                if n_in < 2
                else "a signal is NaN in the metrics window"
            )
            notes.append(f"{key} is NaN: {why}")
    return notes


def _response_notes(sec, t_end: float, metrics: dict) -> list:
    """Why a response metric is NaN: the initial response's rise time, a disturbance event's recovery."""
    notes = []
    first = response.next_event(response.event_times(sec, t_end), 0.0)
    end = f"the first event at t = {first:g} s" if first < t_end else "the end of the run"
    rise = metrics.get("x1_rise_time_s")
    if isinstance(rise, float) and np.isnan(rise):
        notes.append(f"x1_rise_time_s is NaN: x1 does not get from 90 % to 10 % of x1(0) before {end}")
    for i, ev in enumerate(metrics.get("events") or []):
        rec = ev.get("recovery_time_s")
        if isinstance(rec, float) and np.isnan(rec):
            notes.append(
                f"events[{i}].recovery_time_s is NaN: after {ev['input']} switches on at t = {ev['t']:g} s the error "
                f"is not back within metrics.settle_band = {float(sec.metrics.settle_band):g} for at least "
                f"metrics.settle_dwell = {settle_dwell(sec):g} s before t = {ev['t_end']:g} s (the next event or "
                "the end of the run)"
            )
    return notes


def _settle_note(result, sec, t_end, sig: str = "x1") -> str:
    """Why the settle time of ``sig`` (``x1``: ``settle_time_s``, ``e1``: ``e1_settle_time_s``) is NaN: still
    outside the band where the check ends, or in it too briefly."""
    until = settle_until(sec, t_end)
    band_ = float(sec.metrics.settle_band)
    key = "settle_time_s" if sig == "x1" else f"{sig}_settle_time_s"
    entry = settle_entry(result.t, result[sig], band_, until)
    if entry == entry:  # in the band at the end, but for less than the dwell
        stay = float(result.t[result.t <= until][-1]) - entry
        return (
            f"{key} is NaN: |{sig}| enters metrics.settle_band = {band_:g} for good only at t = {entry:.4g} s, "
            f"{stay:.3g} s before the settle check ends at t = {until:g} s ({_settle_end_reason(sec, t_end)}), "
            f"less than metrics.settle_dwell = {settle_dwell(sec):g} s: it has not settled (e.g. it oscillates "
            "through the band)"
        )
    if until >= t_end:
        hint = f"the run ends before |{sig}| settles: a longer sim.t_end or a wider metrics.settle_band"
    else:
        hint = "set metrics.settle_until (or the disturbance.*_on switch-on times) to check a longer span"
    return (
        f"{key} is NaN: |{sig}| is still above metrics.settle_band = {band_:g} at t = {until:g} s, "
        f"where the settle check ends ({_settle_end_reason(sec, t_end)}); {hint}"
    )
