"""The unit of a metric column, from the unit of the signal it measures (``plants.registry.signal_units``)."""

from __future__ import annotations

from ...plants.registry import signal_units

_SUFFIXES = ("_band_lo", "_band_hi", "_band_abs", "_band", "_range_lo", "_range_hi", "_range", "_peak", "_error")


def metric_unit(metric: str, scenario_data: dict) -> "str | None":
    """``"s"`` for times, ``"<unit of u>/s"`` for ``u_tv_per_s``, the unit of the measured signal for a
    band, peak, range or error (``x1_band_hi`` -> the unit of ``x1``), ``None`` when the name says nothing."""
    if metric.endswith("_per_s"):
        inner = metric_unit(metric[: -len("_per_s")], scenario_data)
        return None if inner is None else ("1/s" if inner == "1" else f"{inner}/s")
    if metric.endswith("_s"):
        return "s"
    base = metric
    for suf in _SUFFIXES:
        if base.endswith(suf):
            base = base[: -len(suf)]
    for suffix in ("_tv",):
        base = base.removesuffix(suffix)
    if base == metric and metric not in ("sign_agreement",):
        return None
    if metric == "sign_agreement":
        return "1"
    units = signal_units(scenario_data, [base, f"plant_{base}"])
    plant = units[f"plant_{base}"]
    return units[base] if units[base] != "1" or plant == "1" else plant


def with_unit(name: str, unit: "str | None") -> str:
    """``"x1_band_hi (m)"``, ``"(-)"`` for dimensionless, the bare name when the unit is unknown."""
    if unit is None:
        return name
    return f"{name} ({'-' if unit in ('1', '') else unit})"
