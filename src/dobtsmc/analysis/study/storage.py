"""Storage and resume: the result table's schema, Parquet part files and ``study.toml`` (which
a ``--resume`` checks the study against).  The folder itself (which one may be used, its
manifest, its ``.lock``) follows :mod:`dobtsmc.outdir`."""

from __future__ import annotations

from typing import TYPE_CHECKING
import os
import re
import tomllib

import numpy as np

from ... import validate as v
from ..._io import atomic_write, atomic_write_text
from ...errors import ConfigError
from .loading import load_study
from .model import Study

__all__ = ["table_schema", "write_parquet", "read_parts", "combine", "has_parts", "prepare_folder"]

if TYPE_CHECKING:
    import pyarrow


def table_schema(study: Study) -> "pyarrow.Schema":
    """The pyarrow schema of the result table."""
    import pyarrow as pa

    fields = [pa.field("run", pa.int64()), pa.field("controller", pa.string())]
    for ax in study.grid:
        fields.append(pa.field(ax.label, _grid_type(ax.values)))
    for ax in study.random:
        fields.append(pa.field(ax.label, pa.int64() if ax.integer else pa.float64()))
    fields += [pa.field(n, pa.float64()) for n in study.plant_param_names]
    fields += [pa.field(m, pa.float64()) for m in study.metric_columns]
    fields += [pa.field("status", pa.string()), pa.field("reason", pa.string())]
    return pa.schema(fields)


def _grid_type(values):
    import pyarrow as pa

    if all(isinstance(x, bool) for x in values):
        return pa.bool_()
    if all(isinstance(x, int) and not isinstance(x, bool) for x in values):
        return pa.int64()
    if all(v.is_num(x) for x in values):
        return pa.float64()
    return pa.string()  # strings, and lists as JSON text


def write_parquet(table, path: str) -> None:
    """Write ``table`` to ``path`` atomically."""
    import pyarrow.parquet as pq

    atomic_write(path, lambda tmp: pq.write_table(table, tmp), suffix=".tmp")


_UNFINISHED = re.compile(r"^\.[a-z0-9_]{8}\.tmp$")  # write_parquet's temporary: mkstemp(prefix=".", suffix=".tmp")


def read_parts(parts_dir: str, schema) -> list:
    """The finished part tables of ``parts_dir`` (unfinished temporaries are removed)."""
    import pyarrow.parquet as pq

    tables = []
    if not os.path.isdir(parts_dir):
        return tables
    for name in sorted(os.listdir(parts_dir)):
        path = os.path.join(parts_dir, name)
        if _UNFINISHED.match(name) and os.path.isfile(path):  # write_parquet's unfinished temporary (killed sweep)
            os.unlink(path)
            continue
        if not name.endswith(".parquet"):
            continue
        try:
            t = pq.read_table(path)
        except (OSError, ValueError) as exc:  # pyarrow.ArrowInvalid is a ValueError
            raise ConfigError(
                "--resume",
                path,
                f"is not a readable Parquet part ({str(exc)[:120]}); delete it "
                "and --resume again to recompute its runs",
            ) from None
        if not t.schema.equals(schema):
            raise ConfigError(
                "--resume", path, "was written with other columns than this study gives; use another --out"
            )
        tables.append(t)
    return tables


def combine(tables: list, schema, controllers, warn=None) -> "pyarrow.Table":
    """One table of all parts, sorted by run and controller; duplicate rows are dropped
    (and reported through ``warn(message)`` if given)."""
    import pyarrow as pa

    if not tables:
        return schema.empty_table()
    t = pa.concat_tables(tables)
    run = t.column("run").to_numpy()
    corder = {c: i for i, c in enumerate(controllers)}
    ctl = np.array([corder.get(c, len(corder)) for c in t.column("controller").to_pylist()])
    order = np.lexsort((ctl, run))
    t = t.take(pa.array(order))
    run, ctl = run[order], ctl[order]
    dup = np.zeros(len(run), bool)
    dup[1:] = (run[1:] == run[:-1]) & (ctl[1:] == ctl[:-1])
    if dup.any():
        if warn is not None:
            warn(f"{int(dup.sum())} duplicate rows in the part files (dropped)")
        t = t.filter(pa.array(~dup))
    return t


def has_parts(parts_dir: str) -> bool:
    """``parts_dir`` holds at least one finished part file."""
    return os.path.isdir(parts_dir) and any(n.endswith(".parquet") for n in os.listdir(parts_dir))


def _saved_study(study_path):
    """The study recorded in ``out/study.toml`` (one line if it is corrupt)."""
    try:
        with open(study_path, "rb") as fh:
            raw = tomllib.loads(fh.read().decode())
        return load_study(raw).prepared()
    except (
        tomllib.TOMLDecodeError,
        UnicodeDecodeError,
        ConfigError,
        KeyError,
        TypeError,
        ValueError,
        RecursionError,
    ) as exc:
        raise ConfigError(
            "--resume",
            study_path,
            f"is not a readable study ({str(exc)[:150]}); it records "
            "the sweep of this folder: restore it, or start over in "
            "another --out",
        ) from None


def prepare_folder(study: Study, out: str, resume: bool, text: str) -> tuple:
    """Check ``out`` (already opened by :func:`dobtsmc.outdir.open_store`) against the study; write study.toml.

    Returns ``(parts_dir, finished part tables)``.
    """
    parts_dir = os.path.join(out, "parts")
    study_path = os.path.join(out, "study.toml")
    existing = os.path.isfile(study_path)
    parts = has_parts(parts_dir)
    if parts and not existing:
        raise ConfigError("--resume", out, "has parts/ but no study.toml to check them against; use another --out")
    if existing:
        saved = _saved_study(study_path)
        if saved != study:
            diff = [k for k, x in study.to_dict().items() if saved.to_dict().get(k) != x]
            raise ConfigError(
                "--resume",
                out,
                f"out/study.toml holds a different study (differs in: "
                f"{', '.join(diff)}); resume with the same study or use another --out",
            )
    else:
        atomic_write_text(study_path, text)
    os.makedirs(parts_dir, exist_ok=True)
    return parts_dir, (read_parts(parts_dir, table_schema(study)) if resume else [])
