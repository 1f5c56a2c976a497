"""The derived chain form of a physical plant (eq. 33 with n = r): what :func:`derive` returns."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..base import per_second

__all__ = ["InChain", "ChainForm"]


@dataclass(frozen=True, eq=False)
class InChain:
    """f, g and the disturbance coefficients written in the chain state ``z = (x1..xr)``, on one branch.

    A linear map has one branch; a map solved through a root (the maglev's
    ``x3 = g0 - (k/m) i^2/x^2`` for ``i``) has one per root, and
    :func:`~dobtsmc.plants.physical.inverse.choose_branch` picks the one that gives ``x0`` back.

    ``recovered``: ``((state index, expression of z, t, p), ...)`` the physical states ``z``
    determines on this branch.  ``f``, ``g``: expressions of ``(z, t, p)``, ``None`` where they
    depend on a physical state ``z`` does not determine (an internal state that does not cancel).
    ``channels[k][j]``: the coefficient of disturbance input ``j`` in channel ``k`` in ``(z, u, t,
    p)``, or ``None``.  ``missing``: "" when f, g and every coefficient are available, else why not.
    """

    recovered: tuple
    f: object
    g: object
    channels: tuple
    missing: str

    @property
    def available(self) -> bool:
        """f and g can be computed from the chain state alone (what the controller's kernel needs)."""
        return self.f is not None and self.g is not None


@dataclass(frozen=True, eq=False)
class ChainForm:
    """A physical plant ``x' = F(x, u, w, t; p)``, ``y = h(x, t)`` and its chain form.

    Declarations (from the file): ``states``, ``state_units``, ``input``, ``input_unit``,
    ``disturbances``, ``disturbance_units``, ``params`` (:class:`~dobtsmc.plants.base.Param`, the
    order of ``p`` and ``pn``), ``labels`` (the chain disturbances' names, ``LABELS`` or
    ``d1..dr``), ``limits`` (``((state index, lo, hi), ...)``, ``None`` for an open side),
    ``scale`` (``STATE_SCALE`` or ``()``), ``lines`` (top-level name -> line of the file).

    Symbols: ``x``, ``u``, ``w``, ``t``, ``p`` (named as in the file) and ``z`` (``x1..xr``).

    The derivation, every expression of ``(x, t, p)`` unless said otherwise, ``p`` the nominal
    model's parameters where the controller uses it:

    * ``F``: the dynamics (of ``x, u, w, t, p``), ``h``: the output;
    * ``r``: the relative degree from u to y; ``map``: ``z_k = L_a^(k-1) h`` (plus the time
      derivative when h or F depends on t), ``a = F(x, 0, 0)``, ``b = dF/du``;
    * ``jacobian[k][i] = dz_k/dx_i``;
    * ``f = L_a z_r`` (+ ``dz_r/dt``), ``g = L_b z_r``: eq. (33)'s ``x_r' = f + g u + d_r``;
    * ``channels[k][j] = (dz_k/dx)(dF/dw_j)`` (of ``x, u, t, p``): ``d_k = sum_j channels[k][j] w_j``;
    * ``mismatched``: 0-based channels ``k < r - 1`` a disturbance input enters (the default
      observed channels);
    * ``time_varying``: the map depends on t (then it has no ``canonical(xp, pn, out)``);
    * ``in_chain``: the same in the chain state, one :class:`InChain` per branch of the map's inverse.

    ``seconds``: the derivation's time when it was derived; ``origin``: ``"derived"`` or
    ``"disk"`` (loaded from the cache).
    """

    file: str
    digest: str
    states: tuple
    state_units: tuple
    input: str
    input_unit: str
    disturbances: tuple
    disturbance_units: tuple
    params: tuple
    labels: tuple
    limits: tuple
    scale: tuple
    lines: dict
    x: tuple
    u: object
    w: tuple
    t: object
    p: tuple
    z: tuple
    F: tuple
    h: object
    r: int
    map: tuple
    jacobian: tuple
    f: object
    g: object
    channels: tuple
    mismatched: tuple
    time_varying: bool
    in_chain: tuple
    seconds: float = 0.0
    origin: str = "derived"

    @property
    def n_states(self) -> int:
        return len(self.states)

    @property
    def internal(self) -> int:
        """Number of internal states (``N - r``): the zero dynamics' order."""
        return len(self.states) - self.r

    @property
    def param_names(self) -> tuple:
        return tuple(q.name for q in self.params)

    @property
    def nominal(self) -> np.ndarray:
        """The declared (nominal) parameter values, in the order of ``p``."""
        return np.array([q.value for q in self.params], dtype=np.float64)

    @property
    def chain_units(self) -> tuple:
        """Units of ``x1..xr`` when the output is a state (its unit, per second k - 1 times: ``m, m/s, m/s^2``);
        ``()`` (dimensionless) for an output that is an expression."""
        if self.h not in self.x:
            return ()
        unit = self.state_units[self.x.index(self.h)]
        return tuple(per_second(unit, k) for k in range(self.r))

    def where(self, name: str) -> str:
        """``file:line`` of a top-level name of the file (the file alone if it has none)."""
        line = self.lines.get(name)
        return f"{self.file}:{line}" if line else self.file
