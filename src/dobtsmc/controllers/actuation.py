"""The actuator's one clamp and the PID's memory, in the kernel's restricted Python (translated to C with it).

The kernel (:mod:`dobtsmc.controllers.core`) passes the offsets of its layout, as it does to the observers:
``lim`` is ``P_ULIM`` (on, ``u_min``, ``u_max``, then ``P_USTEP``), ``last`` is ``S_ULAST`` (then
``S_USTART``), ``on`` is ``W_UON`` (then ``W_ULO``, ``W_UHI``), ``kp`` is ``P_PID`` (``K_p``, ``K_i Ts``, the
derivative filter's ``a``, ``b``), ``mem`` is ``S_PID`` (the integral term, the derivative term, the last error).
"""

from __future__ import annotations

from numba import njit

__all__ = ["clamp_input", "pid_memory"]


@njit(cache=True, forceinline=True)
def clamp_input(pc, lim, s, last, w, on, u, limits) -> float:
    """The one clamp of the input: ``u`` within ``plant.u_limit`` (``pc[lim:]``: on, ``u_min``, ``u_max``) and,
    with ``plant.u_rate_limit``, within ``pc[lim + 3] = u_rate_limit Ts`` of the last applied ``u`` (``s[last]``,
    from the second sample: ``s[last + 1] = 1``).  The range at this sample goes to ``w[on]`` (1: a limit
    applies), ``w[on + 1]``, ``w[on + 2]``: where the anti-windup of the law (the switching filter, the PID's
    integral) reads whether ``u`` sits at a limit.  Neither limit set: ``u`` passes unchanged.  ``limits``: the
    structure has a limit (the kernel's compile-time ``U_LIMITS``, ``Layout.limits``); without one the clamp is
    compiled out, ``w[on] = 0``."""
    if not limits:
        w[on] = 0.0
        return u
    flag = pc[lim]
    lo = pc[lim + 1]
    hi = pc[lim + 2]
    step = pc[lim + 3]
    if step > 0.0 and s[last + 1] == 1.0:
        down = s[last] - step
        up = s[last] + step
        if flag == 0.0 or down > lo:
            lo = down
        if flag == 0.0 or up < hi:
            hi = up
        flag = 1.0
    w[on] = flag
    w[on + 1] = lo
    w[on + 2] = hi
    if flag == 1.0:
        if u > hi:
            u = hi
        elif u < lo:
            u = lo
    return u


@njit(cache=True, forceinline=True)
def pid_memory(pc, kp, s, mem, w, on, wu, we, wd) -> None:
    """The PID's memory over one sample: the integral term ``I += K_i Ts e_1`` unless ``u`` (``w[wu]``) sits at
    an input limit and the step would push it further (conditional integration: no wind-up), the derivative
    term ``w[wd]`` and the error ``w[we]`` for the next difference."""
    inc = pc[kp + 1] * w[we]  # K_i Ts e_1: it moves u by -inc
    if not (w[on] == 1.0 and ((w[wu] >= w[on + 2] and inc < 0.0) or (w[wu] <= w[on + 1] and inc > 0.0))):
        s[mem] += inc
    s[mem + 1] = w[wd]
    s[mem + 2] = w[we]
