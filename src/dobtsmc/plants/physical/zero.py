"""Zero dynamics and singularity of a derived chain form, numerically, at given parameter values.

Zero dynamics (r < N): with y held at ``y`` (the reference at t = 0) the plant rests at an
equilibrium ``x_e`` with ``z = (y, 0, .., 0)`` and ``u_e = -f/g`` (nothing of the chain moves).
It is found by Gauss-Newton from ``x0`` on ``[Phi(x) - z*; F(x, u*(x), 0, t)] = 0`` with
``u*(x) = -f(x)/g(x)`` (least-squares steps in state-scaled coordinates, so a family of
equilibria, as the EHA's pressure level, is reached at its nearest point).  The closed loop
``x' = F(x, u*(x), 0)`` linearised there leaves the kernel of ``dPhi`` invariant; its
restriction to that kernel is the zero dynamics' linearisation, whose eigenvalues are the
plant's zeros.  ``|lambda|max`` is the largest magnitude among them and the eigenvalues of the
open-loop linearisation ``dF/dx`` (the plant's own time scale: a lone eigenvalue is judged
against it, not against itself).  FAIL (non-minimum phase: exact inversion, which SMC on
eq. 33 does, makes the internal states diverge) if any ``Re(lambda) > 1e-9 |lambda|max``;
``marginal`` for a zero at 0 (``|lambda| <= 1e-9 |lambda|max``: an integrator, as the EHA's
pressure level with friction and leakage as disturbances); else ``ok``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import sympy

from ...errors import ConfigError
from .numeric import cached_evaluator, evaluator

__all__ = ["TOL", "MAX_ITER", "ZeroDynamics", "zero_dynamics", "check_singular"]

TOL = 1e-9  # relative: Re(lambda) > TOL |lambda|max is unstable, |lambda| <= TOL |lambda|max is a zero at 0
MAX_ITER = 60


@dataclass(frozen=True)
class ZeroDynamics:
    """The zero dynamics at an equilibrium: ``status`` one of ``"none"`` (r = N: no internal
    dynamics), ``"ok"``, ``"marginal"``, ``"fail"`` or ``"unresolved"`` (no equilibrium found);
    ``eigenvalues`` (complex), the equilibrium ``x_eq``, ``u_eq``, the held output ``y``, the
    ``scale`` (``|lambda|max``) the verdict used and a one-line ``message``."""

    status: str
    eigenvalues: tuple
    x_eq: tuple
    u_eq: float
    y: float
    scale: float
    message: str


@functools.lru_cache(maxsize=16)
def _numeric(chain) -> dict:
    """Numeric functions of ``(x, u, t, p)`` for the nominal model (w = 0)."""
    x, u, t, p = chain.x, chain.u, chain.t, chain.p
    args = (*x, u, t, *p)
    F0 = [e.xreplace({w: 0 for w in chain.w}) for e in chain.F]
    dfdx = [sympy.diff(chain.f, s) for s in x]
    dgdx = [sympy.diff(chain.g, s) for s in x]
    return {
        "phi": evaluator(args, chain.map),
        "dphi": evaluator(args, [e for row in chain.jacobian for e in row]),
        "F": evaluator(args, F0),
        "dFdx": evaluator(args, [sympy.diff(e, s) for e in F0 for s in x]),
        "dFdu": evaluator(args, [sympy.diff(e, u) for e in F0]),
        "fg": evaluator(args, [chain.f, chain.g, *dfdx, *dgdx]),
    }


def _closed_loop(num, chain, xv, t, pn):
    """``(residual, Jacobian, A_cl, dF/dx, u*)`` at ``xv`` for the target of the chain held at ``z*``."""
    n, r = len(chain.x), chain.r
    pt = lambda uv: (*xv, uv, t, *pn)  # noqa: E731
    fg = np.array(num["fg"](*pt(0.0)), dtype=float)
    f, g, df, dg = fg[0], fg[1], fg[2 : 2 + n], fg[2 + n :]
    ustar = -f / g
    du = -(df * g - f * dg) / (g * g)
    full = pt(ustar)
    A = np.array(num["dFdx"](*full), dtype=float).reshape(n, n)
    acl = A + np.outer(np.array(num["dFdu"](*full), dtype=float), du)
    dphi = np.array(num["dphi"](*full), dtype=float).reshape(r, n)
    res = np.concatenate([np.array(num["phi"](*full), dtype=float), np.array(num["F"](*full), dtype=float)])
    return res, np.vstack([dphi, acl]), acl, A, dphi, ustar


def _scales(chain, x0) -> np.ndarray:
    if chain.scale:
        return np.array(chain.scale, dtype=float)
    return np.array([max(abs(v), 1e-3) for v in x0], dtype=float)


def _equilibrium(chain, num, x0, y, t, pn):
    """Gauss-Newton in scaled coordinates; ``(x_e, converged)``."""
    r = chain.r
    target = np.zeros(r + len(chain.x))
    target[0] = y
    D = _scales(chain, x0)
    xv = np.array(x0, dtype=float)

    def merit(xv):
        res, J, *_ = _closed_loop(num, chain, xv, t, pn)
        rows = np.linalg.norm(J * D, axis=1)
        rows[rows == 0.0] = 1.0
        return res - target, J, rows

    for _ in range(MAX_ITER):
        e, J, rows = merit(xv)
        err = np.max(np.abs(e) / rows)
        if not np.isfinite(err):
            return xv, False
        if err <= 1e-13:
            return xv, True
        step = np.linalg.lstsq((J * D) / rows[:, None], -e / rows, rcond=1e-13)[0] * D
        lam = 1.0
        while lam > 1e-6:
            trial = xv + lam * step
            e2, _, rows2 = merit(trial)
            if np.all(np.isfinite(e2)) and np.max(np.abs(e2) / rows2) < err:
                break
            lam *= 0.5
        else:
            return xv, err <= 1e-9
        xv = trial
    e, _, rows = merit(xv)
    return xv, bool(np.max(np.abs(e) / rows) <= 1e-9)


def zero_dynamics(chain, pn, y: float, x0, t: float = 0.0) -> ZeroDynamics:
    """The zero dynamics of ``chain`` with nominal parameters ``pn`` and y held at ``y``, searched from ``x0``."""
    n, r = len(chain.x), chain.r
    if n == r:
        return ZeroDynamics("none", (), tuple(map(float, x0)), math.nan, float(y), 0.0, "r = N: no internal dynamics")
    num = _numeric(chain)
    pn = tuple(float(v) for v in pn)
    try:
        xe, ok = _equilibrium(chain, num, [float(v) for v in x0], float(y), t, pn)
    except (ZeroDivisionError, ValueError, OverflowError, np.linalg.LinAlgError):
        xe, ok = np.array(x0, dtype=float), False
    if not ok:
        msg = f"no equilibrium with y held at {y!r} found from x0 (Gauss-Newton did not converge)"
        return ZeroDynamics("unresolved", (), tuple(map(float, xe)), math.nan, float(y), 0.0, msg)
    _, _, acl, A, dphi, ue = _closed_loop(num, chain, xe, t, pn)
    D = _scales(chain, x0)
    acl_s = acl * D[None, :] / D[:, None]  # D^-1 A D: the same eigenvalues, balanced units
    _, _, vt = np.linalg.svd(dphi * D[None, :])
    K = vt[r:].T  # orthonormal basis of ker(dPhi D)
    lam = np.linalg.eigvals(K.T @ acl_s @ K)
    scale = max(np.max(np.abs(lam)), np.max(np.abs(np.linalg.eigvals(A))))
    status = _verdict(lam, scale)
    shown = ", ".join(_complex_text(v) for v in sorted(lam, key=lambda v: (v.real, v.imag)))
    what = {"fail": "FAIL: non-minimum phase (a zero in the right half plane; exact inversion makes the internal "
            "states diverge)", "marginal": "marginal: a zero at 0 (an integrator in the internal dynamics)",
            "ok": "ok: minimum phase"}[status]  # fmt: skip
    msg = f"zero dynamics ({n - r} internal state{'s' * (n - r > 1)}) at y = {y:g}: eigenvalues [{shown}]; {what}"
    return ZeroDynamics(
        status, tuple(complex(v) for v in lam), tuple(map(float, xe)), float(ue), float(y), float(scale), msg
    )


def _verdict(lam, scale) -> str:
    if scale == 0.0:
        return "marginal"
    if np.any(lam.real > TOL * scale):
        return "fail"
    if np.any(np.abs(lam) <= TOL * scale):
        return "marginal"
    return "ok"


def _complex_text(v) -> str:
    v = complex(v)
    return f"{v.real:.6g}" if v.imag == 0.0 else f"{v.real:.6g}{v.imag:+.6g}j"


def check_singular(chain, x0, pn, t: float = 0.0) -> None:
    """Refuse (ConfigError, one line) an ``x0`` where the chain form is singular: ``g(x0) = 0`` (nominal ``pn``).

    ``g`` is judged against its size at states near ``x0`` (10 % of each state's scale away):
    ``|g(x0)| <= 1e-12`` of that, or not finite, is singular (the maglev at zero current).
    """
    fn = cached_evaluator((*chain.x, chain.t, *chain.p), [chain.g])
    pn = [float(v) for v in pn]
    x0 = [float(v) for v in x0]
    g0 = _value(fn, (*x0, t, *pn))
    rng = np.random.default_rng(0)
    D = _scales(chain, x0)
    near = [_value(fn, (*(np.array(x0) + 0.1 * D * rng.uniform(-1, 1, len(x0))), t, *pn)) for _ in range(8)]
    size = max((abs(v) for v in near if math.isfinite(v)), default=0.0)
    if math.isfinite(g0) and abs(g0) > 1e-12 * size:
        return
    raise ConfigError(
        "plant.x0",
        x0,
        f"the chain form of {chain.file} is singular there: g = L_b x{chain.r} = {g0 + 0.0:.3g} (the input "
        f"{chain.input} does not act on x{chain.r}' at this state); start where g != 0",
    )


def _value(fn, pt) -> float:
    try:
        return float(fn(*pt)[0])
    except (ZeroDivisionError, ValueError, OverflowError):
        return math.nan
