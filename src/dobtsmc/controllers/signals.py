"""Every signal that crosses the kernel boundary: one row each, with its slot, name, unit and activity.

The controller's state ``s`` (:func:`state_signals`) and the record of a run
(:func:`record_signals`) are tables of :class:`Signal` rows.  Each row says where the
value lives (its array and slot), its name, its unit and when it is active; the rule is
evaluated once, in Python, from the controller's spec, so the simulator's record, its
column names, the units, the python-control state names and the diverged-state message
all read the same rows.

Units are symbolic in the rows and resolved against the plant model (:func:`unit_text`):
``("x", i, k)`` is the unit of the canonical ``x_{i+1}`` per second ``k`` times
(:meth:`PlantModel.canonical_unit`), ``("u", k)`` the control input's per ``s^k``,
``("phys", name)`` a physical state's, ``("1",)`` a pure number, ``("s",)`` time.
They follow from the equations, never from a name's spelling:

* channel ``i``'s DOB (eq. 34): ``z_j ~ d_i^{(j-2)}``, ``z_1 ~ x_i``: ``("x", i, j - 1)``;
* eq. (32)'s observer on ``x_n' = f + g u + d_n``: ``z4 ~ x_n``, ``z5 ~ d_n``, ``z6 ~ d_n'``;
* the output chain on ``y = x_1``: ``yhat_dj ~ y^{(j)}``, ``Dhat ~ y^{(n)}``, ``Dhat_d1 ~ y^{(n+1)}``;
* ``sigma`` and its estimate ~ ``x_n'`` (eq. 36); Remark 3's ``int q dt`` and ``h`` ~ ``x_n``;
* the switching part ``u_n`` ~ ``x_n'``: the law is ``u = g^-1 (u_eq + u_n)`` (eqs. 4, 20; 50-51 for the EHA), ``u_eq``
  and ``u_n`` add to ``x_n'`` and ``g^-1`` turns the sum into the input's unit; ``v`` (``u_n' + T u_n = v``,
  eqs. 6, 22) ~ ``x_n'`` per second; the sign used ``sgn_used`` is a pure number;
* channel ``i``'s lumped disturbance ``d_i`` (``x_i' = x_(i+1) + d_i``) and its estimate ~ ``x_i'``.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..plants.base import per_second
from .params import MODE_DOB, MODE_ESO, MODE_PID, N_OBS2

__all__ = [
    "S",
    "W",
    "LOOP",
    "POST",
    "Signal",
    "state_signals",
    "all_state_signals",
    "RECORD_GROUPS",
    "record_constants",
    "record_signals",
    "unit_text",
    "signal_units",
]

S, W, LOOP, POST = "s", "w", "loop", "post"  # where a value lives: the controller's state, its scratch,
# the loop itself, or the record after the run (computed from its other columns)


@dataclass(frozen=True)
class Signal:
    """One signal: ``name``, ``unit`` (symbolic, see the module), and where it lives: ``array``
    (``"s"``, ``"w"`` or ``"loop"``: a value of the loop's own) at ``slot``."""

    name: str
    unit: tuple
    array: str
    slot: int


def _state_rows(layout, k: dict) -> list:
    """``(Signal, rule)`` for every entry of ``s``; ``rule(mode, obs2)`` says whether it is a recorded state in use."""
    n, N, out = layout.n, layout.N, layout.output
    rows = []
    for ch, i in enumerate(layout.channels):
        for j in range(N):  # DOB (eq. 34): z1 ~ x_i, z2 ~ d_i, z3 ~ d_i', ...; the ESO uses Z1, Z2 (eq. 39)
            dob = Signal(f"z{j + 1}_ch{i + 1}", ("x", i, j), S, k["S_OBS"] + ch * N + j)
            rows.append((dob, lambda mode, obs2: mode == MODE_DOB and not out))
            if j < 2:
                eso = Signal(f"Z{j + 1}_ch{i + 1}", ("x", i, j), S, k["S_OBS"] + ch * N + j)
                rows.append((eso, lambda mode, obs2: mode == MODE_ESO))
    for j in range(N_OBS2):  # eq. (32): z4 ~ x_n, z5 ~ d_n, z6 ~ d_n'
        rows.append((Signal(f"z{j + 4}_ch{n}", ("x", n - 1, j), S, k["S_OBS2"] + j), lambda mode, obs2: obs2))
    chain = [f"yhat_d{j}" for j in range(n)] + ["Dhat", "Dhat_d1"] if out else []
    for j, name in enumerate(chain):  # the output chain: y^(j), then D ~ y^(n) and D'
        rows.append((Signal(name, ("x", 0, j), S, k["S_OUT"] + j), lambda mode, obs2: True))
    rows.append(  # Remark 3's int q dt (eq. 31); at rest in the PID (no surface)
        (Signal("h_integral", ("x", n - 1, 0), S, k["S_INT"]), lambda mode, obs2: mode != MODE_PID)
    )
    for j, name in enumerate(("pid_integral", "pid_derivative")):  # the PID's terms, in u's units: named in every
        sig = Signal(name, ("u", 0), S, k["S_PID"] + j)  # kind's state, recorded in the PID's
        rows += [(sig, None), (sig, lambda mode, obs2: mode == MODE_PID)]
    if layout.kalman:  # the Kalman estimator's xhat_k|k (observers/kalman.py): x1..xn, then d_i, d_i' per channel
        kf = [(f"kf_x{j + 1}", ("x", j, 0)) for j in range(n)]
        for i in layout.kf_chan:
            kf += [(f"kf_d{i + 1}", ("x", i, 1)), (f"kf_d{i + 1}_rate", ("x", i, 2))]
        for j, (name, unit) in enumerate(kf):
            rows.append((Signal(name, unit, S, k["S_KF"] + j), lambda mode, obs2: True))
        rows += [(Signal("kf_u", ("u", 0), S, k["S_KFU"]), None), (Signal("kf_started", ("1",), S, k["S_KFN"]), None)]
    xn1 = (
        "x",
        n - 1,
        1,
    )  # x_n': u = g^-1 (u_eq + u_n) (eqs. 4, 20) adds u_n to x_n', so u_n and sigma are in its units
    memory = [("un", xn1), ("v", ("x", n - 1, 2)), ("sgn", ("1",)), ("sigest", xn1), ("hidx", ("1",))]
    for name, unit in memory:  # the filter memory, the sign used and the sigma behind it, the ring buffer of h
        rows.append((Signal(name, unit, S, k[f"S_{name.upper()}"]), None))
    rows += [(Signal("u_last", ("u", 0), S, k["S_ULAST"]), None), (Signal("u_started", ("1",), S, k["S_USTART"]), None)]
    rows.append((Signal("pid_error_last", ("x", 0, 0), S, k["S_PID"] + 2), None))
    for j in range(layout.lag):
        rows.append((Signal(f"h_buffer{j}", ("x", n - 1, 0), S, k["S_HBUF"] + j), None))
    return rows


def state_signals(layout, mode: int, obs2: bool) -> list:
    """The recorded controller states in use (observers, eq. 32's if ``obs2``, the output chain, the integral)."""
    rows = _state_rows(layout, layout.constants())
    return [sig for sig, rule in rows if rule is not None and rule(mode, obs2)]


def all_state_signals(layout, mode: int, obs2: bool) -> list:
    """One :class:`Signal` per entry of ``s``, in slot order; an observer slot not in use is ``s<j>_unused``."""
    k = layout.constants()
    out = [Signal(f"s{j}_unused", ("1",), S, j) for j in range(k["S_SIZE"])]
    for sig, rule in _state_rows(layout, k):
        if rule is None or rule(mode, obs2):
            out[sig.slot] = sig
    return out


def _loop_rows(plant) -> list:
    """The columns the loop writes itself (``t``, the states, the control, the sign, the lumped d)."""
    n = plant.n
    rows = [Signal("t", ("s",), LOOP, 0)] + [Signal(f"x{i + 1}", ("x", i, 0), LOOP, 0) for i in range(n)]
    if plant.kind == "physical":
        rows += [Signal(f"plant_{s}", ("phys", s), LOOP, 0) for s in plant.state_names]
    rows += [
        Signal("u", ("u", 0), LOOP, 0),
        Signal("un", ("x", n - 1, 1), LOOP, 0),  # u = g^-1 (u_eq + u_n) (eqs. 4, 20): u_n adds to x_n'
        Signal("v", ("x", n - 1, 2), LOOP, 0),  # u_n' + T u_n = v (eqs. 6, 22): x_n' per second
        Signal("sigma", ("x", n - 1, 1), LOOP, 0),  # eq. (36): x_n' + q
        Signal("sgn_used", ("1",), LOOP, 0),  # the sign of sigma: a pure number
        Signal("sigma_est", ("x", n - 1, 1), LOOP, 0),
    ]
    return rows + [Signal(d, ("x", i, 1), LOOP, 0) for i, d in enumerate(plant.disturbance_labels())]


# the first column of each group the loop writes (its engine's constants R_*): after them, the
# estimates d_hat (from w) and the controller states (from s) of the spec's record
RECORD_GROUPS = {"X": "x1", "U": "u", "UN": "un", "V": "v", "SIGMA": "sigma", "SGN": "sgn_used", "SIGEST": "sigma_est"}


def record_constants(plant) -> dict:
    """``R_*``: the columns of the loop's own groups (``R_PHYS`` the physical states, ``R_D`` the lumped d,
    ``R_EST`` the first column after them)."""
    rows = _loop_rows(plant)
    col = {sig.name: c for c, sig in enumerate(rows)}
    out = {f"R_{g}": col[name] for g, name in RECORD_GROUPS.items()}
    out["R_PHYS"] = col["x1"] + plant.n
    out["R_D"] = col["sigma_est"] + 1
    out["R_EST"] = len(rows)
    return out


def record_signals(plant, spec) -> list:
    """Every column of a run's record, in order: the loop's own, the estimates, the controller states."""
    rows = _loop_rows(plant)
    labels, n = plant.disturbance_labels(), plant.n
    if spec.has_channel_estimates:  # TSMC has no observer; output feedback no channel DOB
        w_est = spec.layout.constants()["W_EST"]
        rows += [Signal(f"{labels[i]}_hat", ("x", i, 1), W, w_est + ch * n) for ch, i in enumerate(spec.channels)]
    if spec.tracking:  # the reference at the sample, as the law used it
        rows.append(Signal("r", ("x", 0, 0), W, spec.layout.constants()["W_REF"]))
    rows += state_signals(spec.layout, spec.mode, spec.uses_matched_observer)
    if spec.tracking:  # the tracking error of the true x1: the record's x1 - r, after the run
        rows.append(Signal("e1", ("x", 0, 0), POST, 0))
    return rows


def unit_text(unit: tuple, plant) -> str:
    """The CF text of a symbolic unit for ``plant``; a plant that declares no units is dimensionless."""
    if unit[0] == "s":
        return "s"
    if unit[0] == "1" or not (plant.canonical_units or plant.state_units):
        return "1"
    if unit[0] == "x":
        return plant.canonical_unit(unit[1], unit[2])
    if unit[0] == "phys":
        return plant.state_unit(unit[1])
    return per_second(plant.input_unit, unit[1])


def signal_units(plant, spec) -> dict:
    """``{name: unit}`` of every recorded signal of ``spec`` on ``plant`` (``t`` included)."""
    return {sig.name: unit_text(sig.unit, plant) for sig in record_signals(plant, spec)}
