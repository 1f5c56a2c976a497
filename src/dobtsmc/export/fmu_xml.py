"""The FMU's interface and its ``modelDescription.xml`` (FMI 2.0 co-simulation).

:class:`Interface` is what the FMU exposes: the measured inputs ``y``, the control (the plant's
``input_name``), a steps reference's command ``r_cmd`` or the reference ``r, r_d1, ..., r_d<n>`` as inputs,
the design constants as parameters (:mod:`dobtsmc.export.tunables`: tunable ones ``causality="parameter"``,
``variability="tunable"``; fixed ones ``causality="calculatedParameter"``, ``variability="fixed"``, read-only,
the reason in their description), each with its unit (``UnitDefinitions``, ``unit=``).

Value references: the inputs ``y`` 0..NY-1, the output NY, ``Ts`` NY+1, then the command (NY+2) or the
reference (NY+2 .. NY+2+n), then the tunable parameters' scalars in order, then the fixed ones.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

from .names import Signal, Signals, signals
from .tunables import constants

__all__ = ["Interface", "base_unit", "description_xml", "interface", "plain_interface", "timing_line"]

# SI base-unit exponents (m, kg, s, A, K, mol, cd, rad) of the unit names the plants use; anything else: no BaseUnit
_SI = {
    "m": (1, 0, 0, 0, 0, 0, 0, 0),
    "kg": (0, 1, 0, 0, 0, 0, 0, 0),
    "g": (0, 1, 0, 0, 0, 0, 0, 0),  # factor 1e-3 (below)
    "s": (0, 0, 1, 0, 0, 0, 0, 0),
    "A": (0, 0, 0, 1, 0, 0, 0, 0),
    "K": (0, 0, 0, 0, 1, 0, 0, 0),
    "mol": (0, 0, 0, 0, 0, 1, 0, 0),
    "cd": (0, 0, 0, 0, 0, 0, 1, 0),
    "rad": (0, 0, 0, 0, 0, 0, 0, 1),
    "N": (1, 1, -2, 0, 0, 0, 0, 0),
    "Pa": (-1, 1, -2, 0, 0, 0, 0, 0),
    "J": (2, 1, -2, 0, 0, 0, 0, 0),
    "W": (2, 1, -3, 0, 0, 0, 0, 0),
    "V": (2, 1, -3, -1, 0, 0, 0, 0),
    "Hz": (0, 0, -1, 0, 0, 0, 0, 0),
    "1": (0, 0, 0, 0, 0, 0, 0, 0),
}
_BASE = ("m", "kg", "s", "A", "K", "mol", "cd", "rad")


def base_unit(unit: str) -> "dict | None":
    """The SI exponents of a CF unit text (``"m/s^2"``, ``"N m"``, ``"s-1"``, ``"rad/s"``) as ``BaseUnit``
    attributes (``{"m": 1, "s": -2}``), or ``None`` when a factor is not one of :data:`_SI`."""
    text = unit.strip()
    if not text:
        return None
    num, _, den = text.partition("/")
    total = [0] * len(_BASE)
    factor = 1.0
    for part, sign in ((num, 1), (den, -1)):
        for token in re.split(r"[ *.]+", part.strip()) if part.strip() else []:
            m = re.fullmatch(r"([A-Za-z]+|1)(?:\^?(-?\d+))?", token)
            if m is None or m.group(1) not in _SI:
                return None
            power = sign * int(m.group(2) or 1)
            factor *= 1e-3**power if m.group(1) == "g" else 1.0
            for i, e in enumerate(_SI[m.group(1)]):
                total[i] += e * power
    out = {b: e for b, e in zip(_BASE, total) if e}
    if factor != 1.0:
        out["factor"] = factor
    return out


@dataclass(frozen=True)
class Interface:
    """What the FMU exposes (:func:`interface`): its :class:`~dobtsmc.export.names.Signals` and the design
    constants (``tunable``, ``fixed``: :class:`~dobtsmc.export.tunables.Constant` s)."""

    signals: Signals
    tunable: tuple = ()
    fixed: tuple = ()
    units: bool = True  # declare the units (an interface from names alone declares none)

    @property
    def ny(self) -> int:
        return len(self.signals.y)

    @property
    def first_extra(self) -> int:
        """The value reference of the command or of ``r`` (after ``y``, the output and ``Ts``)."""
        return self.ny + 2

    @property
    def first_param(self) -> int:
        return self.first_extra + (1 if self.signals.command else 0) + len(self.signals.ref)

    def params(self) -> list:
        """``[(value reference, name, C field or None, value, constant)]``: every parameter's scalar, tunable first."""
        out, vr = [], self.first_param
        for c in (*self.tunable, *self.fixed):
            for name, field, value in zip(c.names(), c.fields(), c.values):
                out.append((vr, name, field if c.tunable else None, value, c))
                vr += 1
        return out


def plain_interface(input_names: list, command: "str | None" = None) -> Interface:
    """An interface from the measured signals' names alone (no units, no parameters; output ``u``): what
    :func:`dobtsmc.export.fmu.build_fmu` builds for a header without dobtsmc's names (a stand-in)."""
    y = tuple(Signal(n, n, "", f"measured signal y[{j}]") for j, n in enumerate(input_names))
    cmd = None if command is None else Signal(command, command, "", "the step command c of the reference")
    return Interface(Signals(y, Signal("u", "u", "", "the control"), (), cmd), units=False)


def interface(scenario, controller: str) -> Interface:
    """The :class:`Interface` of ``controller``'s export of ``scenario``."""
    tunable, fixed = constants(scenario, controller)
    return Interface(signals(scenario, controller), tunable, fixed)


def timing_line(prefix: str, feedthrough: bool) -> str:
    """The exact relation of ``u`` to ``y``: the first line of the FMU's description (and of docs/deploy.md's section)."""
    if feedthrough:
        return (
            f"u at a communication point t_k is {prefix}_step(y_k): computed from the inputs as set at t_k "
            "(direct feedthrough); fmi2DoStep(t_k, Ts) then advances the state to t_k+1"
        )
    return (
        f"u read after fmi2DoStep(t_k, Ts) is u_k = {prefix}_step(y_k), y_k the inputs set before that doStep: "
        "a master that reads outputs after each step records u_k at t_k+1 (no direct feedthrough)"
    )


def _unit(face: Interface, unit: str) -> str:
    return f" unit={quoteattr(unit)}" if face.units and unit else ""


def _input(face: Interface, vr: int, x: Signal, what: str) -> str:
    return (
        f'    <ScalarVariable name={quoteattr(x.name)} valueReference="{vr}" causality="input" '
        f'variability="continuous" description={quoteattr(what)}><Real start="0"{_unit(face, x.unit)}/>'
        "</ScalarVariable>"
    )


def _variables(prefix: str, face: Interface, ts: float, feedthrough: bool) -> list:
    sig, ny = face.signals, face.ny
    rows = [_input(face, j, x, f"{x.what}: y[{j}], read at each communication point") for j, x in enumerate(sig.y)]
    when = "at the communication point, from its inputs" if feedthrough else "in doStep, held over [t_k, t_k + Ts)"
    rows.append(
        f'    <ScalarVariable name={quoteattr(sig.u.name)} valueReference="{ny}" causality="output" '
        f'variability="continuous" description={quoteattr(f"{sig.u.what}: u_k = {prefix}_step(y_k), computed {when}")}>'
        f"<Real{_unit(face, sig.u.unit)}/></ScalarVariable>"
    )
    rows.append(
        f'    <ScalarVariable name="Ts" valueReference="{ny + 1}" causality="local" variability="constant" '
        f'initial="exact" description="sample period (s): the only communication step accepted">'
        f'<Real start="{float(ts)!r}"{_unit(face, "s")}/></ScalarVariable>'
    )
    if sig.command is not None:
        what = (
            "step command c_k of the reference, read at each communication point and run through the prefilter "
            f"({prefix}_set_command)"
        )
        rows.append(_input(face, ny + 2, sig.command, what))
    for j, x in enumerate(sig.ref):
        rows.append(_input(face, ny + 2 + j, x, f"{x.what} at the communication point ({prefix}_step's ref[{j}])"))
    for vr, name, field, value, c in face.params():
        if field is not None:
            what = f"{c.doc}; {c.rule}; tunable: a new value takes effect at the next doStep"
            rows.append(
                f'    <ScalarVariable name={quoteattr(name)} valueReference="{vr}" causality="parameter" '
                f'variability="tunable" initial="exact" description={quoteattr(what)}>'
                f'<Real start="{value!r}"{_unit(face, c.unit)}/></ScalarVariable>'
            )
        else:
            rows.append(
                f'    <ScalarVariable name={quoteattr(name)} valueReference="{vr}" causality="calculatedParameter" '
                f'variability="fixed" initial="calculated" description={quoteattr(f"{c.doc}; {c.reason}")}>'
                f"<Real{_unit(face, c.unit)}/></ScalarVariable>"
            )
    return rows


def _unit_definitions(face: Interface) -> list:
    if not face.units:
        return []
    sig = face.signals
    units = [x.unit for x in (*sig.inputs, sig.u)] + ["s"] + [c.unit for c in (*face.tunable, *face.fixed)]
    out = ["  <UnitDefinitions>"]
    for unit in sorted(set(u for u in units if u)):
        base = base_unit(unit)
        attrs = "".join(f' {k}="{v!r}"' if k == "factor" else f' {k}="{v}"' for k, v in (base or {}).items())
        out.append(
            f"    <Unit name={quoteattr(unit)}>" + (f"<BaseUnit{attrs}/>" if base is not None else "") + "</Unit>"
        )
    return out + ["  </UnitDefinitions>"]


def description_xml(prefix: str, face: Interface, ts: float, description: str, guid: str, feedthrough: bool) -> str:
    """The ``modelDescription.xml`` text of an FMU with interface ``face`` (value references: the module's)."""
    from .._version import __version__

    ny = face.ny
    inputs = [str(j + 1) for j in range(ny)] + [
        str(face.first_extra + 1 + j) for j in range(len(face.signals.ref) + (1 if face.signals.command else 0))
    ]  # 1-based indices of the inputs (the variables' order: y, u, Ts, the command or the reference)
    deps = f'dependencies="{" ".join(inputs)}" dependenciesKind="{" ".join(["dependent"] * len(inputs))}"'
    deps = deps if feedthrough else 'dependencies=""'
    calc = [f'    <Unknown index="{face.first_param + 1 + k}" dependencies=""/>'
            for k, (_, _, field, _, _) in enumerate(face.params()) if field is None]  # fmt: skip
    desc = f"{timing_line(prefix, feedthrough)}. {description}"
    return "\n".join(
        [
            '<?xml version="1.0" encoding="UTF-8"?>',
            f'<fmiModelDescription fmiVersion="2.0" modelName={quoteattr(prefix)} guid="{guid}" '
            f'description={quoteattr(desc)} generationTool="dobtsmc {__version__}" '
            f'variableNamingConvention="structured" numberOfEventIndicators="0">',
            f'  <CoSimulation modelIdentifier="{prefix}" needsExecutionTool="false" '
            'canHandleVariableCommunicationStepSize="false" canInterpolateInputs="false" maxOutputDerivativeOrder="0" '
            'canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="false" '
            'canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false">',
            f'    <SourceFiles><File name="{prefix}.c"/><File name="{prefix}_fmi2.c"/></SourceFiles>',
            "  </CoSimulation>",
            *_unit_definitions(face),
            '  <LogCategories><Category name="logStatusWarning"/><Category name="logStatusError"/></LogCategories>',
            f'  <DefaultExperiment startTime="0" stepSize="{float(ts)!r}"/>',
            "  <ModelVariables>",
            *_variables(prefix, face, ts, feedthrough),
            "  </ModelVariables>",
            "  <ModelStructure>",
            f'    <Outputs><Unknown index="{ny + 1}" {deps}/></Outputs>',
            f'    <InitialUnknowns><Unknown index="{ny + 1}" {deps}/>',
            *calc,
            "    </InitialUnknowns>",
            "  </ModelStructure>",
            "</fmiModelDescription>",
            "",
        ]
    )
