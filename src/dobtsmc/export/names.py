"""The deployed controller's signals by the plant's names, made identifiers, with their units.

One rule names the signals of every deployed form: the C header's index macros, the golden vectors'
columns, the FMU's variables and the python-control systems' signals.

* ``y``: the measured signals, each named as the plant names its state (``plant.state_names``: a physical
  plant's physical names, ``x1..xn`` of a canonical plant unless the scenario labels them), with the unit of
  the state (``plant.state_units``; ``1`` when none is declared);
* ``u``: the control, named ``plant.input_name`` (default ``u``), its unit ``plant.input_unit``;
* with ``reference.source = "input"``: ``r``, ``r_d1``, ..., ``r_d<n>`` (``r, r', ..., r^(n)``), in the unit
  of ``x1`` per second to the order; with a steps reference its command ``r_cmd`` (``x1``'s unit).

A name is made an identifier (:func:`identifier`) by this rule: every character other than an ASCII letter,
digit or ``_`` becomes ``_``; a name that does not then start with a letter gets ``s_`` in front; a C99
keyword, ``Ts`` or a name of the reference (``r``, ``r_cmd``, ``r_d<k>``) gets ``_`` behind; and of names
that are still equal, the second gets ``_2``, the third ``_3`` (in the order: the plant's states, then
``u``).  So ``theta`` stays ``theta``, ``i (A)`` becomes ``i__A_`` and ``2nd`` ``s_2nd``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from ..plants.base import per_second

__all__ = ["COMMAND", "Signal", "Signals", "identifier", "plant_signals", "reference_signals", "signals", "unit_of"]

COMMAND = "r_cmd"  # a steps reference's command: golden-vector column and FMU input
_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if inline int long "
    "register restrict return short signed sizeof static struct switch typedef union unsigned void volatile while "
    "_Bool _Complex _Imaginary".split()
)
_RESERVED = re.compile(r"Ts|r|r_cmd|r_d\d+")


@dataclass(frozen=True)
class Signal:
    """One signal of the deployed controller: its identifier ``name``, the plant's ``label``, ``unit`` and
    ``what`` it is (a description)."""

    name: str
    label: str
    unit: str
    what: str


def identifier(text: str) -> str:
    """``text`` made an identifier by the rule above (before the rule for equal names)."""
    name = re.sub(r"[^A-Za-z0-9_]", "_", str(text))
    if not name[:1].isalpha() or not name[:1].isascii():
        name = "s_" + name
    if name in _KEYWORDS or _RESERVED.fullmatch(name):
        name += "_"
    return name


def _distinct(names: list) -> list:
    """Equal names made distinct: the second ``_2``, the third ``_3`` (a suffix already taken is skipped)."""
    out, seen = [], set()
    for name in names:
        new, k = name, 1
        while new in seen:
            k += 1
            new = f"{name}_{k}"
        seen.add(new)
        out.append(new)
    return out


def plant_signals(plant) -> tuple:
    """``(states, u)``: a :class:`Signal` for every physical state of ``plant`` (a
    :class:`~dobtsmc.plants.base.PlantModel`) and one for its control."""
    labels = [plant.state_label(i) for i in range(plant.nphys)] + [plant.input_name]
    names = _distinct([identifier(x) for x in labels])
    states = tuple(
        Signal(
            names[i], labels[i], plant.state_unit(s), f"measured {s}" + (f" ({labels[i]})" if labels[i] != s else "")
        )
        for i, s in enumerate(plant.state_names)
    )
    u = Signal(names[-1], labels[-1], plant.input_unit or "1", "the control")
    return states, u


def reference_signals(plant) -> tuple:
    """``r, r_d1, ..., r_d<n>``: the reference of ``x1`` and its ``n`` derivatives, with their units."""
    out = [Signal("r", "r", plant.canonical_unit(0), "the reference r of x1")]
    for k in range(1, plant.n + 1):
        out.append(Signal(f"r_d{k}", f"r^({k})", plant.canonical_unit(0, k), f"its derivative r^({k})"))
    return tuple(out)


@dataclass(frozen=True)
class Signals:
    """The signals of one deployed controller: ``y`` (what ``P_step`` takes, in order), ``u``, the reference
    ``ref`` (``r..r^(n)`` with ``reference.source = "input"``, else empty) and a steps reference's ``command``."""

    y: tuple
    u: Signal
    ref: tuple
    command: "Signal | None"

    @property
    def inputs(self) -> tuple:
        """Every input in the order of the golden vectors' columns: ``y``, the command or the reference."""
        return self.y + ((self.command,) if self.command else ()) + self.ref


def signals(scenario, controller: str) -> Signals:
    """The :class:`Signals` of ``controller`` on ``scenario`` (the measured signals:
    :meth:`~dobtsmc.controllers.spec.ControllerSpec.read_signals`)."""
    plant = scenario.plant
    spec = scenario.spec(controller)
    states, u = plant_signals(plant)
    y = tuple(states[i] for i in spec.read_signals(plant.state_names))
    ref = reference_signals(plant) if scenario.sections.reference.external else ()
    command = None
    if spec.prefilter:
        command = Signal(COMMAND, COMMAND, plant.canonical_unit(0), "the step command c of the reference")
    return Signals(y, u, ref, command)


def unit_of(unit: str, per_s: int = 0) -> str:
    """``unit`` per second to the ``per_s`` (the CF text of :func:`dobtsmc.plants.base.per_second`)."""
    return per_second(unit, per_s)
