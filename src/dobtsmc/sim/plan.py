"""A run plan: everything one run of one controller reads, resolved from a scenario once.

:func:`dobtsmc.sim.engine.simulate` builds the plan (:func:`run_plan`) and then reads the plan alone:
the kernel's constants and the plant's arrays, the sampling and the modes, the noise, the record's
layout, the switch-on times, the reference (its texts and a steps reference's commands) and the
divergence bounds.  The plan holds the same numbers the scenario gives (no copy is changed), so a
run is the same bit for bit whether its plan is built here or by hand.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..controllers.prefilter import commands_at
from ..controllers.signals import record_signals
from ..errors import ConfigError
from .divergence import state_bounds

__all__ = ["OBSERVER_MODES", "RunPlan", "run_plan", "step_commands"]

OBSERVER_MODES = ("continuous", "discrete")


@dataclass(frozen=True)
class RunPlan:
    """What one run reads (built by :func:`run_plan`).

    ``on``: the loop's switch-on times, the disturbances' (``switch_on``) then ``-inf`` for each of
    ``r..r^(n)``; ``commands``: the steps reference's command per sample (one 0 without one; a table
    reference: ``r..r^(n)`` of every sample, ``n + 1`` per sample, :func:`reference_commands`); ``slots``,
    ``hats``: the slots of ``s`` and ``w`` the record reads, ``names`` its columns after ``t``;
    ``bounds``: the divergence bound per physical state (the compiled loop checks it: :func:`dobtsmc.sim.loop.beyond`).
    """

    controller: str
    data: dict  # the scenario's resolved data (what the result stores)
    spec: object
    plant: object
    sections: object  # the scenario's typed sections (dobtsmc.scenario.Sections)
    observer: str
    rk4_integral: bool
    dt: float
    nsteps: int
    substeps: int
    delay: int
    every: int
    x0: np.ndarray
    p: np.ndarray
    pn: np.ndarray
    pc: np.ndarray
    expressions: dict
    builtin_expressions: bool
    reference: tuple
    switch_on: np.ndarray
    on: np.ndarray
    noise_std: np.ndarray
    noise_seed: int
    quantum: np.ndarray
    commands: np.ndarray
    names: tuple
    slots: np.ndarray
    hats: np.ndarray
    bounds: np.ndarray

    @property
    def rows(self) -> int:
        """Rows of the record: ``t = 0`` and every ``every``-th sample."""
        return self.nsteps // self.every + 1

    @property
    def discrete(self) -> bool:
        return self.observer == "discrete"


def run_plan(scenario, controller: str, observer: "str | None" = None) -> RunPlan:
    """The plan of one run of ``controller`` on ``scenario`` (``observer`` overrides ``sim.observer``)."""
    spec = scenario.spec(controller)
    sec = scenario.sections
    observer_mode = observer or sec.sim.observer  # (not the controller's MODE_*, nor $DOBTSMC_EXPRESSIONS)
    if observer_mode not in OBSERVER_MODES:
        raise ConfigError("sim.observer", observer_mode, "must be 'continuous' or 'discrete'")
    columns = record_signals(scenario.plant, spec)
    slots, hats = (np.array([sig.slot for sig in columns if sig.array == a], dtype=np.int64) for a in ("s", "w"))
    names = tuple(sig.name for sig in columns[1:])
    plant = scenario.plant
    return RunPlan(
        controller=controller,
        data=scenario.data,
        spec=spec,
        plant=plant,
        sections=sec,
        observer=observer_mode,
        rk4_integral=sec.sim.integral == "rk4",
        dt=float(scenario.dt),
        nsteps=scenario.nsteps,
        substeps=sec.sim.substeps,
        delay=sec.sim.delay,
        every=sec.sim.record_every,
        x0=scenario.x0,
        p=scenario.p,
        pn=np.ascontiguousarray(scenario.pn, dtype=np.float64),
        pc=spec.params(),
        expressions=scenario.expressions,
        builtin_expressions=scenario.builtin_expressions,
        reference=scenario.reference,
        switch_on=scenario.switch_on,
        on=np.concatenate([scenario.switch_on, np.full(len(scenario.reference), -np.inf)]),
        noise_std=scenario.noise_std,
        noise_seed=sec.noise.seed,
        quantum=scenario.quantum,
        commands=reference_commands(sec.reference, spec.prefilter, scenario.nsteps, scenario.dt),
        names=names,
        slots=slots,
        hats=hats,
        bounds=state_bounds(scenario),
    )


def reference_commands(ref, prefilter: bool, nsteps: int, dt: float) -> np.ndarray:
    """The loop's per-sample reference input: a prefiltered reference's command per sample (:func:`step_commands`),
    a table reference's ``r..r^(n)`` at every sample flattened (``n + 1`` per sample, sample after sample: the
    loop's ``REF_TABLE``), else one 0."""
    if ref.kind == "table":
        return np.ascontiguousarray(ref.table_data.samples(nsteps, dt).ravel())
    return step_commands(ref if prefilter else None, nsteps, dt)


def step_commands(ref, nsteps: int, dt: float) -> np.ndarray:
    """The prefilter's command at each sample ``t_k = k Ts`` of the reference section ``ref`` (steps, a profile
    or a filtered expression: :func:`dobtsmc.controllers.prefilter.commands_at`; ``None``: one 0)."""
    if ref is None:
        return np.zeros(1)
    return commands_at(ref, np.arange(nsteps + 1) * dt)
