"""The design defaults of a user or physical plant: every design key its scenario leaves out, from the plant.

A built-in scenario gives every controller key itself (the paper's numbers: its reproductions keep their bits).
A user's plant file (``plant.model = "user"``, or a physical one) used to inherit the numerical example's
(``c = [5, 5]``, gain 3, ``L = 3``: for time constants of seconds), which a plant sampled at 1 kHz or 50 kHz
cannot use.  When such a scenario is resolved from its file, each key of :data:`DESIGN_KEYS` that neither the
file (nor a file it builds on) nor a ``--set`` gives is set from one design bandwidth
(:func:`dobtsmc.controllers.bandwidth.design_values`): ``design.bandwidth``, else ``design.settle_time``, else
the plant's own time scale and the sampling.  The values are then part of the resolved scenario (what
``dobtsmc show`` prints and a result stores): a study that varies the plant keeps them.

What is read from the plant (:func:`design_inputs`): the nominal model's Jacobian at ``x0`` (its rates: the
default bandwidth and ``sim.substeps``), the position scale ``X`` (``|x1(0) - r(0)|``, the reference's span, or
10 x ``metrics.settle_band``), the largest relative model error declared (``plant.params`` and
``plant.variance`` against ``plant.nominal``) and, for disturbance expressions of ``t`` alone, the bounds of
the matched one and its derivatives and of each observed mismatched one (on 2000 points of the run).
"""

from __future__ import annotations

import math

import numpy as np

from ..controllers import bandwidth as bw
from ..errors import ConfigError
from ..plants import registry

__all__ = [
    "DESIGN_KEYS",
    "design_inputs",
    "design_defaults",
    "fill_design_defaults",
    "is_designed",
    "jacobian_rates",
]

DESIGN_KEYS = (
    "controller.c",
    "controller.alpha",
    "controller.T",
    "controller.gain",
    "observer.dob.L",
    "observer.dob.lambda",
    "observer.dob.mu",
    "observer.dob2.L",
    "observer.dob2.lambda",
    "observer.dob2.mu",
    "observer.eso.a1",
    "observer.eso.a2",
    "observer.eso.b",
    "observer.kalman.bandwidth",
    "sim.substeps",
)
GRID = 2000  # points of the run on which a disturbance expression's bounds are taken


def is_designed(plant_section: dict) -> bool:
    """A plant whose design keys default to :func:`design_defaults`: a user's or a physical plant file."""
    return plant_section.get("model") in (registry.USER, "physical")


def fill_design_defaults(data: dict, given: set) -> None:
    """Set each :data:`DESIGN_KEYS` key that ``given`` lacks from :func:`design_defaults`, in place (a user or
    physical plant only).  A scenario the defaults cannot be computed for is left as it is (its checks name
    the key that is wrong)."""
    if not is_designed(data.get("plant", {})):
        return
    want = [k for k in DESIGN_KEYS if k not in given]
    if not want:
        return
    try:
        _plant_evaluates(data)  # a plant its own check refuses is never compiled here (that check names it)
        values = design_defaults(data)
    except Exception:  # noqa: BLE001 (any failure: a plant that does not compile or evaluate is refused later)
        return
    for key in want:
        *head, last = key.split(".")
        node = data
        for part in head:
            node = node.setdefault(part, {})
        node[last] = values[key]


def _plant_evaluates(data: dict) -> None:
    """The plant's own load check (``f`` and ``g`` in Python at ``x0``, :func:`.validate.check_plant`): raises
    what it refuses, before the nominal model is compiled for its Jacobian."""
    from .sections import initial_state
    from .validate import check_plant

    plant = registry.plant_model(data["plant"])
    x0 = np.array(initial_state(plant, data["plant"]["x0"]), dtype=np.float64)
    p, pn = registry.plant_params(plant, data["plant"])
    check_plant(plant, x0, p, pn)


def design_defaults(data: dict, omega: "float | None" = None) -> dict:
    """Every design key's value for resolved scenario ``data`` (:func:`dobtsmc.controllers.bandwidth.design_values`;
    ``omega``: the bandwidth, default the scenario's wish or the plant's own)."""
    inp = design_inputs(data)
    w = omega or inp["omega"]
    try:
        with np.errstate(all="ignore"):
            vals = bw.design_values(
                inp["n"],
                w,
                inp["dt"],
                X=inp["X"],
                delta=inp["delta"],
                matched=inp["matched"],
                observed=inp["observed"],
                fastest=inp["fastest"],
            )
        vals = {k: _plain(v) for k, v in vals.items()}
        bad = next((k for k, v in vals.items() if not all(math.isfinite(x) and x > 0 for x in np.atleast_1d(v))), None)
    except (ZeroDivisionError, OverflowError):  # a bandwidth far from the float range: w**n under- or overflows
        bad = "observer.eso.b"
    if bad is not None:
        key = inp["omega_source"] if inp["omega_source"].startswith("design.") else "design.bandwidth"
        raise ConfigError(
            key,
            float(data["design"].get(key.split(".")[1], w) or w),
            f"gives the bandwidth w = {w:g} rad/s, whose design defaults are not finite positive numbers ({bad}): "
            f"a bandwidth near the plant's time scale and the sampling (at most 0.1 / sim.dt = {0.1 / inp['dt']:g})",
        )
    return vals


def _plain(v):
    if isinstance(v, (list, tuple)):
        return [float(x) for x in v]
    return int(v) if isinstance(v, (int, np.integer)) and not isinstance(v, bool) else float(v)


def design_inputs(data: dict) -> dict:
    """What the design defaults read from resolved data: ``n``, ``dt``, the plant's ``rates`` at ``x0`` (largest
    first) and ``fastest``, the wished or default bandwidth ``omega`` (and ``omega_source``), the position scale
    ``X``, the model error ``delta`` and the disturbance expressions' bounds ``matched``, ``observed``."""
    from .sections import initial_state, read_design, read_reference, read_sim

    plant = registry.plant_model(data["plant"])
    sim = read_sim(data["sim"])
    x0 = np.array(initial_state(plant, data["plant"]["x0"]), dtype=np.float64)
    p, pn = registry.plant_params(plant, data["plant"])
    channels = tuple(int(c) - 1 for c in data["plant"].get("mismatched_channels", []))
    a, xc0 = _jacobian(plant, x0, pn, channels)
    rates = bw.plant_rates(a)
    design = read_design(data["design"])
    if design.bandwidth > 0:
        omega, source = design.bandwidth, "design.bandwidth"
    elif design.settle_time > 0:
        omega, source = bw.settle_bandwidth(design.settle_time, plant.n), "design.settle_time"
    else:
        omega, source = bw.default_bandwidth(sim.dt, rates), "the plant's time scale and the sampling"
    ref = read_reference(plant, data.get("reference", {}), sim.dt)
    r0, span = _reference_range(ref, sim.t_end)
    X = max(abs(float(xc0[0]) - r0), span)
    if not X > 0:
        X = 10.0 * float(data["metrics"]["settle_band"])
    matched, observed = _disturbance_bounds(plant, data, sim.t_end, channels)
    return {
        "n": plant.n,
        "dt": sim.dt,
        "rates": rates,
        "fastest": float(rates.max()) if rates.size else 0.0,
        "omega": float(omega),
        "omega_source": source,
        "X": float(X),
        "delta": _model_error(plant, data["plant"], p, pn),
        "matched": matched,
        "observed": observed,
        "x0_canonical": xc0,
        "a": a,
    }


def _jacobian(plant, x0, pn, channels) -> tuple:
    """``(df/dx at the canonical x0, canonical x0)`` of the nominal model (the kernel's ``plant_f``)."""
    from ..controllers.kernel import load_kernel
    from ..controllers.layout import Layout
    from ..sensors import jacobian

    model = load_kernel(Layout(plant.n, plant.nphys, tuple(channels)), plant)
    xc0 = np.zeros(plant.n)
    model.plant_canonical(np.ascontiguousarray(x0, dtype=np.float64), pn, xc0)
    with np.errstate(all="ignore"):  # a plant non-finite at x0 is refused by the plant's own check, in one line
        a = jacobian(model.plant_f, xc0, 1, pn, t=0.0)[0]
    return np.asarray(a, dtype=np.float64), xc0


def jacobian_rates(sc, points) -> list:
    """The largest ``|eigenvalue|`` of the nominal model's Jacobian (the chain's companion matrix,
    :func:`dobtsmc.controllers.bandwidth.plant_rates`) at each canonical state of ``points`` of the loaded
    scenario ``sc`` (``None``: at ``x0``)."""
    from ..controllers.kernel import load_kernel
    from ..controllers.layout import Layout
    from ..sensors import jacobian

    plant = sc.plant
    model = load_kernel(Layout(plant.n, plant.nphys, tuple(sc.sections.plant.channels)), plant)
    pn = np.ascontiguousarray(sc.pn, dtype=np.float64)
    out = []
    for pt in points:
        if pt is None:
            xc = np.zeros(plant.n)
            model.plant_canonical(np.ascontiguousarray(sc.x0, dtype=np.float64), pn, xc)
        else:
            xc = np.asarray(pt, dtype=np.float64)
        try:
            with np.errstate(all="ignore"):
                a = jacobian(model.plant_f, xc, 1, pn, t=0.0)[0]
            r = bw.plant_rates(np.asarray(a, dtype=np.float64))
            out.append(float(r.max()) if r.size and np.all(np.isfinite(r)) else float("nan"))
        except (ArithmeticError, ValueError):
            out.append(float("nan"))
    return out


def _reference_range(ref, t_end: float) -> tuple:
    """``(r(0), max r - min r)`` over the run (0, 0 for regulation; a steps reference is 0 before its first step,
    a profile its first value before its first point; a filtered expression or a table sampled as an expression)."""
    if ref.kind == "steps":
        values = [v for _, v in ref.steps]
        start = values[0] if ref.steps[0][0] <= 0 else 0.0
        allv = values + ([] if ref.steps[0][0] <= 0 else [0.0])
        return float(start), float(max(allv) - min(allv))
    if ref.kind == "profile":
        values = [v for _, v in ref.profile]
        return float(values[0]), float(max(values) - min(values))
    if ref.kind in ("expression", "filtered", "table"):
        from ..expr import on_grid

        grid = np.linspace(0.0, t_end, GRID)
        if ref.kind == "table":
            r = np.asarray(ref.table_data.at(grid), dtype=np.float64)[:, 0]
        else:
            r = on_grid(ref.texts[0] if ref.kind == "expression" else ref.r, grid)
        r = r[np.isfinite(r)]
        return (float(r[0]), float(np.ptp(r))) if r.size else (0.0, 0.0)
    return 0.0, 0.0


def _model_error(plant, section: dict, p, pn) -> float:
    """The largest ``(|p_i - pn_i| + variance_i) / |pn_i|`` the scenario declares (0 without parameters)."""
    if not plant.params:
        return 0.0
    listed = registry.plant_params(plant, dict(section, variation="listed"))[0]
    base = registry.plant_params(plant, dict(section, variation="nominal"))[0]
    out = 0.0
    for i in range(len(plant.params)):
        if pn[i] != 0:
            out = max(out, (abs(base[i] - pn[i]) + abs(listed[i] - base[i])) / abs(pn[i]))
    return float(out)


def _disturbance_bounds(plant, data: dict, t_end: float, channels) -> tuple:
    """``((phi, rho, sup|d_n''|) of the matched input, {channel: (sup|d_i'|, sup|d_i^(n)|)})`` of the disturbance
    expressions of ``t`` alone (zeros for one that reads the state, the input or a parameter), each from its
    switch-on time on.  Only for a canonical plant, whose inputs are the chain's ``d_1..d_n``."""
    n = plant.n
    if plant.kind != "canonical":
        return (0.0, 0.0, 0.0), {i: (0.0, 0.0) for i in channels}
    dist = data.get("disturbance", {})
    t = np.linspace(0.0, t_end, GRID)

    def sups(name, orders):
        text = str(dist.get(name, "0"))
        on = float(dist.get(f"{name}_on", 0.0))
        try:
            from ..expr import derivatives, on_grid

            texts = derivatives(f"disturbance.{name}", text, max(orders))
            m = t >= on
            return [float(np.max(np.abs(on_grid(texts[k], t[m])))) if m.any() else 0.0 for k in orders]
        except (ConfigError, ValueError, TypeError, ArithmeticError):
            return [0.0] * len(orders)

    names = plant.input_names
    matched = tuple(v if math.isfinite(v) else 0.0 for v in sups(names[n - 1], (0, 1, 2)))
    observed = {}
    for i in channels:
        v = sups(names[i], (1, n))
        observed[i] = tuple(x if math.isfinite(x) else 0.0 for x in v)
    return matched, observed
