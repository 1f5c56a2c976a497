"""One simulation result: named signals over time (like python-control's TimeResponseData)."""

from __future__ import annotations

import csv
import json

from typing import TYPE_CHECKING

import numpy as np

from .._io import atomic_write

__all__ = ["SimulationResult"]

if TYPE_CHECKING:
    from ..scenario import Sections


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
        The resolved scenario that produced it (typed: :attr:`sections`).

    Examples
    --------
    >>> from dobtsmc import load_scenario, simulate
    >>> res = simulate(load_scenario("numerical", ["sim.t_end=1"]), "tsmc")
    >>> res["x1"].shape == res.t.shape
    True
    """

    def __init__(self, data, names, controller, scenario, meta=None, *, sections=None):
        self.data = data
        self.names = tuple(names)
        self.controller = controller
        self.scenario = scenario
        self.meta = dict(meta or {})
        self._index = {n: i + 1 for i, n in enumerate(self.names)}
        if sections is not None:  # the typed sections of ``scenario`` (the run's own: not resolved again)
            self._sections, self._sections_for = sections, scenario

    @property
    def t(self) -> np.ndarray:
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

    @property
    def units(self) -> dict:
        """CF-style unit of each signal (``{"t": "s", "x1": "m", ...}``; ``"1"`` = dimensionless)."""
        key = (id(self.scenario), self.controller, self.names)  # resolving the scenario costs ~6 ms: once
        if getattr(self, "_units_for", None) != key:
            from ..controllers.signals import signal_units
            from ..scenario import load_scenario

            sc = load_scenario(self.scenario)  # the units follow from the plant and the controller's spec
            units = signal_units(sc.plant, sc.spec(self.controller))
            self._units = {"t": "s", **{name: units.get(name, "1") for name in self.names}}
            self._units_for = key
        return dict(self._units)

    @property
    def labels(self) -> dict:
        """Display name of each signal (``plant.state_names``: ``{"x1": "angle", ...}``)."""
        from ..plants.registry import signal_labels
        from ..scenario import plant_of

        return signal_labels(plant_of(self.scenario), self.names)

    @property
    def sections(self) -> "Sections":
        """The typed sections of the scenario that produced the result (:class:`dobtsmc.scenario.Sections`:
        ``result.sections.metrics.settle_band``, ``result.sections.reference.steps``, ...)."""
        if getattr(self, "_sections_for", None) is not self.scenario:
            from ..scenario import read_sections

            self._sections = read_sections(self.scenario)
            self._sections_for = self.scenario
        return self._sections

    def equals(self, other: object) -> bool:
        """Same signals (bit for bit), names, controller, scenario and meta."""
        return (
            isinstance(other, SimulationResult)
            and self.names == other.names
            and self.controller == other.controller
            and self.scenario == other.scenario
            and self.meta == other.meta
            and self.data.shape == other.data.shape
            and bool(np.array_equal(self.data, other.data, equal_nan=True))
        )

    def _attrs(self):
        return {
            "controller": self.controller,
            "scenario": self.scenario.get("name", ""),
            "scenario_json": json.dumps(self.scenario),
            "meta_json": json.dumps(self.meta),
        }

    @classmethod
    def _from_attrs(cls, data, names, attrs):
        def text(v):
            return v.decode() if isinstance(v, bytes) else str(v)

        scenario = json.loads(text(attrs.get("scenario_json", "{}")))
        meta = json.loads(text(attrs.get("meta_json", "{}")))
        return cls(data, names, text(attrs.get("controller", "")), scenario, meta)

    def to_parquet(self, path: str) -> None:
        """Write a Parquet file (atomically): one float64 column per signal, ``t`` first.

        zstd with byte-stream-split encoding: about 13 MB for 200 001 rows x 15 signals
        (the same run as CSV: 50 MB).  Units are field metadata; the scenario and meta are
        file metadata, so :meth:`from_parquet` gives back an equal result.
        """
        import pyarrow as pa
        import pyarrow.parquet as pq

        cols = ("t",) + self.names
        units, labels = self.units, self.labels
        fields = [
            pa.field(c, pa.float64(), metadata={"units": units.get(c, "1"), "name": labels.get(c, c)}) for c in cols
        ]
        meta = {k: v.encode() for k, v in self._attrs().items()}
        schema = pa.schema(fields, metadata=meta)
        columns = np.ascontiguousarray(self.data.T)  # one transposing copy (a strided copy per column: 2-3x the time)
        table = pa.table(list(columns), schema=schema)
        atomic_write(
            path,
            lambda tmp: pq.write_table(
                table, tmp, compression="zstd", use_dictionary=False, use_byte_stream_split=True
            ),
        )

    @classmethod
    def from_parquet(cls, path: str) -> "SimulationResult":
        """Read a Parquet file written by :meth:`to_parquet` (equal to the original)."""
        import pyarrow.parquet as pq

        table = pq.read_table(path)
        names = table.column_names
        if not names or names[0] != "t":
            raise ValueError(f"{path}: not a dobtsmc result (first column is not t)")
        data = np.empty((table.num_rows, len(names)))
        for i in range(len(names)):
            data[:, i] = table.column(i).to_numpy()
        attrs = {k.decode(): v.decode() for k, v in (table.schema.metadata or {}).items()}
        return cls._from_attrs(data, names[1:], attrs)

    def to_csv(self, path) -> None:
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

    def to_netcdf(self, path: str) -> None:
        """Write a NetCDF4 file (via h5netcdf): one variable per signal over dimension ``time``.

        Every variable carries a CF ``units`` attribute (``"1"``: dimensionless); the
        global attributes hold the controller, the scenario (as JSON) and meta, so
        :meth:`from_netcdf` gives back an equal result.
        """
        import h5netcdf

        units = self.units

        def write(tmp):
            with h5netcdf.File(tmp, "w") as f:
                f.dimensions = {"time": self.data.shape[0]}
                for k, v in self._attrs().items():
                    f.attrs[k] = v
                f.attrs["signals"] = ",".join(self.names)
                v = f.create_variable("time", ("time",), float, data=self.t)
                v.attrs["units"] = "s"
                v.attrs["standard_name"] = "time"
                for n in self.names:
                    var = f.create_variable(n, ("time",), float, data=self[n])
                    var.attrs["units"] = units.get(n, "1")

        atomic_write(path, write)

    @classmethod
    def from_netcdf(cls, path: str) -> "SimulationResult":
        """Read a NetCDF file written by :meth:`to_netcdf` (equal to the original)."""
        import h5netcdf

        with h5netcdf.File(path, "r") as f:
            attrs = dict(f.attrs)
            sig = attrs.get("signals", "")
            sig = sig.decode() if isinstance(sig, bytes) else str(sig)
            names = [n for n in sig.split(",") if n] if sig else [n for n in f.variables if n != "time"]
            data = np.empty((f.dimensions["time"].size, 1 + len(names)))
            data[:, 0] = f.variables["time"][...]
            for i, n in enumerate(names):
                data[:, i + 1] = f.variables[n][...]
        return cls._from_attrs(data, names, attrs)
