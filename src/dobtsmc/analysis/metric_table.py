"""Every metric: one row each (name, unit rule, meaning), the table metrics.json, the study and tune tables
and every report read their units and explanations from.

A unit rule is symbolic and resolved against the units of the run's signals
(:attr:`~dobtsmc.SimulationResult.units`, from the signal table :mod:`dobtsmc.controllers.signals`), never
guessed from a metric's spelling:

* ``("s",)`` a time, ``("1",)`` a pure number, ``("%",)`` a percentage, ``("text",)`` a name (no unit);
* ``("of", sig)`` the unit of signal ``sig``; ``("rate", sig)`` its unit per second;
* ``("abs_int", sig, k)`` of ``int |sig| t^k dt`` (IAE ``k = 0``, ITAE ``k = 1``): ``sig``'s unit times ``s^(k+1)``;
  ``("sq_int", sig)`` of ``int sig^2 dt`` (ISE, control energy): ``sig``'s unit squared times ``s``;
* ``("observed",)`` the lumped disturbance of the first observed channel (its estimate's error), ``("matched",)``
  the matched disturbance ``d_n``: their units are their channel's (``x_i' = x_(i+1) + d_i``).

``kind`` says how a value is held: ``"value"`` a number, ``"band"`` ``[lo, hi]`` (a study's ``<name>_lo`` and
``<name>_hi`` columns; a tuning's ``<name>_width`` and ``<name>_abs`` derive from them), ``"steps"`` /
``"segments"`` / ``"events"`` a list of rows of :data:`STEP_FIELDS` / :data:`SEGMENT_FIELDS` / :data:`EVENT_FIELDS`.  A new metric is a row here and a
function in :mod:`.metrics`; ``tests/test_metrics_table.py`` fails on a metric that has no row.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

__all__ = [
    "Metric",
    "METRICS",
    "STEP_FIELDS",
    "EVENT_FIELDS",
    "row",
    "times_seconds",
    "squared",
    "UnitContext",
    "context_of",
    "scenario_context",
    "metric_unit",
    "field_units",
    "json_units",
    "column_metric",
    "column_unit",
    "column_units",
    "meaning",
]


@dataclass(frozen=True)
class Metric:
    """One metric: its metrics.json ``name`` (``<state>`` stands for a physical state's name), ``unit`` rule
    (see the module), ``kind`` (``"value"``, ``"band"``, ``"steps"``, ``"events"``) and ``meaning``."""

    name: str
    unit: tuple
    kind: str
    meaning: str


_W = "over the metrics window (metrics.window)"
METRICS = (
    Metric("settle_time_s", ("s",), "value", "first time |x1| stays within metrics.settle_band (reach and stay for "
           "at least metrics.settle_dwell), checked up to metrics.settle_until"),
    Metric("x1_band", ("of", "x1"), "band", f"[min, max] of x1 {_W}"),
    Metric("x2_band", ("of", "x2"), "band", f"[min, max] of x2 {_W}"),
    Metric("d1_error_band", ("observed",), "band", "[min, max] of the estimate minus the true value of the first "
           f"observed channel's lumped disturbance {_W} (None for TSMC)"),
    Metric("sigma_band", ("of", "sigma"), "band", f"[min, max] of the sliding variable sigma {_W}"),
    Metric("u_band", ("of", "u"), "band", f"[min, max] of the control u {_W}"),
    Metric("u_tv_per_s", ("rate", "u"), "value", f"total variation of u per second {_W}: the chattering index"),
    Metric("x1_peak", ("of", "x1"), "value", f"max |x1| {_W}"),
    Metric("u_peak", ("of", "u"), "value", "max |u| over the run"),
    Metric("u_at_limit_s", ("s",), "value", "time u sits at u_min or u_max of plant.u_limit over the run (set only)"),
    Metric("u_at_rate_limit_s", ("s",), "value", "time u changes by the slew limit plant.u_rate_limit from the sample "
           "before (with record_every > 1: over the recorded spacing)"),
    Metric("window_s", ("s",), "band", "the metrics window [t0, t1]"),
    Metric("x1_iae", ("abs_int", "x1", 0), "value", "IAE: integral of |x1| dt over the run"),
    Metric("x1_ise", ("sq_int", "x1"), "value", "ISE: integral of x1^2 dt over the run"),
    Metric("x1_itae", ("abs_int", "x1", 1), "value", "ITAE: integral of t |x1| dt over the run"),
    Metric("x1_rise_time_s", ("s",), "value", "the initial response (regulation, x1(0) != 0, up to the first "
           "event): time from 90 % to 10 % of x1(0)"),
    Metric("x1_overshoot", ("of", "x1"), "value", "the initial response: the largest excursion of x1 past 0 "
           "against the sign of x1(0), up to the first event"),
    Metric("x1_overshoot_pct", ("%",), "value", "x1_overshoot in % of |x1(0)|"),
    Metric("u_energy", ("sq_int", "u"), "value", "control energy: integral of u^2 dt over the run (u held "
           "over each sample)"),
    Metric("yhat_error_band", ("of", "x1"), "band", f"output feedback: [min, max] of the output observer's y - x1 {_W}"),
    Metric("ydot_error_band", ("of", "x2"), "band", f"output feedback: [min, max] of its y' - (x2 + d1) {_W}"),
    Metric("sign_agreement", ("1",), "value", f"fraction of the samples {_W} where the sign used equals sgn(sigma)"),
    Metric("dn_error_band", ("matched",), "band", f"[min, max] of eq. (32)'s estimate of d_n minus d_n {_W}"),
    Metric("<state>_range", ("of", "plant_<state>"), "band", "[min, max] of a physical state over the run"),
    Metric("e1_band", ("of", "e1"), "band", f"[min, max] of the tracking error e1 = x1 - r {_W}"),
    Metric("e1_rms", ("of", "e1"), "value", f"root mean square of e1 {_W}"),
    Metric("e1_settle_time_s", ("s",), "value", "the rule of settle_time_s on e1"),
    Metric("e1_iae", ("abs_int", "e1", 0), "value", "IAE: integral of |e1| dt over the run"),
    Metric("e1_ise", ("sq_int", "e1"), "value", "ISE: integral of e1^2 dt over the run"),
    Metric("e1_itae", ("abs_int", "e1", 1), "value", "ITAE: integral of t |e1| dt over the run"),
    Metric("steps", ("1",), "steps", "per step of a steps reference, up to the next event (STEP_FIELDS)"),
    Metric("segments", ("1",), "segments", "per segment of a profile reference (reference.profile), up to the next "
           "event (SEGMENT_FIELDS)"),
    Metric("events", ("1",), "events", "per disturbance switch-on after t = 0, up to the next event (EVENT_FIELDS)"),
    Metric("est_conv_time_s", ("s",), "value", "time until the estimation error first enters its band"),
    Metric("est_peak", ("observed",), "value", "max |estimation error| in the transient window"),
    Metric("est_overshoot", ("observed",), "value", "largest estimation error against the sign of its start"),
    Metric("est_noise_rms", ("observed",), "value", "RMS of the estimation error in the late window"),
    Metric("est_noise_band", ("observed",), "band", "[min, max] of the estimation error in the late window"),
)  # fmt: skip

_STEP = "of the step, from its time t up to the next event (the next step or a disturbance switch-on)"
STEP_FIELDS = (
    Metric("t", ("s",), "value", "the step's time"),
    Metric("value", ("of", "x1"), "value", "the commanded value"),
    Metric("t_end", ("s",), "value", "where its metrics end: the next event, or the end of the run"),
    Metric("overshoot", ("of", "x1"), "value", f"how far x1 goes past the value in the step's direction, {_STEP}"),
    Metric("overshoot_pct", ("%",), "value", "overshoot in % of the step's size (None for a step of size 0)"),
    Metric("rise_time_s", ("s",), "value", "x1 from 10 % to 90 % of the way from where the step finds it to the "
           "value (NaN if not reached)"),
    Metric("settle_time_s", ("s",), "value", "from t, e1 = x1 - r (the prefiltered reference) into the step's "
           "band (metrics.settle_band, or metrics.step_settle_fraction of the step), reach and stay"),
    Metric("settle_command_s", ("s",), "value", "the same of x1 - value (the command itself)"),
    Metric("iae", ("abs_int", "x1", 0), "value", f"integral of |x1 - value| dt {_STEP}"),
    Metric("ise", ("sq_int", "x1"), "value", f"integral of (x1 - value)^2 dt {_STEP}"),
    Metric("itae", ("abs_int", "x1", 1), "value", f"integral of (t - t_step) |x1 - value| dt {_STEP}"),
    Metric("u_energy", ("sq_int", "u"), "value", f"integral of u^2 dt {_STEP}"),
)  # fmt: skip

_SEG = "of the segment, from its point t up to the next event (the next point or a disturbance switch-on)"
SEGMENT_FIELDS = (
    Metric("t", ("s",), "value", "the segment's first point's time"),
    Metric("start", ("of", "x1"), "value", "the profile's value at t"),
    Metric("value", ("of", "x1"), "value", "the profile's value at the segment's end (a hold: the start)"),
    Metric("kind", ("text",), "value", "'ramp' (the profile changes over the segment) or 'hold'"),
    Metric("t_end", ("s",), "value", "where its metrics end: the next event, or the end of the run"),
    Metric("overshoot", ("of", "x1"), "value", "how far x1 goes past the value in the direction of the segment's "
           f"change (a hold: of the segment before it), {_SEG}"),
    Metric("overshoot_pct", ("%",), "value", "overshoot in % of that change (None for a change of 0)"),
    Metric("rise_time_s", ("s",), "value", "x1 from 10 % to 90 % of the way from where the segment finds it to "
           "the value (NaN if not reached, or no change)"),
    Metric("settle_time_s", ("s",), "value", "from t, e1 = x1 - r (the prefiltered reference) into the band "
           "(metrics.settle_band, or metrics.step_settle_fraction of the change), reach and stay"),
    Metric("settle_command_s", ("s",), "value", "the same of x1 - c (c: the profile itself)"),
    Metric("iae", ("abs_int", "x1", 0), "value", f"integral of |x1 - c| dt {_SEG}"),
    Metric("ise", ("sq_int", "x1"), "value", f"integral of (x1 - c)^2 dt {_SEG}"),
    Metric("itae", ("abs_int", "x1", 1), "value", f"integral of (t - t_point) |x1 - c| dt {_SEG}"),
    Metric("u_energy", ("sq_int", "u"), "value", f"integral of u^2 dt {_SEG}"),
    Metric("track_max", ("of", "x1"), "value", f"max |x1 - c| {_SEG}: a ramp's tracking error over the ramp"),
    Metric("track_rms", ("of", "x1"), "value", f"root mean square of x1 - c {_SEG}"),
)  # fmt: skip

_EV = "from the switch-on up to the next event"
EVENT_FIELDS = (
    Metric("t", ("s",), "value", "the switch-on time (disturbance.<input>_on)"),
    Metric("input", ("text",), "value", "the disturbance input that switches on"),
    Metric("t_end", ("s",), "value", "where its metrics end: the next event, or the end of the run"),
    Metric("peak", ("of", "x1"), "value", f"max |error| {_EV} (error: e1 with a reference, else x1 minus the "
           "command, 0 in regulation)"),
    Metric("peak_time_s", ("s",), "value", "time from the switch-on to the peak"),
    Metric("recovery_time_s", ("s",), "value", "time from the switch-on until |error| is back within "
           "metrics.settle_band for good (reach and stay, metrics.settle_dwell); NaN if not within the span"),
    Metric("iae", ("abs_int", "x1", 0), "value", f"integral of |error| dt {_EV}"),
)  # fmt: skip

_BY_NAME = {m.name: m for m in METRICS}
_STEP_BY_NAME = {m.name: m for m in STEP_FIELDS}
_SEGMENT_BY_NAME = {m.name: m for m in SEGMENT_FIELDS}
_BLOCKS = {"steps": STEP_FIELDS, "segments": SEGMENT_FIELDS, "events": EVENT_FIELDS}  # a row per list entry
_EVENT_BY_NAME = {m.name: m for m in EVENT_FIELDS}


def row(name: str) -> Metric:
    """The row of metrics.json key ``name`` (``<state>_range`` for a physical state's range)."""
    if name in _BY_NAME:
        return _BY_NAME[name]
    if name.endswith("_range"):
        return _BY_NAME["<state>_range"]
    raise KeyError(f"{name!r} is not a metric of the metric table (dobtsmc.analysis.metric_table.METRICS)")


def _state(name: str) -> str:
    return name[: -len("_range")] if name.endswith("_range") else ""


# ----------------------------------------------------------------------------- unit text
def _split(unit: str) -> tuple:
    """``"m/s^2"`` -> ``("m", 2)``; ``"s-1"`` -> ``("1", 1)``; ``"m"`` -> ``("m", 0)``."""
    m = re.fullmatch(r"(.+)/s(?:\^(\d+))?", unit)
    if m:
        return m.group(1), int(m.group(2) or 1)
    m = re.fullmatch(r"s-(\d+)", unit)
    if m:
        return "1", int(m.group(1))
    return unit, 0


def _join(base: str, per: int) -> str:
    """``base / s^per`` in the CF text of :func:`dobtsmc.plants.base.per_second` (``per < 0``: times ``s``)."""
    if per > 0:
        return (f"s-{per}" if per > 1 else "s-1") if base == "1" else (f"{base}/s" if per == 1 else f"{base}/s^{per}")
    if per == 0:
        return base
    s = "s" if per == -1 else f"s^{-per}"
    return s if base == "1" else f"{base} {s}"


def times_seconds(unit: str, k: int) -> str:
    """``unit`` times ``s^k``: ``times_seconds("m/s^2", 1) == "m/s"``, ``times_seconds("m", 2) == "m s^2"``."""
    base, per = _split(unit)
    return _join(base, per - k)


def squared(unit: str) -> str:
    """``unit`` squared: ``"m/s" -> "m^2/s^2"``, ``"V" -> "V^2"``, ``"N m" -> "(N m)^2"``."""
    base, per = _split(unit)
    if base == "1":
        return _join("1", 2 * per)
    b = base if re.fullmatch(r"[A-Za-z]+", base) else f"({base})"
    return _join(f"{b}^2", 2 * per)


# ----------------------------------------------------------------------------- resolving
@dataclass(frozen=True)
class UnitContext:
    """What the unit rules are resolved against: the signals' units, and the labels of the first observed
    channel's disturbance and of the matched one (``None``: none recorded)."""

    signals: dict
    observed: "str | None" = None
    matched: "str | None" = None


def context_of(result) -> UnitContext:
    """The context of one :class:`~dobtsmc.SimulationResult` (its units and record)."""
    names = list(result.names)
    hats = [n for n in names if n.endswith("_hat")]
    return UnitContext(result.units, hats[0][:-4] if hats else None, _matched_label(names))


def _matched_label(names: list) -> "str | None":
    """The last lumped disturbance column: the record holds ``x1..xn``, ..., ``sigma_est``, then ``d_1..d_n``."""
    if "sigma_est" not in names:
        return None
    n = sum(1 for nm in names if nm[:1] == "x" and nm[1:].isdigit())
    i = names.index("sigma_est") + n
    return names[i] if i < len(names) else None


def scenario_context(scenario_data: dict, controller: str = "dobtsmc") -> UnitContext:
    """The context of a study's base scenario: the record of ``controller`` (DOBTSMC by default: the one with
    every estimate) on its plant; the observed channel is its first."""
    from ..controllers.signals import signal_units
    from ..scenario import load_scenario

    sc = load_scenario(scenario_data)
    spec = sc.spec(controller if controller in sc.controllers else sc.controllers[0])
    units = signal_units(sc.plant, spec)
    labels = sc.plant.disturbance_labels()
    ch = spec.channels
    return UnitContext(units, labels[ch[0]] if ch else None, labels[-1] if labels else None)


def _resolve(rule: tuple, ctx: UnitContext, state: str = "") -> str:
    u = ctx.signals
    kind = rule[0]
    if kind in ("s", "1", "%"):
        return kind
    if kind == "text":
        return ""
    if kind == "observed":
        return u.get(ctx.observed, "1") if ctx.observed else "1"
    if kind == "matched":
        return u.get(ctx.matched, "1") if ctx.matched else "1"
    sig = rule[1].replace("<state>", state)
    base = u.get(sig, "1")
    if kind == "of":
        return base
    if kind == "rate":
        return times_seconds(base, -1)
    if kind == "abs_int":
        return times_seconds(base, rule[2] + 1)
    if kind == "sq_int":
        return times_seconds(squared(base), 1)
    raise ValueError(f"unknown unit rule {rule!r}")


def metric_unit(name: str, ctx: UnitContext) -> str:
    """The unit of metrics.json key ``name`` (for ``steps`` / ``events``: ``"1"``, see :func:`field_units`)."""
    return _resolve(row(name).unit, ctx, _state(name))


def field_units(kind: str, ctx: UnitContext) -> dict:
    """``{field: unit}`` of a row of ``steps`` or ``events``."""
    fields = _BLOCKS[kind]
    return {m.name: _resolve(m.unit, ctx) for m in fields}


def json_units(metrics: dict, ctx: UnitContext) -> dict:
    """metrics.json's ``units``: one per metric of ``metrics`` (``steps`` and ``events``: per field)."""
    out = {}
    for key in metrics:
        if key in ("notes", "units", "signals"):
            continue
        r = row(key)
        out[key] = field_units(r.kind, ctx) if r.kind in _BLOCKS else metric_unit(key, ctx)
    return out


_STEP_COLUMN = re.compile(r"(steps|segments)_(\d+)_(.+)")


def column_metric(column: str) -> tuple:
    """``(row, field row or None, state)`` of a study or tune column: ``x1_band_lo`` / ``_hi`` / ``_width`` /
    ``_abs`` (a band), ``<name>_<i>`` (an element of a longer list), ``steps_<i>_<field>``, or a metric."""
    m = _STEP_COLUMN.fullmatch(column)
    by_name = _STEP_BY_NAME if m and m.group(1) == "steps" else _SEGMENT_BY_NAME
    if m and m.group(3) in by_name:
        return _BY_NAME[m.group(1)], by_name[m.group(3)], ""
    try:
        return row(column), None, _state(column)
    except KeyError:
        pass
    base = re.sub(r"_(lo|hi|width|abs|\d+)$", "", column)
    if base != column:
        r = row(base)
        if r.kind == "band":
            return r, None, _state(base)
    raise KeyError(f"{column!r} is not a metric column of the metric table (dobtsmc.analysis.metric_table)")


def column_unit(column: str, ctx: UnitContext) -> str:
    """The unit of a study or tune column (see :func:`column_metric`)."""
    r, field, state = column_metric(column)
    return _resolve((field or r).unit, ctx, state)


def column_units(columns, ctx: UnitContext) -> dict:
    """``{column: unit}`` for every column of ``columns`` that is a metric (others are left out)."""
    out = {}
    for c in columns:
        try:
            out[c] = column_unit(c, ctx)
        except KeyError:
            continue
    return out


def meaning(column: str) -> str:
    """The one-line meaning of a metrics.json key or a study column."""
    r, field, _ = column_metric(column)
    return (field or r).meaning
