"""Exceptions raised by dobtsmc.  The CLI maps :class:`ConfigError` to exit code 2."""


class ConfigError(ValueError):
    """A scenario, study or argument value that is not allowed.

    The message names the key, the value and what is allowed.
    """

    def __init__(self, key, value, allowed):
        self.key, self.value, self.allowed = key, value, allowed
        super().__init__(f"{key} = {value!r}: {allowed}")


class SimulationDiverged(RuntimeError):
    """A run produced a non-finite value; says when and in which signal."""

    def __init__(self, controller, t, signal):
        self.controller, self.t, self.signal = controller, t, signal
        super().__init__(f"{controller}: simulation diverged at t = {t:.6g} s (non-finite {signal})")
