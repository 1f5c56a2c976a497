"""Checks of a study against its base scenario: sizes, indices, values (by loading the scenario
with them), the metric probe and the plot names."""

from __future__ import annotations

import copy

from ...errors import ConfigError, SimulationDiverged
from ...scenario import load_scenario, read_sections
from ...sim.engine import simulate
from ..metrics import compute_metrics
from .keys import get_dotted, label

__all__ = [
    "check_index",
    "claim",
    "check_value",
    "check_sets",
    "plant_param_names",
    "probe_metrics",
    "check_plot_names",
]


def check_index(where: str, base_v: object, index: "int | None") -> None:
    """``index`` (if any) is an element index of the list ``base_v``."""
    if index is None:
        return
    if not isinstance(base_v, list):
        raise ConfigError(where, base_v, f"has no elements (the base value is not a list), so [{index}] does not apply")
    if not index < len(base_v):
        raise ConfigError(where, index, f"must be an element index in [0, {len(base_v) - 1}]")


def claim(used: dict, key: str, index: "int | None", where: str) -> None:
    """Record that an axis varies ``key[index]``; refuse a second axis on the same value."""
    prev = used.get(key)
    if prev is not None and (index is None or None in prev or index in prev):
        raise ConfigError(where, label(key, index), "is varied twice (by two axes)")
    used.setdefault(key, set()).add(index)


def check_value(data: dict, key: str, index: "int | None", value: object, where: str) -> None:
    """The base scenario ``data`` loads with ``key[index] = value``."""
    if index is None:
        sets = [(key, value)]
    else:
        lst = copy.deepcopy(get_dotted(data, key, where))
        lst[index] = value
        sets = [(key, lst)]
    check_sets(data, sets, where, value)


def check_sets(data: dict, sets: list, where: str, value: object = None) -> None:
    """The base scenario ``data`` loads with ``sets``; else one error on ``where``."""
    try:
        load_scenario(data, sets)
    except ConfigError as exc:
        shown = value if value is not None else dict(sets)
        raise ConfigError(where, shown, f"is not valid for the base scenario ({exc})") from None


def plant_param_names(scenario_data: dict) -> tuple:
    """The parameters the scenario's plant declares, in their order (empty if it has none)."""
    return tuple(read_sections(scenario_data).plant.nominal)


def plant_param_columns(scenario_data: dict) -> tuple:
    """The study's columns of the drawn plant, one per parameter: ``plant_dev.<name>`` (``true / nominal - 1``)
    or, for a parameter whose base nominal is 0 (no relative deviation), ``plant_abs.<name>`` (``true -
    nominal``, in the parameter's unit)."""
    nominal = read_sections(scenario_data).plant.nominal
    return tuple(f"plant_abs.{n}" if float(v) == 0.0 else f"plant_dev.{n}" for n, v in nominal.items())


def plant_deviations(columns: tuple, p, pn) -> dict:
    """``{column: value}`` of :func:`plant_param_columns` for the true ``p`` and nominal ``pn`` (in declared
    order): a relative deviation with a nominal of 0 in this run is ``None`` (never ``inf``)."""
    out = {}
    for col, true, nom in zip(columns, p, pn):
        if col.startswith("plant_abs."):
            out[col] = float(true - nom)
        else:
            out[col] = float(true / nom - 1.0) if nom != 0 else None
    return out


def _probe_variants(study) -> list:
    """The probe's extra sets: one per disturbance expression of a grid (each compiles its engine once), each
    with the first value of every ``[grid]`` axis over a ``reference.*`` key (a base without ``[reference]``
    gets the tracking metrics of its runs)."""
    variants = [[]]
    for ax in study.grid:
        if ax.key.startswith("disturbance.") and isinstance(ax.values[0], str):
            variants = [v + [(ax.key, x)] for v in variants for x in ax.values]
    ref = [(ax.key, ax.values[0]) for ax in study.grid if ax.key.startswith("reference.") and ax.index is None]
    return [v + ref for v in variants]


def probe_metrics(study) -> tuple:
    """Metric names and list widths from very short runs of the base scenario (every controller)."""
    from ...plants.registry import explain_compile_error

    names, widths = [], {}
    data = study.scenario
    sim = read_sections(data).sim
    probe_sets = [
        ("sim.t_end", min(sim.t_end, 20 * sim.dt)),
        ("sim.record_every", 1),
        ("metrics.window", []),
        ("metrics.settle_until", []),
    ]
    for extra in _probe_variants(study):
        sc = load_scenario(data, probe_sets + extra)
        for c in study.controllers:
            try:
                m = compute_metrics(simulate(sc, c))
            except SimulationDiverged:
                continue
            except Exception as exc:  # numba cannot compile a user plant: one line naming file and line
                err = explain_compile_error(exc, sc.plant)
                if err is None:
                    raise
                raise err from None
            for k, v in m.items():
                if k not in names:
                    names.append(k)
                if isinstance(v, list):
                    widths[k] = len(v)
    return names, widths


def check_plot_names(study) -> None:
    """``plots.metrics`` are metric columns, ``plots.params`` varied parameters."""
    for m in study.plots["metrics"]:
        if m not in study.metric_columns:
            raise ConfigError("plots.metrics", m, f"must be a metric column ({', '.join(study.metric_columns)})")
    labels = study.param_labels + study.plant_param_names
    for p in study.plots["params"]:
        if p not in labels:
            raise ConfigError("plots.params", p, f"must be a varied parameter ({', '.join(labels) or 'none'})")
