"""Performance metrics of one run: settle time, bands, estimation error, chattering, peaks."""
from __future__ import annotations

import numpy as np


def settle_time(t, x, band, until=None):
    """First time after which ``|x| <= band`` holds up to ``until`` (reach *and* stay).

    Returns ``nan`` if ``|x| > band`` at the last sample before ``until``.
    """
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


def window_mask(t, window):
    """Boolean mask of ``t`` in ``[t0, t1]``."""
    return (t >= window[0]) & (t <= window[1])


def band(x, mask):
    """``[min, max]`` of ``x`` over the mask."""
    v = np.asarray(x)[mask]
    return [float(v.min()), float(v.max())]


def total_variation_per_s(t, u, mask):
    """Chattering index: total variation of ``u`` per second over the mask."""
    tt = t[mask]
    uu = np.asarray(u)[mask]
    dur = float(tt[-1] - tt[0]) if tt.size > 1 else float("nan")
    return float(np.abs(np.diff(uu)).sum() / dur)


def default_window(scenario_data, t_end):
    w = scenario_data["metrics"]["window"]
    return [0.5 * t_end, t_end] if w == [] else [float(w[0]), float(w[1])]


def settle_until(scenario_data, t_end):
    """``metrics.settle_until`` or the first disturbance switch-on after 0 (else ``t_end``)."""
    s = scenario_data["metrics"]["settle_until"]
    if s != []:
        return float(s)
    ons = [float(v) for k, v in scenario_data["disturbance"].items() if k.endswith("_on") and float(v) > 0]
    return min(ons) if ons else t_end


def compute_metrics(result):
    """Metrics of a :class:`~dobtsmc.SimulationResult` as a JSON-ready dict.

    Keys: ``settle_time_s`` (``|x1|`` within ``metrics.settle_band``, reach and stay,
    checked up to :func:`settle_until`), ``x1_band``, ``x2_band``, ``d1_error_band``
    (estimate minus true value of the first observed mismatched disturbance; ``None``
    for TSMC), ``sigma_band``, ``u_band``, ``u_tv_per_s``, ``x1_peak`` (max ``|x1|`` in
    the window), ``u_peak`` (max ``|u|`` over the run), ``window_s``; for plants with
    physical states also ``<state>_range`` over the whole run.
    """
    data = result.scenario
    t = result.t
    t_end = float(t[-1])
    win = default_window(data, t_end)
    m = window_mask(t, win)
    if not m.any():
        raise ValueError(f"metrics.window = {win} holds no sample of the run [0, {t_end}]")
    x1 = result["x1"]
    out = {
        "settle_time_s": settle_time(t, x1, float(data["metrics"]["settle_band"]), settle_until(data, t_end)),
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
    hats = [n for n in result.names if n.endswith("_hat")]
    if hats:
        true = hats[0][:-4]
        out["d1_error_band"] = band(result[hats[0]] - result[true], m)
    for name in result.names:
        if name.startswith("plant_"):
            v = result[name]
            out[f"{name[6:]}_range"] = [float(v.min()), float(v.max())]
    return out
