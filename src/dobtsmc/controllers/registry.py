"""The controller kinds: one row per controller that exists, the only list of them.

Each :class:`ControllerKind` says the name a scenario, a study, a recipe and the command
line use (``controller.run``, ``--controller``, ``controllers = [...]``), its label in tables
and figures, its kernel mode (the ``P_MODE`` that :mod:`dobtsmc.controllers.core` branches on,
a ``MODE_*`` of :mod:`dobtsmc.controllers.params`), the channel estimator it runs, and which
rows of :data:`~dobtsmc.controllers.params.PARAMS` its law reads (by field, in groups: the
sliding-mode law, its surface, its observer; a row no kind lists is read by all of them).
Everything that loops over the controllers reads :data:`KINDS` / :data:`NAMES`: the spec's
check and mode, the scenario's
specs and per-controller override tables, ``dobtsmc check`` (which items apply), the tuning
recipe's controller and the study's ``controllers``.  tests/controllers/test_registry.py holds the rows to
the runs: a row a kind does not read changes nothing in its run, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ConfigError
from .params import MODE_DOB, MODE_ESO, MODE_NONE, MODE_PID, PARAMS

__all__ = [
    "DOB",
    "ESO",
    "KINDS",
    "NAMES",
    "OBSERVERS",
    "PID",
    "SMC",
    "TERMINAL",
    "ControllerKind",
    "common",
    "default_run",
    "kind",
    "reads",
]

OBSERVERS = ("none", "dob", "eso")  # the channel estimator a kind runs on the mismatched channels

# Groups of PARAMS fields that only some controllers read.  A row in no kind's ``reads`` is read by
# every controller: the loop around every law (sampling, the actuator limit, the measurement and its
# estimator, the reference), so a new shared parameter is one row of params.py and nothing here.

# The sliding-mode law (eqs. 3-7 / 19-23) and its sign sources (Remark 3, eq. 32's matched observer).
SMC = ("c", "T", "gain", "sign", "sign_lag", "compensate", "dob2_L", "dob2_lambda", "dob2_mu")
TERMINAL = ("alpha",)  # the terminal surface's exponents (eqs. 8, 37); a linear surface has alpha = 1
DOB = ("channels", "dob_L", "dob_lambda", "dob_mu", "kalman_dob")  # the channel DOB (eqs. 15, 34-35)
ESO = ("channels", "eso_a1", "eso_a2", "eso_b")  # the channel ESO (eq. 39)
# the PID baseline (not in the paper; controllers/pid.py): its gains, the design rule's choices, the feedforward
PID = ("kp", "ki", "kd", "pid_filter", "pid_crossover", "pid_margin", "feedforward", "pid_gains")


@dataclass(frozen=True)
class ControllerKind:
    """One controller: its name, label, kernel mode, channel estimator and the parameters it reads.

    ``reads`` are the fields of :data:`~dobtsmc.controllers.params.PARAMS` it reads beyond
    :func:`common` (the groups above, or a new kind's own rows); ``surface`` says in words which
    surface its law slides on (``dobtsmc check``); ``default`` whether ``controller.run`` runs it when a
    scenario leaves the key out (the paper's three; a baseline is asked for).
    """

    name: str
    label: str
    mode: int
    observer: str
    surface: str
    reads: tuple
    doc: str = ""
    default: bool = True


KINDS = (
    ControllerKind(
        "tsmc",
        "TSMC",
        MODE_NONE,
        "none",
        "terminal sliding surface (eqs. 3, 8)",
        SMC + TERMINAL,
        "terminal sliding mode control, no disturbance observer (Sec. 2, eqs. 3-7)",
    ),
    ControllerKind(
        "esosmc",
        "ESOSMC",
        MODE_ESO,
        "eso",
        "linear surface (alpha = 1, eq. 40)",
        SMC + ESO,
        "sliding mode control with an extended state observer per mismatched channel (eqs. 39-40)",
    ),
    ControllerKind(
        "dobtsmc",
        "DOBTSMC",
        MODE_DOB,
        "dob",
        "terminal sliding surface (eqs. 19, 36-37)",
        SMC + TERMINAL + DOB,
        "the paper's design: a finite-time DOB per mismatched channel and the terminal surface (eqs. 19-23, 34-37)",
    ),
    ControllerKind(
        "pid",
        "PID",
        MODE_PID,
        "none",
        "no sliding surface (a PID on e1 = x1 - r)",
        PID,
        "the field's baseline: a PID on the chain's output with conditional integration at the input limits, a "
        "filtered derivative and a standard default design (controllers/pid.py, docs/pid.md); not in the paper",
        default=False,
    ),
)
NAMES = tuple(k.name for k in KINDS)  # in this order everywhere (tables, figures, the scenario's specs)
_BY_NAME = {k.name: k for k in KINDS}


def kind(name: object, key: str = "controller") -> ControllerKind:
    """The kind called ``name``; one line naming ``key`` otherwise (:class:`~dobtsmc.ConfigError`)."""
    if not isinstance(name, str) or name not in _BY_NAME:
        raise ConfigError(key, name, f"must be one of {', '.join(NAMES)}")
    return _BY_NAME[name]


def default_run() -> tuple:
    """The controllers ``controller.run`` runs when a scenario leaves it out (:attr:`ControllerKind.default`)."""
    return tuple(k.name for k in KINDS if k.default)


def common() -> tuple:
    """The PARAMS fields no kind lists: read by every controller (the loop around its law)."""
    claimed = {f for k in KINDS for f in k.reads}
    return tuple(p.field for p in PARAMS if p.field not in claimed)


def reads(name: str) -> tuple:
    """Every PARAMS field controller ``name`` reads (:func:`common` and its own), in the rows' order."""
    mine = set(kind(name).reads) | set(common())
    return tuple(p.field for p in PARAMS if p.field in mine)


def _check_rows() -> None:
    """Every kind reads known rows and runs a known observer; names and kernel modes are distinct."""
    fields = {p.field for p in PARAMS}
    for k in KINDS:
        unknown = sorted(set(k.reads) - fields)
        if unknown or k.observer not in OBSERVERS:
            raise ValueError(f"controller {k.name}: unknown rows {unknown} or observer {k.observer!r}")
    if len({k.mode for k in KINDS}) != len(KINDS) or len({k.name for k in KINDS}) != len(KINDS):
        raise ValueError("two controllers share a name or a kernel mode")


_check_rows()
