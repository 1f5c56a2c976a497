"""A reference given as a table (``reference.table``): a CSV file of ``t, r`` and optionally ``r_d1..r_d<n>``.

The rule (docs/tracking.md, "A reference from a table"):

* a header row naming the columns, in any order: ``t`` and ``r`` required, ``r_d1`` .. ``r_d<n>`` (``r'`` ..
  ``r^(n)``, ``n`` the plant's order) optional; then one row of finite numbers per time;
* ``t`` strictly increasing, with ``t[0] <= 0`` and ``t[-1] >= sim.t_end``: the table covers the run (a run
  longer than its table is refused, not extrapolated);
* a derivative column the file leaves out is derived from the column one order below it (``r_d1`` from ``r``,
  ``r_d2`` from ``r_d1``, given or derived) by :func:`numpy.gradient` on the table's own times: second-order
  central differences inside, second-order one-sided differences at both ends (at least 3 rows);
* every column is then linearly interpolated at the samples ``t_k = k Ts`` (:func:`numpy.interp`): a sample
  that is a row's time takes that row's values exactly.

Element-wise IEEE arithmetic only (no BLAS, no libm), so the numbers are the same on every CPU.  A file is
read once per content (cached by its path, size and modification time).
"""

from __future__ import annotations

import csv
import os
import stat
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from .load import suggest

__all__ = ["KEY", "ReferenceTable", "column_names", "read_table"]

KEY = "reference.table"


def column_names(n: int) -> tuple:
    """``("r", "r_d1", ..., "r_d<n>")``: the reference and its ``n`` derivatives, in order."""
    return ("r",) + tuple(f"r_d{j}" for j in range(1, n + 1))


@dataclass(frozen=True, eq=False)
class ReferenceTable:
    """A read table: ``t`` (rows), ``values`` (rows x ``n + 1``: ``r..r^(n)``, derived where not given) and the
    columns the file gave (``given``)."""

    path: str
    given: tuple
    t: np.ndarray
    values: np.ndarray

    def at(self, times) -> np.ndarray:
        """``r..r^(n)`` at ``times`` (a 1-d array), linearly interpolated: ``(len(times), n + 1)``."""
        times = np.ascontiguousarray(times, dtype=np.float64)
        out = np.empty((times.size, self.values.shape[1]))
        for j in range(self.values.shape[1]):
            out[:, j] = np.interp(times, self.t, self.values[:, j])
        return out

    def samples(self, nsteps: int, dt: float) -> np.ndarray:
        """``r..r^(n)`` at every sample ``t_k = k dt`` of a run, ``(nsteps + 1, n + 1)`` (what the loop reads)."""
        return self.at(np.arange(nsteps + 1) * dt)


_CACHE: dict = {}


def read_table(path: object, n: int, t_end: float) -> ReferenceTable:
    """The table of ``reference.table`` (``path`` already relative to the current folder) for a plant of order
    ``n`` and a run of ``t_end`` seconds, checked by the rule above (one line naming the key otherwise)."""
    if not isinstance(path, str) or not path.strip():
        raise ConfigError(KEY, path, "must name a CSV file (relative to the scenario file)")
    try:
        st = os.stat(path)
    except OSError as exc:
        raise ConfigError(KEY, path, f"cannot be read ({exc.strerror}): give a CSV file of columns t, r") from None
    if not stat.S_ISREG(st.st_mode):  # a device (/dev/zero) or a pipe would be read for ever
        what = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file (a device or a pipe)"
        raise ConfigError(KEY, path, f"is {what}: give a CSV file of columns t, r")
    key = (os.path.realpath(path), st.st_size, st.st_mtime_ns, n)
    if key not in _CACHE:
        if len(_CACHE) > 16:
            _CACHE.clear()
        _CACHE[key] = _parse(path, n)
    table = _CACHE[key]
    if not (table.t[0] <= 0.0 and table.t[-1] >= t_end):
        raise ConfigError(
            KEY,
            path,
            f"covers t in [{table.t[0]:g}, {table.t[-1]:g}] s; the run needs [0, {t_end:g}] s (sim.t_end): "
            "a table is not extrapolated",
        )
    return table


def _parse(path: str, n: int) -> ReferenceTable:
    names = column_names(n)
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ConfigError(KEY, path, f"cannot be read as CSV ({exc})") from None
    if not rows:
        raise ConfigError(KEY, path, "is empty: a header row t, r (and r_d1..) and one row per time")
    header = [c.strip() for c in rows[0]]
    _check_header(path, header, names, n)
    data = np.empty((len(rows) - 1, len(header)))
    for i, row in enumerate(rows[1:]):
        if len(row) != len(header):
            raise ConfigError(KEY, path, f"row {i + 2} has {len(row)} values, the header {len(header)}")
        for j, cell in enumerate(row):
            try:
                data[i, j] = float(cell)
            except ValueError:
                raise ConfigError(KEY, path, f"row {i + 2}: {cell.strip()!r} is not a number") from None
    if not np.all(np.isfinite(data)):
        i = int(np.argwhere(~np.isfinite(data))[0, 0])
        raise ConfigError(KEY, path, f"row {i + 2} holds a value that is not finite")
    col = {name: data[:, j] for j, name in enumerate(header)}
    t = col["t"]
    if t.size < 3:
        raise ConfigError(KEY, path, f"has {t.size} rows: at least 3 (a derivative needs three points)")
    if np.any(np.diff(t) <= 0):
        i = int(np.argmax(np.diff(t) <= 0))
        raise ConfigError(
            KEY, path, f"t must be strictly increasing (row {i + 3}: {float(t[i + 1])!r} after {float(t[i])!r})"
        )
    values = np.empty((t.size, n + 1))
    for j, name in enumerate(names):
        values[:, j] = col[name] if name in col else np.gradient(values[:, j - 1], t, edge_order=2)
    t.setflags(write=False)
    values.setflags(write=False)
    given = tuple(name for name in names if name in col)
    return ReferenceTable(path, given, t, values)


def _check_header(path: str, header: list, names: tuple, n: int) -> None:
    allowed = ("t", *names)
    for c in header:
        if c not in allowed:
            more = f" (the plant's order n = {n} uses r..r_d{n})" if c.startswith("r_d") else suggest(c, allowed)
            raise ConfigError(KEY, path, f"has a column {c!r}: the columns are t, r and optionally r_d1..r_d{n}{more}")
    dup = [c for c in set(header) if header.count(c) > 1]
    if dup:
        raise ConfigError(KEY, path, f"names the column {dup[0]!r} twice")
    missing = [c for c in ("t", "r") if c not in header]
    if missing:
        raise ConfigError(KEY, path, f"has no column {missing[0]!r}: the header must name t and r")
