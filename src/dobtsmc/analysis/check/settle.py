"""The settle time of the run, and why it is NaN when it is (the band, the window, too short a stay)."""

from __future__ import annotations

import math

import numpy as np

from . import suggestions as suggest
from .report import PASS, WARN, CheckItem

__all__ = ["settle_item"]


def _settle_too_short(entry, until, band, dwell, src, meas, sig="x1") -> CheckItem:
    meas.update(entry=entry, dwell=dwell)
    why = (
        f"NaN: |{sig}| <= {band:g} (metrics.settle_band) for good only from t = {entry:.4g} s, "
        f"{until - entry:.3g} s before the check ends at t = {until:.4g} s ({src}): less than "
        f"metrics.settle_dwell = {dwell:g} s, so it has not settled"
    )
    return CheckItem("settle", WARN, why, meas, None, suggest.settle_short())


def settle_item(result, scenario, metrics: dict) -> CheckItem:
    """The settle time, and why it is NaN when it is (which band, which window, which switch-on, too
    short a time in the band).  Regulation judges ``x1`` (``metrics["settle_time_s"]``); with a reference
    (not in the paper) the tracking error ``e1 = x1 - r`` (``metrics["e1_settle_time_s"]``, the same rule
    :func:`~.metrics.settle_time`: reach, stay, at least ``metrics.settle_dwell``): ``x1`` follows ``r``."""
    from ..metrics import settle_dwell, settle_entry, settle_until

    sec = scenario.sections
    band = float(sec.metrics.settle_band)
    until = settle_until(sec, float(result.t[-1]))
    sig = "e1" if "e1" in result.names else "x1"  # tracking: the error, not x1
    x = result[sig]
    ts = metrics["settle_time_s" if sig == "x1" else "e1_settle_time_s"]
    meas = {"signal": sig, "settle_time_s": ts, "band": band, "until": until}
    if metrics.get("steps"):  # a steps reference: each step's e1 settle time (metrics.step_metrics)
        meas["steps_settle_time_s"] = [st["settle_time_s"] for st in metrics["steps"]]
    src = (
        "metrics.settle_until"
        if sec.metrics.settle_until is not None
        else "the first disturbance switch-on after t = 0"
        if until < float(result.t[-1])
        else "t_end"
    )
    if not math.isnan(ts):
        return CheckItem(
            "settle",
            PASS,
            f"|{sig}| <= {band:g} (metrics.settle_band) from t = {ts:.4g} s on, checked up to t = {until:.4g} s "
            f"({src})" + (" (e1 = x1 - r: the reference's tracking error)" if sig == "e1" else ""),
            meas,
        )
    entry = settle_entry(result.t, x, band, until)
    if entry == entry:  # in the band at the end of the check, but for less than metrics.settle_dwell
        return _settle_too_short(entry, until, band, settle_dwell(sec), src, meas, sig)
    m = result.t <= until
    ax = np.abs(x[m])
    inside = ax <= band
    last_in = float(result.t[m][inside][-1]) if inside.any() else None
    meas.update({f"{sig}_at_until": float(ax[-1]), f"min_abs_{sig}": float(ax.min()), "last_inside": last_in})
    why = (
        f"NaN: |{sig}| = {ax[-1]:.3g} > band {band:g} (metrics.settle_band) at t = {until:.4g} s, the end of "
        f"the settle window [0, {until:.4g}] s ({src}); min |{sig}| there {ax.min():.3g}"
        + (f", last inside the band at t = {last_in:.4g} s" if last_in is not None else ", never inside")
    )
    return CheckItem("settle", WARN, why, meas, None, suggest.settle_outside())
