"""The numerical example's model entry (Sec. 4.1, eq. 38): its functions are in :mod:`dobtsmc.plants.numerical`."""

from __future__ import annotations

from .base import PlantModel

__all__ = ["NUMERICAL"]

NUMERICAL = PlantModel(
    model_id="numerical-v1",
    n=2,
    kind="canonical",
    module="dobtsmc.plants.numerical",
    state_names=("x1", "x2"),
    input_names=("d1", "d2"),
    mismatched=(0,),
)
