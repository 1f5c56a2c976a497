"""The whole check of one scenario and controller: the static conditions, then one run and the
checks on it (:func:`check_design`)."""

from __future__ import annotations

from ...controllers import registry as controllers
from ...errors import SimulationDiverged, SimulationSingular
from ...scenario import load_scenario, plant_of, resolve
from .assumptions import assumption1_item, assumption2_item, gain_item
from .bounds import measured_bounds
from .conditions import alpha_item, controller_keys, hurwitz_item, numbers
from .info import actuator_item, estimator_item, model_item, pid_item
from .internal import internal_item
from .report import FAIL, SKIP, CheckItem, CheckReport
from .sampling import sampling_item
from .settle import settle_item

__all__ = ["check_design", "run_checks"]


def check_design(source, sets=(), controller: str = "dobtsmc") -> CheckReport:
    """Check a scenario's design against the paper's conditions (see :mod:`dobtsmc.analysis.check`).

    Parameters
    ----------
    source : str, path or dict
        As for :func:`~dobtsmc.load_scenario`.
    sets : iterable
        ``"KEY=VALUE"`` overrides.
    controller : str
        A controller of :data:`dobtsmc.controllers.registry.NAMES`.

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
    items += run_checks(sc, controller, c)
    return CheckReport(name, controller, items)


def run_checks(sc, controller: str, c: list) -> list:
    """The checks that need a run: one simulation of ``controller`` on the loaded scenario ``sc``."""
    from ...sim.engine import simulate
    from ..metrics import compute_metrics

    spec = sc.spec(controller)
    internal = [item for item in (internal_item(sc),) if item is not None]  # a physical plant file's
    try:
        res = simulate(sc, controller)
    except SimulationDiverged as exc:
        run = CheckItem(
            "run", FAIL, f"the run {'stopped' if isinstance(exc, SimulationSingular) else 'diverged'}: {exc}"
        )
        return [model_item(sc), *internal, run] + ([sampling_item(sc, spec, c)] if c is not None else [])
    bounds = measured_bounds(res, sc)
    items = [model_item(sc), *internal] + ([estimator_item(sc, spec)] if spec.kalman else [])
    items.append(assumption1_item(bounds))
    if controllers.kind(controller).observer == "dob":
        items.append(assumption2_item(res, sc, spec))
    else:
        items.append(CheckItem("assumption2", SKIP, f"{controller} has no finite-time DOB (Assumption 2 is the DOB's)"))
    if "gain" in controllers.reads(controller):
        items.append(gain_item(bounds, sc, spec))
        items.append(sampling_item(sc, spec, c))
    else:
        why = f"{controller} has no switching gain or sliding surface (the paper's conditions are its SMC laws')"
        items += [CheckItem("switching_gain", SKIP, why), CheckItem("sampling", SKIP, why)]
    metrics = compute_metrics(res)
    items.append(settle_item(res, sc, metrics))
    act = actuator_item(metrics, float(res.t[-1]))
    return items + ([act] if act is not None else [])
