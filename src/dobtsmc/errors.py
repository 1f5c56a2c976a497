"""Exceptions raised by dobtsmc.  The CLI maps :class:`ConfigError` to exit code 2."""

__all__ = ["MAX_SHOWN", "shown", "ConfigError", "SimulationDiverged"]

MAX_SHOWN = 200  # characters of a value quoted in a message


def shown(value: object, limit: int = MAX_SHOWN) -> str:
    """``repr(value)``, cut to about ``limit`` characters (a 1 MB value is not echoed whole)."""
    try:
        text = repr(value)
    except RecursionError:  # a table or array nested thousands deep
        return f"<a {type(value).__name__} nested too deeply to show>"
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(text)} characters)"


class ConfigError(ValueError):
    """A scenario, study or argument value that is not allowed.

    The message names the key, the value (at most about 200 characters of it) and what
    is allowed.
    """

    def __init__(self, key, value, allowed):
        self.key, self.value, self.allowed = key, value, allowed
        key_text = str(key) if len(str(key)) <= MAX_SHOWN else shown(str(key))
        allowed_text = str(allowed)
        if len(allowed_text) > 4 * MAX_SHOWN:
            allowed_text = allowed_text[: 4 * MAX_SHOWN] + "..."
        super().__init__(f"{key_text} = {shown(value)}: {allowed_text}".replace("\n", " "))


class SimulationDiverged(RuntimeError):
    """A run diverged; says when and in which signal.

    Without ``bound`` the signal became NaN or infinite; with it, the signal's finite
    ``value`` left its divergence bound (docs/engine.md, "Divergence").
    """

    def __init__(self, controller, t, signal, *, value=None, bound=None):
        self.controller, self.t, self.signal = controller, t, signal
        self.value, self.bound = value, bound
        what = f"non-finite {signal}" if bound is None else f"{signal} = {value:.6g}, beyond its bound +-{bound:.3g}"
        super().__init__(f"{controller}: simulation diverged at t = {t:.6g} s ({what})")

    @property
    def reason(self) -> str:
        """The message without the controller's name in front: a run's ``status_reason`` (its controller is the
        record's, and the command line's line names it once)."""
        text = str(self)
        head = f"{self.controller}: "
        return text[len(head) :] if text.startswith(head) else text


class SimulationSingular(SimulationDiverged):
    """A run of a physical plant reached a state where its chain form is singular (``g = L_b x_n = 0``: the input no
    longer acts on ``x_n'``, as a maglev at zero current): that controller's run stops there.

    A kind of :class:`SimulationDiverged` (a run that did not finish: a sweep records it as failed with its
    reason); the CLI's exit code is 5.
    """

    def __init__(self, controller, t, signal="g = 0"):
        RuntimeError.__init__(
            self,
            f"{controller}: the chain form became singular at t = {t:.6g} s ({signal}: the input no longer acts on "
            "the chain's last state, the control law u = g^-1 (...) is undefined there)",
        )
        self.controller, self.t, self.signal = controller, t, signal
        self.value, self.bound = None, None
