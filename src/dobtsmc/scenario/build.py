"""A scenario resolved and checked: :class:`Scenario` (frozen) from :func:`load_scenario`.

The data are merged (:mod:`.merge`), each section read and checked into its typed object
(:mod:`.sections`), then the work that depends on them is done once: the plant model, the
parameter arrays ``p`` and ``pn``, the controller specs (with a sensor set's estimator design),
the plant's limits on the reference, the memory check.  :meth:`Scenario.with_values` applies
dotted-key values to a resolved scenario and redoes only the work the changed keys feed (each
key's row names its stage, :data:`dobtsmc.scenario.rows.STAGES`): a study drawing noise seeds and
plant variations keeps the plant model and the specs.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Mapping

import numpy as np
import tomli_w

from ..controllers.spec import CONTROLLERS, ControllerSpec
from ..errors import ConfigError
from ..expr import expression_code
from ..plants import registry
from . import rows
from .load import builtin_data, builtin_names
from .memory import check_memory
from .merge import UNSET, context, override, resolve
from .sections import (
    Sections,
    initial_state,
    read_controller,
    read_design,
    read_disturbance,
    read_metrics,
    read_noise,
    read_plant,
    read_reference,
    read_sim,
)
from .specs import controller_specs
from .validate import check_plant, check_reference

__all__ = [
    "SPEC_STAGES",
    "LIMIT_STAGES",
    "REDO",
    "Scenario",
    "load_scenario",
    "plant_of",
    "read_sections",
    "builtin_bodies",
]

SPEC_STAGES = {"model", "initial", "nominal", "sim", "reference", "noise", "specs"}  # what the specs are built from
LIMIT_STAGES = {"model", "sim", "reference"}  # what the reference's limit check reads
# what Scenario.with_values reads and checks again for a key of each stage (the rest is the previous scenario's):
# the plant (x0, the parameter arrays, a user plant's f and g at x0, its section), each section
REDO = {
    "plant": {"initial", "nominal", "true"},
    "sim": {"sim"},
    "disturbance": {"disturbance"},
    "reference": {"reference", "sim"},
    "noise": {"noise", "seed"},
    "controller": {"run", "specs"},
    "metrics": {"metrics", "sim"},
}


@dataclass(frozen=True)
class Scenario:
    """A resolved, validated scenario.  Build with :func:`load_scenario`.

    Attributes
    ----------
    data : dict
        The full resolved scenario (what ``dobtsmc show`` prints).
    plant : PlantModel
    sections : Sections
        Every section typed (:mod:`dobtsmc.scenario.sections`): what other modules read.
    controllers : tuple of str
        The controllers to run by default.
    specs : dict
        The :class:`~dobtsmc.controllers.spec.ControllerSpec` of every controller.
    x0, p, pn : ndarray
        The initial physical state, the simulated plant's and the nominal parameters.
    expressions, switch_on :
        Each disturbance input's expression text and switch-on time.
    noise_std, quantum : ndarray
        The standard deviation and the resolution of each measured signal.
    dt, t_end, nsteps :
        The sample time, the run's length and its number of samples.
    reference : tuple of str
        The texts of ``r, r', ..., r^(n)`` of an expression reference (empty otherwise).
    """

    data: dict
    plant: object
    controllers: tuple
    specs: dict
    x0: np.ndarray
    p: np.ndarray
    pn: np.ndarray
    expressions: dict
    switch_on: np.ndarray
    noise_std: np.ndarray
    quantum: np.ndarray
    dt: float
    t_end: float
    nsteps: int
    reference: tuple = ()
    sections: "Sections | None" = None

    @property
    def name(self) -> str:
        return self.data.get("name", "scenario")

    @property
    def builtin_expressions(self) -> bool:
        """Whether the disturbance expressions have the structure of a built-in scenario's of this plant
        (numbers aside): the engine compiles those into the loop as text, any other through its small machine."""
        body = expression_code(self.plant, self.expressions)[0]
        return self.plant.file is None and body in builtin_bodies(self.plant)

    def spec(self, controller) -> ControllerSpec:
        """The :class:`ControllerSpec` of one controller."""
        if controller not in self.specs:
            raise ConfigError("--controller", controller, f"must be one of {', '.join(CONTROLLERS)}")
        return self.specs[controller]

    def to_toml(self) -> str:
        """The full resolved scenario as TOML text (round-trips through :func:`load_scenario`)."""
        return tomli_w.dumps(self.data)

    def parameter_table(self) -> str:
        """The plant's parameters as TOML comment lines: name, nominal value (the controller's model),
        the simulated plant's value and the unit (what ``dobtsmc show`` prints first)."""
        params = self.plant.params
        if not params:
            return "# the plant declares no parameters\n"
        w = max(len(q.name) for q in params)
        lines = [
            f"# plant parameters ({len(params)}, in their fixed order): nominal = plant.nominal (the controller's "
            "model), plant = the simulated plant (plant.params, plant.variation)"
        ]
        for i, q in enumerate(params):
            mark = "" if float(self.p[i]) == float(self.pn[i]) else "  (differs)"
            lines.append(
                f"#   {q.name:{w}s}  nominal {float(self.pn[i]):<12.6g} plant {float(self.p[i]):<12.6g} {q.unit}{mark}"
            )
        return "\n".join(lines) + "\n"

    def replace(self, sets) -> "Scenario":
        """A new scenario with dotted-key overrides applied (e.g. for sweeps): resolved and checked anew."""
        return load_scenario(self.data, sets)

    def with_values(self, values: Mapping) -> "Scenario":
        """This scenario with the dotted keys of ``values`` set (``{"noise.seed": 3, "plant.variation_seed": 7}``),
        checked as :meth:`replace` checks them, redoing only the work the keys feed (each key's row names its
        stage, :data:`~dobtsmc.scenario.rows.STAGES`; :data:`REDO`): the values are set on a copy of the resolved
        data (each key checked against the plant's rows, not a new resolution), and only the sections the
        stages feed are read and checked again -- the plant's (its parameter arrays and a user plant's f and g
        at x0) for a plant value, the noise for a noise seed -- the controller specs (and a Kalman design) only
        for a key they are built from (the initial state and the noise only with a sensor set's estimator), the
        reference's limit check only for the reference, the run or the plant, the memory check only for new
        specs, the run or the noise (what the record's size follows).  A ``plant.model``-stage key (or ``base``, or an unset)
        resolves anew.  The same scenario as ``replace(values.items())``, bit for bit."""
        items = list(values.items())
        stages = {_stage(key, self.plant) for key, _ in items}
        if "model" in stages or any(key == "base" or value is UNSET for key, value in items):
            data = resolve(self.data, items)
            keep = {"plant": self.plant} if "model" not in stages else {}
        else:
            data = override(self.data, items, self._context)
            keep = {"plant": self.plant, "previous": self, "stages": stages}
        if "model" not in stages and (not stages & SPEC_STAGES or self._specs_unaffected(items, stages)):
            keep["specs"] = self.specs
            if not stages & {"sim", "noise"}:  # the record's rows, columns and noise array: as they were
                keep["memory_checked"] = True
        if "model" not in stages and not stages & LIMIT_STAGES:
            keep["reference_checked"] = True
        return _scenario(data, keep)

    def _specs_unaffected(self, items, stages) -> bool:
        """Whether keys of the spec stages change no spec: the initial state (``plant.x0``) and the noise enter
        the specs only through a sensor set's estimator design (a spec that measures a subset of the states,
        or output feedback)."""
        if not stages & SPEC_STAGES <= {"initial", "noise"}:
            return False
        if any(_stage(k, self.plant) == "initial" and k.split(".")[:2] != ["plant", "x0"] for k, _ in items):
            return False  # (plant.mismatched_channels: the observers)
        return not any(s.measured or s.feedback == "output" for s in self.specs.values())

    @functools.cached_property
    def _context(self) -> object:
        """What the keys of this scenario depend on (:func:`~dobtsmc.scenario.merge.context`), computed once."""
        return context(self.data["plant"]["model"], self.data["plant"])


def _stage(key: str, plant) -> str:
    found = rows.find(key, plant)
    return found.stage if found is not None else "model"  # (resolve refuses an unknown key)


def load_scenario(source, sets=()) -> Scenario:
    """Load, resolve and validate a scenario.

    Parameters
    ----------
    source : str, path or dict
        Built-in name (``"numerical"``, ``"eha"``), a TOML file, or resolved data.
    sets : iterable
        ``"KEY=VALUE"`` strings or ``(key, value)`` pairs; ``(key, UNSET)`` removes a key.

    Returns
    -------
    Scenario

    Raises
    ------
    ConfigError
        For any value that is not allowed (the message names key, value and rule).

    Examples
    --------
    >>> sc = load_scenario("numerical", ["sim.t_end=2"])
    >>> sc.t_end, sc.controllers
    (2.0, ('tsmc', 'esosmc', 'dobtsmc'))
    """
    return _scenario(resolve(source, sets), {})


def plant_of(data: dict) -> object:
    """The :class:`~dobtsmc.plants.base.PlantModel` of resolved scenario data (named and labelled as it says)."""
    return registry.plant_model(data["plant"])


def read_sections(data: dict) -> Sections:
    """The typed sections of resolved scenario data (a result's stored scenario, ``result.scenario``; resolved
    again, so data written before a key existed read it at its default), each key checked as
    :func:`load_scenario` checks it (but no controller spec is built: fast)."""
    return _parts(resolve(data), {}, full=False)["sections"]


def _scenario(data: dict, keep: dict) -> Scenario:
    parts = _parts(data, keep, full=True)
    sec = parts["sections"]
    sc = Scenario(
        data=data,
        plant=parts["plant"],
        controllers=sec.controller.run,
        specs=parts["specs"],
        x0=parts["x0"],
        p=parts["p"],
        pn=parts["pn"],
        expressions=dict(sec.disturbance.expressions),
        switch_on=np.array(sec.disturbance.switch_on, dtype=np.float64),
        noise_std=np.array(sec.noise.std, dtype=np.float64),
        quantum=np.array(sec.noise.quantum, dtype=np.float64),
        dt=sec.sim.dt,
        t_end=sec.sim.t_end,
        nsteps=sec.sim.nsteps,
        reference=sec.reference.texts,
        sections=sec,
    )
    if not keep.get("memory_checked"):
        check_memory(sc)
    return sc


def _parts(data: dict, keep: dict, *, full: bool) -> dict:
    """Every section read and checked, in the order the messages expect, and (``full``) the work that depends on
    them; ``keep``: parts of an earlier resolution still valid (``plant``, ``specs``, ``reference_checked``; and
    ``previous``, a scenario whose parts the ``stages`` of the changed keys do not feed, :data:`REDO`)."""
    prev, stages = keep.get("previous"), keep.get("stages", set())

    def redo(part: str) -> bool:
        return prev is None or bool(stages & REDO[part])

    plant = keep.get("plant") or registry.plant_model(data["plant"])
    old = prev.sections if prev is not None else None
    sim = read_sim(data["sim"]) if redo("sim") else old.sim
    if redo("plant"):
        x0 = np.array(initial_state(plant, data["plant"]["x0"]), dtype=np.float64)
        p, pn = registry.plant_params(plant, data["plant"])
        check_plant(plant, x0, p, pn)
        plant_sec = read_plant(plant, data["plant"])
    else:
        x0, p, pn, plant_sec = prev.x0, prev.p, prev.pn, old.plant
    dist = read_disturbance(plant, data["disturbance"]) if redo("disturbance") else old.disturbance
    ref = read_reference(plant, data.get("reference", {}), sim.dt, sim.t_end) if redo("reference") else old.reference
    if full and not keep.get("reference_checked"):
        check_reference(plant, data.get("reference", {}), ref, sim.t_end)
    noise = read_noise(plant, data["noise"]) if redo("noise") else old.noise
    ctl = read_controller(data) if redo("controller") else old.controller
    specs = keep.get("specs")
    if full and specs is None:
        sensing = (plant, x0, pn, np.array(noise.std, dtype=np.float64), np.array(noise.quantum, dtype=np.float64))
        specs = controller_specs(data, plant, sim.dt, plant_sec.channels, (ref.mode, ref.bandwidth), sensing)
    metrics = read_metrics(data["metrics"], sim) if redo("metrics") else old.metrics
    sections = Sections(
        name=str(data.get("name", "scenario")),
        description=str(data.get("description", "")),
        base=str(data.get("base", "")),
        plant=plant_sec,
        disturbance=dist,
        reference=ref,
        noise=noise,
        sim=sim,
        controller=ctl,
        metrics=metrics,
        design=read_design(data["design"]),
    )
    return {"plant": plant, "x0": x0, "p": p, "pn": pn, "specs": specs, "sections": sections}


_BODIES: dict = {}


def builtin_bodies(plant) -> set:
    """The engine's ``disturbances`` bodies of the built-in scenarios of ``plant``'s model (from their files)."""
    if plant.model_id not in _BODIES:
        bodies = set()
        for name in builtin_names():
            data = builtin_data(name)
            if data.get("plant", {}).get("model") == plant.model_id:
                dist = data.get("disturbance", {})
                bodies.add(expression_code(plant, {k: str(dist.get(k, "0")) for k in plant.input_names})[0])
        _BODIES[plant.model_id] = bodies
    return _BODIES[plant.model_id]
