"""How much memory a run takes, and what bounds a new allocation: a run that would not fit is refused
before anything is allocated (``sim.record_every``'s rule)."""

from __future__ import annotations

import math
import os

import numpy as np

from ..controllers.signals import record_signals
from ..controllers.spec import CONTROLLERS
from ..errors import ConfigError

__all__ = ["available_memory", "memory_limits", "run_bytes", "check_memory"]


def available_memory() -> "int | None":
    """Bytes a new allocation may take: the least of :func:`memory_limits`, or ``None`` if none is known."""
    limits = memory_limits()
    return min(limits.values()) if limits else None


def memory_limits() -> dict:
    """What bounds a new allocation, in bytes, by what sets it.

    The machine's ``MemAvailable``; the address-space limit (``ulimit -v``, ``RLIMIT_AS``)
    less what the process already maps; a control group's ``memory.max`` (v2) or
    ``memory.limit_in_bytes`` (v1) less its current use.
    """
    limits = {}
    meminfo = _read_fields("/proc/meminfo")
    if "MemAvailable" in meminfo:
        limits["the machine's available memory"] = meminfo["MemAvailable"] * 1024
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
        if soft != resource.RLIM_INFINITY:
            mapped = _read_fields("/proc/self/status").get("VmSize", 0) * 1024
            limits["the address-space limit (ulimit -v)"] = max(0, soft - mapped)
    except (ImportError, OSError, ValueError):
        pass
    for limit, used in _cgroup_files():
        try:
            with open(limit) as fh:
                cap = fh.read().strip()
            with open(used) as fh:
                now = int(fh.read().strip())
        except (OSError, ValueError):
            continue
        if cap.isdigit() and int(cap) < 2**60:  # "max" or a huge number: no limit
            limits["the container's memory limit (cgroup)"] = max(0, int(cap) - now)
            break
    return limits


def _read_fields(path):
    """``{name: first number}`` of a ``Name: value ...`` file such as /proc/meminfo ({} if unreadable)."""
    out = {}
    try:
        with open(path) as fh:
            for line in fh:
                name, _, rest = line.partition(":")
                parts = rest.split()
                if parts and parts[0].isdigit():
                    out[name.strip()] = int(parts[0])
    except OSError:
        pass
    return out


def _cgroup_files():
    """``(limit, usage)`` file pairs of this process's memory control group (v2, then v1)."""
    rel = ""
    try:
        with open("/proc/self/cgroup") as fh:
            for line in fh:
                fields = line.strip().split(":", 2)
                if len(fields) == 3 and fields[0] == "0":
                    rel = fields[2].lstrip("/")
    except OSError:
        pass
    roots = [os.path.join("/sys/fs/cgroup", rel), "/sys/fs/cgroup"]
    pairs = [(os.path.join(r, "memory.max"), os.path.join(r, "memory.current")) for r in roots]
    v1 = "/sys/fs/cgroup/memory"
    return pairs + [(os.path.join(v1, "memory.limit_in_bytes"), os.path.join(v1, "memory.usage_in_bytes"))]


def run_bytes(scenario) -> tuple:
    """Estimated bytes one run allocates: the record of the widest controller and the noise array."""

    sim = scenario.sections.sim
    rows = scenario.nsteps // sim.record_every + 1
    cols = max(len(record_signals(scenario.plant, scenario.spec(c))) for c in CONTROLLERS)
    noise = (scenario.nsteps + 1) * scenario.plant.nphys * 8 if np.any(scenario.noise_std > 0) else 0
    delayed = (sim.delay + 1) * 8  # the loop's buffer of delayed controls
    return rows * cols * 8 + noise + delayed, rows, cols


def check_memory(scenario, runs: int = 1) -> None:
    """Refuse, before anything is allocated, a run whose record exceeds the memory available.

    ``runs``: how many results are held at once (``dobtsmc simulate`` holds one per controller).
    """
    need, rows, cols = run_bytes(scenario)
    have = available_memory()
    if have is None or need * runs <= have:
        return
    sim = scenario.sections.sim
    every = sim.record_every
    factor = max(2, math.ceil(need * runs / (0.5 * max(have, 1))))
    held = f" x {runs} results held" if runs > 1 else ""
    what = next((k for k, v in memory_limits().items() if v == have), "the memory available")
    raise ConfigError(
        "sim.t_end",
        _given_t_end(scenario),
        f"with sim.dt = {scenario.dt:g} records {rows} samples x {cols} "
        f"signals = {need / 2**30:.3g} GiB{held}; {what} leaves {have / 2**30:.3g} GiB: "
        f"set sim.record_every = {every * factor} (or more) or a shorter sim.t_end",
    )


def _given_t_end(scenario) -> object:
    """``sim.t_end`` as the scenario gives it (the message quotes the value as written)."""
    return scenario.data["sim"]["t_end"]
