"""The Bokeh part of a report page, kept in the cache by what makes it: a page of a known shape without Bokeh.

Importing Bokeh and building and serialising a report's figures cost a new ``dobtsmc simulate`` process
about a second and a half; what they make depends on the page's structure (its figures, tools, ranges and
JS callbacks) and on a few small arrays of data (each source's first and last samples).
:func:`components_of` builds the document once with stand-in arrays (unique values of the real arrays'
dtype and shape), serialises it, keeps that text in the cache under a hash of everything else that went
into it (the caller's spec, the Bokeh version and compression level, the report modules' sources) and puts
the real arrays in where the stand-ins are (Bokeh's own encoding of an array's bytes: gzip with mtime 1,
base64).  A page of the same structure is then that text with its own arrays: no Bokeh model is made.
The bytes are those of a direct build either way (tests/plotting/test_report_html.py).
:func:`kept_text` keeps BokehJS (the inlined script) by the Bokeh version the same way.
"""

from __future__ import annotations

import base64
import gzip
import hashlib
import json
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..._io import atomic_write

__all__ = ["SOURCES", "bokeh_b64", "stand_ins", "kept_text", "components_of"]

# the modules whose code makes a report's Bokeh document (a change of any of them is another key)
SOURCES = ("frozen.py", "page.py", "run.py", "lodjs.py", "lod.py", "../comparison.py")
_HERE = Path(__file__).resolve().parent
_LEVEL = 2  # Bokeh's default compression level (settings.compression_level, BOKEH_COMPRESSION_LEVEL unset)


def _folder() -> str:
    from ...controllers.kernel import cache_dir

    return os.path.join(cache_dir(), "report")


def _bokeh_version() -> str:
    import bokeh

    return str(bokeh.__version__)


def _key(*parts) -> str:
    h = hashlib.sha256()
    for name in SOURCES:
        h.update((_HERE / name).read_bytes())
    h.update(json.dumps([_bokeh_version(), *parts], sort_keys=True).encode())
    return h.hexdigest()[:32]


def bokeh_b64(a: np.ndarray) -> str:
    """An array's bytes as Bokeh's serialiser writes them in a standalone document."""
    return base64.b64encode(gzip.compress(np.ascontiguousarray(a).tobytes(), mtime=1, compresslevel=_LEVEL)).decode()


def stand_ins(arrays: list) -> list:
    """One array per array, of its dtype and shape, with values no data has (each array's own)."""
    out, k = [], 0
    for a in arrays:
        n = int(np.size(a))
        out.append((7.25e37 * (1.0 + (k + np.arange(n) + 1) * 2.0**-20)).astype(a.dtype).reshape(np.shape(a)))
        k += n
    return out


def _cachable(arrays: list) -> bool:
    return "BOKEH_COMPRESSION_LEVEL" not in os.environ and all(
        isinstance(a, np.ndarray) and a.dtype in (np.float64, np.float32) and a.dtype.isnative for a in arrays
    )


def kept_text(name: str, make: "Callable[[], str]") -> str:
    """``make()``, kept in the cache by the Bokeh version and the report sources (e.g. BokehJS)."""
    path = os.path.join(_folder(), f"{name}-{_key(name)}.txt")
    try:
        with open(path, encoding="utf-8") as fh:
            return fh.read()
    except OSError:
        pass
    text = make()
    _keep(path, text)
    return text


def _keep(path: str, text: str) -> None:
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        data = text.encode("utf-8")

        def write(tmp):
            with open(tmp, "wb") as fh:
                fh.write(data)

        atomic_write(path, write)
    except OSError:  # a read-only cache: the page is written all the same
        pass


def components_of(spec, arrays: list, build: "Callable[[list], tuple]") -> tuple:
    """``(script, divs)`` of :func:`bokeh.embed.components` for a document ``build(arrays)`` makes.

    ``spec``: JSON data holding everything besides ``arrays`` that ``build`` reads (its key in the cache).
    ``build`` must put each array into the document as it is (a ColumnDataSource column)."""
    if not _cachable(arrays):
        return build(arrays)
    shapes = [[a.dtype.str, list(a.shape)] for a in arrays]
    path = os.path.join(_folder(), f"components-{_key(spec, shapes)}.json")
    try:
        with open(path, encoding="utf-8") as fh:
            kept = json.load(fh)
    except (OSError, ValueError):
        kept = None
    if kept is None:
        fake = stand_ins(arrays)
        script, divs = build(fake)
        marks = [bokeh_b64(a) for a in fake]
        if not all(m in script for m in marks):  # not the encoding assumed here: the direct build, not kept
            return build(arrays)
        kept = {"script": script, "divs": list(divs), "marks": marks}
        _keep(path, json.dumps(kept))
    script = kept["script"]
    for mark, a in zip(kept["marks"], arrays):
        script = script.replace(mark, bokeh_b64(a))
    return script, list(kept["divs"])
