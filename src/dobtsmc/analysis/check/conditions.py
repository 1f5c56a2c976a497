"""The paper's conditions on the design itself, read from the scenario without a run: the surface's
``c`` Hurwitz (below eq. 7, eq. 37) and the exponents ``alpha`` of eq. (8) / (37)."""

from __future__ import annotations

import math

import numpy as np

from ...controllers.params import PARAMS, lookup
from ...controllers import registry
from ...controllers.spec import alpha_eq37
from ...errors import ConfigError
from . import suggestions as suggest
from .report import FAIL, PASS, CheckItem
from .text import fmt_list, fmt_root

__all__ = ["ALPHA_TOL", "alpha_item", "controller_keys", "hurwitz_item", "numbers"]

ALPHA_TOL = 1e-6  # choice: |alpha_k - eq.(37)_k| tolerated (rounding of printed fractions)


def controller_keys(data: dict, controller: str) -> dict:
    """The controller's effective ``c``, ``alpha``, ``T``, ``gain`` from resolved data.

    Read without building a :class:`~dobtsmc.controllers.spec.ControllerSpec` (which
    refuses a non-Hurwitz ``c``), so the check can report such a ``c`` with its roots.
    Per-controller tables (``controller.<name>.c``) override the shared keys.
    """
    registry.kind(controller, "--controller")
    rows = {p.field: p for p in PARAMS}
    return {k: lookup(data, controller, rows[k]) for k in ("c", "alpha", "T", "gain")}


def numbers(key: str, v: object, n: int) -> list:
    """``v`` as ``n`` finite floats, or one line naming ``key``."""
    if (
        not isinstance(v, list)
        or len(v) != n
        or not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v)
    ):
        raise ConfigError(key, v, f"must be a list of {n} finite numbers")
    return [float(x) for x in v]


def hurwitz_item(key: str, c: list) -> CheckItem:
    """Roots of ``p^n + c_n p^(n-1) + ... + c_1`` (below eq. 7, eq. 37), damping ratios, margin."""
    roots = np.roots([1.0] + list(reversed(c)))
    margin = float(-roots.real.max())
    zeta = [float(-r.real / abs(r)) if abs(r) > 0 else float("nan") for r in roots]
    shown = [fmt_root(r) for r in roots]
    meas = {
        "key": key,
        "c": c,
        "roots": shown,
        "damping": [round(z, 4) for z in zeta],
        "fastest_rate": float(np.abs(roots).max()),
        "margin": margin,
    }
    if margin > 0:
        return CheckItem(
            "hurwitz",
            PASS,
            f"{key} = {c}: roots {', '.join(shown)} (all Re < 0; margin {margin:.4g} = -max Re)",
            meas,
            margin,
        )
    return CheckItem(
        "hurwitz",
        FAIL,
        f"{key} = {c}: roots {', '.join(shown)}; a root has Re >= 0, the surface is not stable (not Hurwitz)",
        meas,
        margin,
        suggest.hurwitz_c(key, c),
    )


def alpha_item(key: str, alpha: list) -> CheckItem:
    """``alpha_k`` in (0, 1) and the exponent rule of eq. (8) / eq. (37) from ``alpha_n``."""
    n = len(alpha)
    bad = [a for a in alpha if not 0 < a < 1]
    meas = {"key": key, "alpha": alpha}
    if bad:
        return CheckItem(
            "alpha",
            FAIL,
            f"{key} = {alpha}: {bad} outside (0, 1)",
            meas,
            None,
            suggest.alpha_in_range(key, n),
        )
    want = [float(a) for a in alpha_eq37(alpha[-1], n)]  # eq. (37)
    dev = max(abs(a - w) for a, w in zip(alpha, want))
    meas.update(eq37=want, deviation=dev)
    eq = "eq. (8)" if n == 2 else "eq. (37)"
    if dev <= ALPHA_TOL:
        return CheckItem(
            "alpha",
            PASS,
            f"{key} = {fmt_list(alpha)} in (0, 1) and as {eq} gives from "
            f"alpha_n = {alpha[-1]:.4g} (deviation {dev:.2g})",
            meas,
            ALPHA_TOL - dev,
        )
    return CheckItem(
        "alpha",
        FAIL,
        f"{key} = {fmt_list(alpha)}: {eq} from alpha_n = {alpha[-1]:.4g} gives {fmt_list(want)} (deviation {dev:.3g})",
        meas,
        ALPHA_TOL - dev,
        suggest.alpha_rule(key, want),
    )
