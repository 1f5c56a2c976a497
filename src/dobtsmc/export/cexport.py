"""``dobtsmc export``: the controller as C99 (and an FMU), with golden vectors that prove it.

Writes into ``out``:

* ``P.h``, ``P.c``: the controller kernel translated from its Python source
  (:mod:`dobtsmc.export.program`, :mod:`dobtsmc.export.cgen`) with the gains of the
  resolved scenario baked in as constants; C99 using only ``<math.h>``, ``<stdint.h>``,
  ``<stddef.h>``; no ``malloc``, no recursion, no state outside the caller's struct.
* ``P_vectors.csv``: ``t, y..., u`` of a closed-loop run, ``u`` from the Python kernel
  (the step API, which equals the simulator's discrete-observer mode); with a steps
  reference ``t, y..., r_cmd, u`` (the command of each sample);
* ``P_test.c`` replaying them, and a ``Makefile``;
* ``P.fmu`` with ``fmu=True`` (:mod:`dobtsmc.export.fmu`).

Rules of the exported step (stated in ``P.h``): ``y`` is what the sensors measure at ``t_k``:
the physical state, or with a sensor set (``sensors.measured``) or output feedback the measured
signals alone, in the plant's order (:func:`measured_names`); ``u_k`` is returned and should be
held over ``[t_k, t_k+1)``.  A NaN in ``y`` propagates into ``u`` (and the state): the caller
checks ``isfinite(u)``.

A reference (``[reference]``, tracking in error coordinates; not in the paper): an
expression ``reference.r`` and its derivatives are translated to C (:mod:`dobtsmc.expr.c`)
and computed inside at ``t_k = k Ts``; a steps reference's command enters through
``P_set_command(s, c)`` (held, 0 after ``P_init``) into the kernel's prefilter, translated with
the rest of the kernel.  ``P_init`` and ``P_step`` keep their signatures.  Without a reference the
kernel's reads of ``w[W_REF:]`` are folded away (:func:`dobtsmc.export.cgen.fold_reference`).
"""

from __future__ import annotations

import os

import numpy as np

from .._version import __version__
from ..controllers.discrete import DiscreteController, check_deployable
from ..errors import ConfigError
from ..expr.c import reference_function
from ..outdir import OutputFolder
from ..sim.codegen import load_engine
from ..sim.engine import commands, measurements, reference_at, sensor_arrays, simulate
from .cgen import TranslationError, Translator
from .names import COMMAND, signals  # noqa: F401 (COMMAND: importable from here too)
from .prefix import check_prefix
from .program import Program
from .templates import c_source, header, makefile, test_source
from .tunables import TUNING, constants, helpers

__all__ = [
    "PRECISIONS",
    "COMMAND",
    "translate",
    "DEFAULT_SAMPLES",
    "golden_samples",
    "measured_names",
    "golden_vectors",
    "export_controller",
]

PRECISIONS = {"double": "double", "single": "float"}


def _check(scenario, controller: str, prefix: str, precision: str) -> None:
    spec = scenario.spec(controller)
    check_deployable(spec)
    check_prefix(prefix)
    if precision not in PRECISIONS:
        raise ConfigError("--precision", precision, f"must be one of {', '.join(PRECISIONS)}")


def _check_reference(scenario, controller: str) -> None:
    """A table reference exports only as an input: the C cannot compute it (``reference.source = "input"``)."""
    ref = scenario.sections.reference
    if ref.kind == "table" and not ref.external:
        raise ConfigError(
            "reference.source",
            ref.source,
            "must be 'input' to export a table reference (reference.table): the exported controller takes r..r^(n) "
            "from its caller (--set reference.source=input)",
        )


def translate(scenario, controller: str, prefix: str = "dobtsmc", precision: str = "double") -> tuple:
    """``(P.h text, P.c text)`` for one controller of a scenario."""
    _check(scenario, controller, prefix, precision)
    _check_reference(scenario, controller)
    spec = scenario.spec(controller)
    layout = spec.layout
    tunable, fixed = constants(scenario, controller)
    try:
        prog = Program(layout, scenario.plant, prefix, scenario.pn, reference=spec.tracking)
        extra = {name: prog.function(TUNING, name) for name in helpers(tunable)}  # the closed forms of p's slots
        tr = Translator(prefix, PRECISIONS[precision])
        functions = [tr.function(fn) for fn in prog.order]
        functions = tr.helper_functions() + functions  # integer powers as numba's products (expr/power.py)
    except TranslationError as exc:
        raise ConfigError(
            "plant.file" if scenario.plant.file else "controller",
            f"{exc.file}:{exc.line}",
            f"{exc.what} cannot be exported to C (outside the supported subset)",
        ) from None
    names = {fn.node.name: fn.cname for fn in prog.order if fn.file == "dobtsmc/controllers/core.py"}
    sig = signals(scenario, controller)
    ctx = dict(
        prefix=prefix,
        real=PRECISIONS[precision],
        layout=layout,
        spec=spec,
        scenario=scenario,
        version=__version__,
        controller=controller,
        tr=tr,
        sig=sig,
        tunable=tunable,
    )
    reference = None
    if spec.reference == "expression" and not sig.ref:  # r..r^(n) as C (expr/c.py); refused in one line if not
        reference = reference_function(scenario.reference, f"{prefix}_k_reference", prefix, real=PRECISIONS[precision])
    h = header(**ctx)
    c = c_source(
        **ctx,
        defines=prog.defines,
        functions=functions,
        init=names["init"],
        step=names["step"],
        reference=reference,
        fixed=fixed,
        helpers={name: fn.cname for name, fn in extra.items()},
    )
    return h, c


DEFAULT_SAMPLES = 20_000


def golden_samples(scenario, samples) -> int:
    """The golden vectors' length: ``samples`` checked against the run (``None``: the default)."""
    most = scenario.nsteps + 1
    if samples is None:
        return min(DEFAULT_SAMPLES, most)
    if isinstance(samples, bool) or not isinstance(samples, int) or not 2 <= samples <= most:
        raise ConfigError(
            "--samples",
            samples,
            f"must be an integer from 2 to the run's {most} samples (sim.t_end / sim.dt + 1); "
            "a longer sim.t_end gives more",
        )
    return samples


def measured_names(scenario, controller: str) -> tuple:
    """The names of the signals the exported controller takes as ``y`` (``P_NY`` of them, in order): the
    measured ones (:meth:`~dobtsmc.controllers.spec.ControllerSpec.read_signals`) by the plant's names, made
    identifiers (:mod:`dobtsmc.export.names`)."""
    return tuple(x.name for x in signals(scenario, controller).y)


def golden_vectors(
    scenario, controller: str, samples: int, with_command: bool = False, with_reference: bool = False
) -> tuple:
    """``(t, y, u)`` of a closed loop: the simulator (discrete observer) with the step API's ``u``
    (``with_command``: ``(t, y, u, c)``, ``c`` the step command of each sample, ``None`` without a steps reference;
    ``with_reference``: then ``ref``, ``r..r^(n)`` of each sample (``None`` unless ``reference.source = "input"``)).

    ``y`` is what the controller measured: the loop's own measurement
    (:func:`dobtsmc.sim.engine.measurements`: the true physical state plus the scenario's noise,
    at the sensors' resolution ``noise.quantum``); with ``sim.delay`` the plant gets ``u`` later,
    the controller's ``u`` is the same function of ``y``.  With a steps reference the step API is
    given the command ``c_k`` of the simulator's run (:func:`dobtsmc.sim.engine.commands`); with the
    reference as an input, the reference the simulator used at each sample (:func:`dobtsmc.sim.engine.reference_at`:
    an expression's values, a table's by its rule); an expression reference it otherwise computes itself.
    Raises ``RuntimeError`` if the step API and the simulator disagree (they must be equal).
    """
    nsteps = min(scenario.nsteps, samples - 1)
    sc = scenario.replace([("sim.t_end", nsteps * scenario.dt), ("sim.record_every", 1)])
    sensor = sensor_arrays(sc)
    res = simulate(sc, controller, observer="discrete", noise=sensor[0])
    cols = [f"plant_{n}" for n in sc.plant.state_names] if sc.plant.kind == "physical" else sc.plant.state_names
    eng, _ = load_engine(sc, sc.spec(controller).layout)
    y = measurements(eng, sensor, np.column_stack([res[c] for c in cols]))
    t = res.t
    ctl = DiscreteController(sc, controller)
    spec = sc.spec(controller)
    cmd = commands(sc, spec)[: t.size] if spec.prefilter else None
    ref = None
    if sc.sections.reference.external:
        ref = np.array([reference_at(sc, float(tk)) for tk in t])
        ctl.reset(y[0], ref=ref[0])
        u = np.array([ctl.step(t[k], y[k], ref=ref[k]) for k in range(t.size)])
    else:
        ctl.reset(y[0])
        u = np.array([ctl.step(t[k], y[k], None if cmd is None else float(cmd[k])) for k in range(t.size)])
    if not np.array_equal(u, res["u"]):
        raise RuntimeError("the step API and the simulator disagree: report this as a bug")
    out = (t, y, u) + ((cmd,) if with_command else ()) + ((ref,) if with_reference else ())
    return out


def export_controller(
    scenario,
    controller: str,
    out: str,
    *,
    prefix: str = "dobtsmc",
    precision: str = "double",
    fmu: bool = False,
    samples: int | None = None,
    overwrite: bool = False,
    feedthrough: bool = False,
) -> list:
    """Write the C export of one controller into ``out``; returns the file names written.

    ``samples``: golden-vector samples, 2 to the run's ``nsteps + 1`` (default
    :data:`DEFAULT_SAMPLES`, or the whole run if it is shorter).  ``out`` follows
    :mod:`dobtsmc.outdir`: new or empty, or (with ``overwrite``) an unchanged earlier
    export, replaced whole; nothing is written unless everything succeeds.  ``feedthrough``: the FMU's ``u`` at
    a communication point is computed from the inputs at that point (:mod:`dobtsmc.export.fmu`; with ``fmu``).
    """
    samples = golden_samples(scenario, samples)
    if feedthrough and not fmu:
        raise ConfigError("--fmu-feedthrough", True, "is an option of the FMU: give --fmu too")
    h, c = translate(scenario, controller, prefix, precision)
    with OutputFolder(out, "export", overwrite=overwrite) as folder:  # the rule of dobtsmc.outdir
        written = _write_sources(folder.tmp, scenario, controller, prefix, h, c, samples)
        if fmu:
            from .fmu import build_fmu
            from .fmu_xml import interface

            desc = f"{scenario.name}: {controller} ({precision}), dobtsmc {__version__}"
            face = interface(scenario, controller)
            path = build_fmu(
                folder.tmp,
                prefix,
                [x.name for x in face.signals.y],
                scenario.dt,
                desc,
                interface=face,
                feedthrough=feedthrough,
            )
            written.append(os.path.basename(path))
    return written


def _write_sources(tmp: str, scenario, controller: str, prefix: str, h: str, c: str, samples: int) -> list:
    """The header, the source, the test program, the Makefile and the golden vectors, into ``tmp``."""
    t, y, u, cmd, ref = golden_vectors(scenario, controller, samples, with_command=True, with_reference=True)
    sig = signals(scenario, controller)
    y = y[:, list(scenario.spec(controller).read_signals(scenario.plant.state_names))]  # what P_step takes
    files = {
        f"{prefix}.h": h,
        f"{prefix}.c": c,
        f"{prefix}_test.c": test_source(prefix, len(sig.y), command=cmd is not None, nref=len(sig.ref)),
        "Makefile": makefile(prefix),
    }
    for name, text in files.items():
        with open(os.path.join(tmp, name), "w") as fh:
            fh.write(text)
    columns = np.column_stack([t, y] + ([cmd] if cmd is not None else []) + ([ref] if ref is not None else []) + [u])
    with open(os.path.join(tmp, f"{prefix}_vectors.csv"), "w") as fh:
        fh.write(",".join(["t", *(x.name for x in sig.inputs), sig.u.name]) + "\n")
        for row in columns:
            fh.write(",".join(repr(float(v)) for v in row) + "\n")
    return sorted(files) + [f"{prefix}_vectors.csv"]
