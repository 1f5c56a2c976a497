"""One simulation result: named signals over time (like python-control's TimeResponseData)."""
from __future__ import annotations

import csv

import numpy as np

from .._io import atomic_write


class SimulationResult:
    """Named signals of one closed-loop run.

    Attributes
    ----------
    t : ndarray
        Sample times (s).
    names : tuple of str
        Signal names, the columns of :attr:`data` after ``t``.
    data : ndarray, shape (len(t), 1 + len(names))
        Column 0 is ``t``.
    controller : str
    scenario : dict
        The resolved scenario that produced it.

    Examples
    --------
    >>> from dobtsmc import load_scenario, simulate
    >>> res = simulate(load_scenario("numerical", ["sim.t_end=1"]), "tsmc")
    >>> res["x1"].shape == res.t.shape
    True
    """

    def __init__(self, data, names, controller, scenario, meta=None):
        self.data = data
        self.names = tuple(names)
        self.controller = controller
        self.scenario = scenario
        self.meta = dict(meta or {})
        self._index = {n: i + 1 for i, n in enumerate(self.names)}

    @property
    def t(self):
        return self.data[:, 0]

    def __getitem__(self, name):
        if name == "t":
            return self.t
        try:
            return self.data[:, self._index[name]]
        except KeyError:
            raise KeyError(f"no signal {name!r}; signals: {', '.join(self.names)}") from None

    def __contains__(self, name):
        return name == "t" or name in self._index

    def signals(self):
        """Dict of every signal (views)."""
        return {n: self[n] for n in ("t",) + self.names}

    def to_csv(self, path):
        """Write a CSV with a header of signal names (atomically; shortest round-trip floats).

        Uses polars' multi-threaded writer: about 0.2 s for 200 001 rows x 15 signals.
        """
        import polars as pl

        cols = ["t"] + list(self.names)
        frame = pl.DataFrame(self.data, schema=cols, orient="row")
        atomic_write(path, frame.write_csv)

    @classmethod
    def from_csv(cls, path, controller="", scenario=None):
        """Read a CSV written by :meth:`to_csv`."""
        with open(path) as fh:
            names = next(csv.reader(fh))
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        return cls(data, names[1:], controller, scenario or {})

    def to_netcdf(self, path):
        """Write a NetCDF4 file (via h5netcdf): one variable per signal over dimension ``time``."""
        import h5netcdf

        def write(tmp):
            with h5netcdf.File(tmp, "w") as f:
                f.dimensions = {"time": self.data.shape[0]}
                f.attrs["controller"] = self.controller
                f.attrs["scenario"] = self.scenario.get("name", "")
                v = f.create_variable("time", ("time",), float, data=self.t)
                v.attrs["units"] = "s"
                for n in self.names:
                    f.create_variable(n, ("time",), float, data=self[n])
        atomic_write(path, write)

