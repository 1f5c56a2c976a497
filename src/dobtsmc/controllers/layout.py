"""One schema for the controller kernel's arrays: parameters, state and scratch.

The parameter vector's slots are the rows of :mod:`dobtsmc.controllers.params`.

The kernel (:mod:`dobtsmc.controllers.core`) reads every array through named
offsets (``pc[P_GAIN]``, ``s[S_UN]``), never through arithmetic on positions spread
over files.  This module is the only place that knows where each quantity lives.
From one :class:`Layout` it writes

* the Python constants a generated kernel module is compiled with
  (:meth:`Layout.python_constants`), and
* the C ``#define``\\ s of an exported controller (:meth:`Layout.c_constants`),

so the simulator, the step API and the exported C index the same way.

What is *structure* (fixed when the kernel is built, it decides array sizes and the
DOB's exponents of eq. 35): the plant order ``n``, the number of measured signals,
the observed channels, the observer order ``N = n + 1`` (eq. 34) and the feedback
(state, or output: only ``x_1`` measured, with the output-chain observer).  A
state-feedback kernel has no output-chain observer at all: its blocks are empty and
the compile-time constant ``OUTPUT_FB = False`` removes its code (numba freezes module
globals as constants; the C export leaves the dead branches out).  Everything else
(gains, exponents alpha, the controller kind, the sign source, the sampling period)
is a runtime value in ``p``: changing it never recompiles.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, NamedTuple

from .params import (  # noqa: F401 (the kernel's codes: imported from here by the kernel's consumers)
    MODE_DOB,
    MODE_ESO,
    MODE_NONE,
    MODE_PID,
    N_OBS2,
    SIGN_EXACT,
    SIGN_OBSERVER,
    SIGN_REMARK3,
    SLOTS,
)

__all__ = ["Block", "STATE", "MEMORY", "SCRATCH", "KF_TUPLES", "Layout"]


class Block(NamedTuple):
    """One named block of an array: ``<prefix><name>`` is its offset, ``size(layout)`` its length."""

    name: str
    size: Callable


def _offsets(entries, layout, prefix, end="SIZE", start=0):
    """The offsets of consecutive blocks (a :class:`Block` or a parameter ``Slot``), then ``<prefix><end>``."""
    out, o = {}, start
    for block in entries:
        out[f"{prefix}{block.name}"] = o
        o += block.size(layout)
    out[f"{prefix}{end}"] = o
    return out


def _one(layout) -> int:
    return 1


# state s: the continuous part (S_NC long: the channel observers, eq. (32)'s observer, the output-chain
# observer, Remark 3's integral), then the memory (u_n, v, the sgn used and the sigma estimate behind it,
# the ring buffer of h: its position, then LAG values)
STATE = (
    Block("OBS", lambda L: L.nch * L.N),
    Block("OBS2", lambda L: N_OBS2),
    Block("OUT", lambda L: L.n_out),
    Block("INT", _one),
    # the Kalman estimator's filtered estimate xhat_k|k (chain, then d_i, d_i' per modelled channel; a sensor set
    # that leaves states out): in the continuous part with a zero rate, so every RK4 stage reads it held
    Block("KF", lambda L: L.n_kf),
)
# the command prefilter's state (r, r', ..., r^(n); a steps reference only) sits before the ring buffer, whose
# length is the runtime LAG
MEMORY = tuple(Block(name, _one) for name in ("UN", "V", "SGN", "SIGEST", "HIDX")) + (
    Block("PRE", lambda L: L.n + 1 if L.prefilter else 0),
    # the Kalman estimator's u it predicts with (the u last applied), and 0 until the first measurement update
    # (then 1: the next sample predicts first)
    Block("KFU", lambda L: 1 if L.kalman else 0),
    Block("KFN", lambda L: 1 if L.kalman else 0),
    # the actuator: the u applied at the last sample and 0 before the first (then 1), for the slew limit
    Block("ULAST", _one),
    Block("USTART", _one),
    # the PID baseline: its integral term (in u's units), its filtered derivative term and the last error e1
    Block("PID", lambda L: 3),
    Block("HBUF", lambda L: L.lag),
)
# scratch w: the estimates d_i^(j) (n per observed channel), q (everything in sigma but x_n'), f, g, the
# applied u (held over the sample), the output observer's rates at the sample, and the reference
# r, r', ..., r^(n) at the sample (written by the caller; zeros: regulation, r = 0)
SCRATCH = (
    Block("EST", lambda L: L.nch * L.n),
    *(Block(name, _one) for name in ("Q", "F", "G", "U")),
    # the actuator at this sample: 1 if a limit applies, and its range (plant.u_limit within the slew limit of
    # the last u): what the anti-windup reads
    *(Block(name, _one) for name in ("UON", "ULO", "UHI")),
    # the PID at this sample: e1, the new derivative term, and scratch for the reference's feedforward
    Block("PIDE", _one),
    Block("PIDD", _one),
    Block("XR", lambda L: L.n),
    Block("DZ", lambda L: L.n_out),
    Block("REF", lambda L: L.n + 1),
    Block("CMD", lambda L: 1 if L.prefilter else 0),  # the step command c_k (a steps reference only)
    # the Kalman estimator's scratch: the prediction xhat_k|k-1, the predictor's four RK4 stages and its stage
    # state, the innovations
    Block("KFX", lambda L: L.n_kf),
    Block("KFK", lambda L: 4 * L.n_kf),
    Block("KFT", lambda L: L.n_kf),
    Block("KFI", lambda L: len(L.kf_meas)),
)


KF_TUPLES = ("KF_MEAS", "KF_CHAN")  # the Kalman estimator's index tuples (compile-time, like CHAN; (0,): none)


def _tuple(values) -> str:
    """A Python tuple literal of ints: ``(1,)``, ``(0, 2)``."""
    return "(" + ", ".join(str(i) for i in values) + ("," if len(values) == 1 else "") + ")"


@dataclass(frozen=True)
class Layout:
    """Array layout of the controller kernel for one structure.

    Parameters
    ----------
    n : int
        Order of the canonical form (eq. 33).
    ny : int
        Number of measured (physical) signals ``y``.
    channels : tuple of int
        0-based observed mismatched channels ``i`` (``x_i' = x_{i+1} + d_i``).
    lag : int
        Remark 3's ``tau`` in samples: the length of the ring buffer of ``h`` at the end of
        the state.  It sizes the state only (``S_SIZE``), not the compiled kernel.
    output : bool
        Output feedback (``controller.feedback = "output"``): the kernel carries the
        output-chain observer (``N_OUT = n + 2`` states, gains, scratch); without it none.
    prefilter : bool
        A steps reference (``reference.steps``): the kernel carries the command prefilter
        (:mod:`dobtsmc.controllers.prefilter`; its state ``S_PRE``, ``n + 1`` long, and the
        command ``w[W_CMD]``); without it none.
    kf_meas : tuple of int
        The Kalman estimator's measured canonical states (0-based; ``sensors.measured`` with
        ``observer.estimator = "kalman"``); empty: no estimator (every state measured, or the
        output-chain observer).
    kf_chan : tuple of int
        The 0-based channels whose disturbance ``d_i`` is a state of the estimator (an
        integrated random walk, :mod:`dobtsmc.observers.kalman`).
    limits : bool
        The actuator has a limit (``plant.u_limit`` or ``plant.u_rate_limit`` set): the kernel carries the one
        clamp of the input (:func:`dobtsmc.controllers.actuation.clamp_input`, ``U_LIMITS``); without it ``u``
        passes unchanged and the clamp is compiled out (it cost 4 % of the ESOSMC loop's instructions).
    """

    n: int
    ny: int
    channels: tuple
    lag: int = 1
    output: bool = False
    prefilter: bool = False
    kf_meas: tuple = ()
    kf_chan: tuple = ()
    limits: bool = True

    @property
    def kalman(self) -> bool:
        """The kernel carries the Kalman estimator (a sensor set that leaves states out)."""
        return bool(self.kf_meas)

    @property
    def n_kf(self) -> int:
        """States of the Kalman estimator: ``x1..xn``, then ``d_i``, ``d_i'`` per modelled channel (0: none)."""
        return self.n + 2 * len(self.kf_chan) if self.kalman else 0

    @property
    def N(self) -> int:
        """Observer states per channel: ``n + 1`` (eq. 34); the ESO uses the first 2."""
        return self.n + 1

    @property
    def nch(self) -> int:
        return len(self.channels)

    @property
    def n_out(self) -> int:
        """States of the output-chain observer: ``y, y', .., y^(n-1)``, the lumped ``D`` and ``D'`` (0: state feedback)."""
        return self.n + 2 if self.output else 0

    def constants(self) -> dict:
        """Every named constant: structure, ``P_*`` (params), ``S_*`` (state), ``W_*`` (scratch)."""
        n, N, nch = self.n, self.N, self.nch
        c = {"N_X": n, "N_Y": self.ny, "N_OBS": N, "NCH": nch, "N_OUT": self.n_out, "OUTPUT_FB": self.output}
        c["PREFILTER"] = self.prefilter
        c["U_LIMITS"] = self.limits
        c.update(KALMAN=self.kalman, N_KF=self.n_kf, N_KM=len(self.kf_meas), N_KC=len(self.kf_chan))
        c.update(_offsets(SLOTS, self, "P_"))
        c.update(_offsets(STATE, self, "S_", end="NC"))
        c.update(_offsets(MEMORY, self, "S_", start=c["S_NC"]))
        c.update(_offsets(SCRATCH, self, "W_"))
        c.update(
            MODE_NONE=MODE_NONE,
            MODE_DOB=MODE_DOB,
            MODE_ESO=MODE_ESO,
            MODE_PID=MODE_PID,
            N_OBS2=N_OBS2,
            SIGN_EXACT=SIGN_EXACT,
            SIGN_REMARK3=SIGN_REMARK3,
            SIGN_OBSERVER=SIGN_OBSERVER,
        )
        return c

    def python_constants(self) -> str:
        """Module-level Python assignments (numba freezes them as compile-time constants).

        ``S_SIZE`` is left out: it depends on the runtime ``LAG``, and the kernel never needs it.
        """
        lines = [f"{k} = {v}" for k, v in self.constants().items() if k != "S_SIZE"]
        lines.append(f"CHAN = {_tuple(self.channels)}" if self.nch else "CHAN = (0,)  # no observed channel: unused")
        lines += [f"{name} = {_tuple(getattr(self, name.lower()) or (0,))}" for name in KF_TUPLES]
        return "\n".join(lines) + "\n"

    def c_constants(self, prefix: str) -> str:
        """The same constants as C ``#define``\\ s named ``PREFIX_NAME``."""
        lines = [f"#define {prefix}_{k} {int(v)}" for k, v in self.constants().items()]
        kf = tuple((k, getattr(self, k.lower())) for k in KF_TUPLES) if self.kalman else ()  # (C warns on unused)
        for name, values in (("CHAN", self.channels), *kf):
            text = ", ".join(str(i) for i in values) or "0"
            lines.append(f"static const int {prefix}_{name}[{max(len(values), 1)}] = {{{text}}};")
        return "\n".join(lines) + "\n"

    def param_names(self) -> list:
        """Human-readable name of each entry of ``p`` (for the exported C's header comment)."""
        names = []
        for slot in SLOTS:
            k, name = slot.size(self), slot.name.lower()
            names += [name] if k == 1 else [f"{name}[{j}]" for j in range(k)]
        return names
