"""The numerical example's design keys and disturbances as ``--set`` items: what a user plant written as eq. (38)
(tests/data/myplant.toml) sets to run as the built-in does (a user plant's design keys default to its own
bandwidth's, its disturbances to none)."""

from dobtsmc.scenario import resolve
from dobtsmc.scenario.defaults import DESIGN_KEYS

DISTURBANCE_KEYS = ("disturbance.d1", "disturbance.d2", "disturbance.d1_on", "disturbance.d2_on")


def numerical_design() -> list:
    """``[(key, value)]`` of the built-in ``numerical``'s design keys and disturbances."""
    data, out = resolve("numerical"), []
    for key in (*DESIGN_KEYS, *DISTURBANCE_KEYS):
        node = data
        for part in key.split("."):
            node = node[part]
        out.append((key, node))
    return out
