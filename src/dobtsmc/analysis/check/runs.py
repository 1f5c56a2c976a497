"""The whole check of one scenario and controller: the static conditions, then the runs (the scenario's own
and the robustness set's) and the checks on them (:func:`check_design`), and every suggestion verified by
checking again with it applied (:func:`verify_suggestions`)."""

from __future__ import annotations

import math

from ...controllers import registry as controllers
from ...errors import ConfigError, SimulationDiverged
from ...scenario import load_scenario, plant_of, resolve
from ...status import OK, of_error
from .assumptions import assumption1_item, assumption2_item, gain_item, required_gain
from .bounds import measured_bounds
from .conditions import alpha_item, controller_keys, hurwitz_item, numbers
from .info import actuator_item, estimator_item, model_item, pid_item
from .internal import internal_item
from .report import FAIL, PASS, SKIP, WARN, CheckItem, CheckReport
from .sampling import integration_item, sampling_item
from ...status import SIGN_FLOOR  # (one threshold for check and design)
from .settle import settle_item

__all__ = ["SIGN_FLOOR", "check_design", "robust_needs", "run_checks", "run_item", "verify_suggestions"]

VERIFY_ROUNDS = 3  # a suggested gain is raised to its own run's bound at most this many times


def check_design(
    source, sets=(), controller: str = "dobtsmc", *, verify: bool = True, robust: bool = True
) -> CheckReport:
    """Check a scenario's design against the paper's conditions (see :mod:`dobtsmc.analysis.check`).

    Parameters
    ----------
    source : str, path or dict
        As for :func:`~dobtsmc.load_scenario`.
    sets : iterable
        ``"KEY=VALUE"`` overrides.
    controller : str
        A controller of :data:`dobtsmc.controllers.registry.NAMES`.
    verify : bool
        Check again with each suggestion applied and print only those that make their check pass.
    robust : bool
        Judge the switching gain over the robustness set (``design.robust_samples``), not this run alone.

    Returns
    -------
    CheckReport
        ``ok`` is False if any check failed.  A non-Hurwitz ``c`` or alpha out of (0, 1)
        is reported (the simulator refuses it), and the checks that need a run are skipped.

    Raises
    ------
    ConfigError
        For input that is not a design question (unknown keys, wrong lengths, ...).
    """
    data = resolve(source, sets)
    n = plant_of(data).n
    if "c" not in controllers.reads(controller):  # no sliding surface (the PID): its design, then the run
        sc = load_scenario(data)
        return CheckReport(data.get("name", "scenario"), controller, [pid_item(sc, controller)] + run_checks(
            sc, controller, None))  # fmt: skip
    keys = controller_keys(data, controller)
    c = numbers(keys["c"][0], keys["c"][1], n)
    alpha = numbers(keys["alpha"][0], keys["alpha"][1], n)
    items = [hurwitz_item(keys["c"][0], c)]
    kind = controllers.kind(controller)
    items.append(
        alpha_item(keys["alpha"][0], alpha)
        if "alpha" in controllers.reads(controller)
        else CheckItem("alpha", SKIP, f"{kind.label} uses a {kind.surface}")
    )
    name = data.get("name", "scenario")
    if items[0].status == FAIL or any(not 0 < a < 1 for a in alpha):  # what ControllerSpec refuses
        why = "the simulator refuses this c / alpha, so the run-based checks are skipped"
        items += [
            CheckItem(k, SKIP, why) for k in ("assumption1", "assumption2", "switching_gain", "sampling", "settle")
        ]
        return CheckReport(name, controller, items)
    sc = load_scenario(data)
    items += run_checks(sc, controller, c, robust=robust)
    if verify:
        verify_suggestions(source, sets, controller, items, keys)
    return CheckReport(name, controller, items)


def run_item(res, sc, metrics: dict, slides: bool = True) -> CheckItem:
    """The run itself: FAIL when it lost tracking (``|e1|`` beyond the tracking bound, :mod:`dobtsmc.status`) or,
    for a sliding-mode law (``slides``; a PID has no surface), never slides (``sign_agreement`` below
    :data:`SIGN_FLOOR`), else PASS."""
    if res.status != OK:
        return CheckItem("run", FAIL, f"the run {res.status}: {res.status_reason}", {"status": res.status})
    sign = metrics.get("sign_agreement") if slides else None
    if sign is not None and sign < SIGN_FLOOR:
        return CheckItem(
            "run",
            FAIL,
            f"the run never slides: sign_agreement = {sign:.4g} < {SIGN_FLOOR} (the sign the law uses is wrong "
            f"{100 * (1 - SIGN_FLOOR):.0f} % of the window or more)",
            {"status": res.status, "sign_agreement": sign},
        )
    txt = "the run is ok (every state inside its divergence bound, |e1| inside the tracking bound)"
    if sign is not None:
        txt += f"; sign_agreement = {sign:.3g} (>= {SIGN_FLOOR})"
    return CheckItem("run", PASS, txt, {"status": res.status, "sign_agreement": sign})


def robust_needs(sc, controller: str) -> list:
    """``[(label, rho + T phi)]`` of the true-state matched bound (eq. 7 / 23) on the robustness set's random
    plants (:func:`dobtsmc.analysis.design.robust_plants`, beside the scenario's own); NaN for a run that fails."""
    from ...sim.engine import simulate
    from ..design.runs import robust_plants

    out = []
    for label, plant_sets in robust_plants(sc.sections)[1:]:
        try:
            sck = load_scenario(sc.data, plant_sets)
            res = simulate(sck, controller)
            out.append((label, float(required_gain(measured_bounds(res, sck), sck, sck.spec(controller).T)[0])))
        except (SimulationDiverged, ConfigError) as exc:
            out.append((label, math.nan, of_error(exc)))
    return out


def run_checks(sc, controller: str, c: list, *, robust: bool = True) -> list:
    """The checks that need runs: one simulation of ``controller`` on the loaded scenario ``sc`` (and, for the
    switching gain, one per random plant of the robustness set)."""
    from ...sim.engine import simulate
    from ..metrics import compute_metrics

    spec = sc.spec(controller)
    internal = [item for item in (internal_item(sc),) if item is not None]  # a physical plant file's
    try:
        res = simulate(sc, controller)
    except SimulationDiverged as exc:
        part = getattr(exc, "result", None)
        states = _states(part, sc.plant.n) if part is not None else None
        run = CheckItem("run", FAIL, f"the run {of_error(exc)}: {exc}", {"status": of_error(exc)})
        sampling = [sampling_item(sc, spec, c)] if c is not None else []  # (a PID has no surface c)
        return [model_item(sc), *internal, run, *sampling, integration_item(sc, states)]
    metrics = compute_metrics(res)
    bounds = measured_bounds(res, sc)
    items = [model_item(sc), *internal, run_item(res, sc, metrics, "gain" in controllers.reads(controller))]
    items += ([estimator_item(sc, spec)] if spec.kalman else []) + [assumption1_item(bounds)]
    if controllers.kind(controller).observer == "dob":
        items.append(assumption2_item(res, sc, spec))
    else:
        items.append(CheckItem("assumption2", SKIP, f"{controller} has no finite-time DOB (Assumption 2 is the DOB's)"))
    if "gain" in controllers.reads(controller):
        items.append(gain_item(bounds, sc, spec, robust_needs(sc, controller) if robust else ()))
        items.append(sampling_item(sc, spec, c))
    else:
        why = f"{controller} has no switching gain or sliding surface (the paper's conditions are its SMC laws')"
        items += [CheckItem("switching_gain", SKIP, why), CheckItem("sampling", SKIP, why)]
    items.append(integration_item(sc, _states(res, sc.plant.n)))
    items.append(settle_item(res, sc, metrics))
    act = actuator_item(metrics, float(res.t[-1]))
    return items + ([act] if act is not None else [])


def _shown(v) -> str:
    from .text import fmt_list

    return fmt_list(v) if isinstance(v, (list, tuple)) else f"{v:.6g}" if isinstance(v, float) else str(v)


def _states(res, n: int):
    import numpy as np

    if res is None or not len(res.t):
        return None
    return np.column_stack([res[f"x{i + 1}"] for i in range(n)])


def verify_suggestions(source, sets, controller: str, items: list, keys: dict) -> None:
    """Check again with each suggestion's ``(key, value)`` applied, one suggestion at a time (a suggested gain,
    and the gain with a failed run's fix, raised to its own runs' bound up to :data:`VERIFY_ROUNDS` times); a
    suggestion is kept (marked verified) when its own check then passes, else replaced by what was tried.
    Applied as the user would: ``source`` with ``sets`` and the suggestion (a user plant's design defaults follow
    a suggested ``sim.dt``).  ``items`` are changed in place."""
    from ...scenario import parse_set

    sets = [parse_set(s) if isinstance(s, str) else tuple(s) for s in sets]
    data = resolve(source, sets)
    from .suggestions import failing_run

    run = next((i for i in items if i.name == "run" and i.status == FAIL), None)
    if run is not None and not run.sets:
        failing_run(run, data, controller, keys)
    for item in [i for i in items if i.status in (FAIL, WARN) and i.sets]:
        _verify_one(source, sets, controller, item, run)


def _verify_one(source, sets: list, controller: str, item: CheckItem, run) -> None:
    gainlike = item.name in ("run", "switching_gain")
    applied = dict(run.sets) if gainlike and run is not None and run.sets else {}
    applied.update(item.sets if item.name != "switching_gain" or not applied else [])
    again = {}
    for _ in range(VERIFY_ROUNDS + 1):
        try:
            rep = check_design(source, sets + list(applied.items()), controller, verify=False, robust=gainlike)
        except (ConfigError, SimulationDiverged) as exc:
            again = {"error": CheckItem("error", FAIL, str(exc))}
            break
        again = {i.name: i for i in rep.items}
        gain = again.get("switching_gain")
        own = again.get(item.name)
        if own is not None and own.status == PASS and (not gainlike or gain is None or gain.status != FAIL):
            break
        if not gainlike or gain is None or gain.status != FAIL or not gain.sets:
            break
        applied.update(gain.sets)
    chk = again.get(item.name)
    shown = ", ".join(f"{k} = {_shown(v)}" for k, v in applied.items())
    gain = again.get("switching_gain")
    if chk is not None and chk.status == PASS and (not gainlike or gain is None or gain.status != FAIL):
        others = [i.name for i in again.values() if i.status == FAIL]
        tail = f"; {', '.join(others)} still fail(s) with it" if others else ", every check passes"
        item.suggestion = f"{shown}  (verified: checked again with it applied, this check passes{tail})"
        item.sets = list(applied.items())
    else:
        why = chk.summary if chk is not None else next(iter(again.values())).summary if again else "?"
        item.suggestion = (
            f"no verified suggestion: with {shown} applied this check still fails ({why}); try dobtsmc design"
        )
        item.sets = []
