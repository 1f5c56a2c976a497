"""The EHA's model entry (Sec. 4.2, eqs. 42-51, Table 4): its functions and constants are in
:mod:`dobtsmc.plants.eha`."""

from __future__ import annotations

from . import eha
from .base import Limit, Param, PlantModel

__all__ = ["EHA"]

EHA = PlantModel(
    model_id="eha-v1",
    n=3,
    kind="physical",
    module="dobtsmc.plants.eha",
    state_names=("x", "xdot", "P1", "P2"),
    input_names=("delta2", "delta31", "delta32"),
    mismatched=(1,),
    labels=("d_x1", "d1", "d2"),  # eq. (46): the paper calls the channel-2 disturbance d1
    state_units=("m", "m/s", "Pa", "Pa"),
    canonical_units=("m", "m/s", "m/s^2"),  # eq. (46): x1 = x, x2 = xdot, x3 = acceleration
    input_unit="V",
    params=tuple(
        Param(name, float(eha.NOMINAL[i]), eha.PARAM_UNITS[i], float(eha.VARIANCE[i]), positive=True)
        for i, name in enumerate(eha.PARAM_NAMES)
    ),
    scale=(eha.STROKE, 1.0, eha.P_MAX, eha.P_MAX),  # the stroke, 1 m/s, the relief pressure (divergence)
    limits=(  # Sec. 4.2: the end stops and the relief valve (plants/eha.py project)
        Limit("x", -eha.STROKE, eha.STROKE, "stroke"),
        Limit("P1", eha.P_MIN, eha.P_MAX, "relief valve"),
        Limit("P2", eha.P_MIN, eha.P_MAX, "relief valve"),
    ),
)
