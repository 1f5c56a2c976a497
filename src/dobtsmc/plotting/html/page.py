"""One self-contained HTML page: Bokeh's script inlined, no request of any kind when opened.

The pieces every report uses: :func:`available` (is Bokeh installed), :func:`write_page`
(sections of HTML text and Bokeh models into one file, written atomically), :func:`deterministic`
(the same inputs write the same bytes: Bokeh's model and element ids from a seed, not a
process-wide counter and random UUIDs), and the small HTML helpers (:func:`esc`, :func:`table`,
:func:`details`, :func:`num`).
"""

from __future__ import annotations

import base64
import contextlib
import functools
import hashlib
import html
import itertools
import json
import math
import os
import threading

from collections.abc import Callable, Iterator

import numpy as np

from ..._io import atomic_write
from ..comparison import COLORS, LABELS

__all__ = [
    "MISSING",
    "HEX",
    "CSS",
    "FIRST_ID",
    "deterministic_ids",
    "deterministic",
    "available",
    "bokeh_script",
    "color",
    "label",
    "esc",
    "num",
    "table",
    "details",
    "b64",
    "data_script",
    "render",
    "guarded",
    "write_page",
]

MISSING = "report.html skipped: Bokeh is not installed (it is a dependency of dobtsmc: pip install bokeh)"
HEX = {"tab:green": "#2ca02c", "tab:blue": "#1f77b4", "tab:red": "#d62728"}
CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:1.2em 2em;color:#222;max-width:1500px}
h1{font-size:1.45em} h2{font-size:1.2em;margin-top:1.6em;border-bottom:1px solid #ddd}
table{border-collapse:collapse;font-size:13px;margin:.4em 0} td,th{border:1px solid #ccc;padding:2px 7px;
vertical-align:top} th{background:#f3f3f3;position:sticky;top:0} td.n{text-align:right;font-variant-numeric:
tabular-nums} tr.hide{display:none} details{margin:.4em 0} summary{cursor:pointer;color:#035}
pre{background:#f7f7f7;padding:.6em;overflow:auto;max-height:40em;font-size:12px}
.note{color:#555;font-size:13px} .ctl{margin-right:1.2em;font-weight:600} .bad{color:#b00}
.ok{color:#070} .nc{color:#777} label{cursor:pointer}
"""


_IDS_LOCK = threading.Lock()
FIRST_ID = 1000  # Bokeh's own first simple id (p1000)


@contextlib.contextmanager
def deterministic_ids(seed: str) -> "Iterator[None]":
    """Inside: Bokeh's model ids count from ``p1000`` again (not from wherever this process's earlier models
    left the counter) and its document and element ids are hashes of ``seed`` and a counter (not
    ``uuid4``), so the same models in the same order make the same page byte for byte."""
    import bokeh.embed.elements as elements
    import bokeh.embed.util as embed_util
    import bokeh.util.serialization as ser

    counter = itertools.count()

    def unique():
        h = hashlib.sha256(f"{seed}#{next(counter)}".encode()).hexdigest()
        return f"{h[:8]}-{h[8:12]}-{h[12:16]}-{h[16:20]}-{h[20:32]}"

    def css_safe():
        return "bk-" + unique()

    patched = [
        (embed_util, "make_globally_unique_id", unique),
        (embed_util, "make_globally_unique_css_safe_id", css_safe),
        (elements, "make_globally_unique_css_safe_id", css_safe),
        (ser, "make_globally_unique_id", unique),
    ]
    with _IDS_LOCK:
        saved = [(mod, name, getattr(mod, name)) for mod, name, _ in patched]
        with ser._simple_id_lock:
            before = ser._simple_id
            ser._simple_id = FIRST_ID - 1
        for mod, name, fn in patched:
            setattr(mod, name, fn)
        try:
            yield
        finally:
            for mod, name, fn in saved:
                setattr(mod, name, fn)
            with ser._simple_id_lock:  # models made later in this process keep ids of their own
                ser._simple_id = max(before, ser._simple_id)


def deterministic(write: "Callable | None" = None, *, seed: str = "") -> "Callable":
    """A report writer that makes its Bokeh models inside :func:`deterministic_ids` (seeded by its name, or
    by ``seed``: ``@deterministic(seed="write_run_report")``)."""
    if write is None:
        return functools.partial(deterministic, seed=seed)

    @functools.wraps(write)
    def wrapper(*args, **kw):
        with deterministic_ids(f"dobtsmc.{seed or write.__name__}"):
            return write(*args, **kw)

    return wrapper


def available() -> bool:
    """``True`` when Bokeh (the ``report`` extra) can be imported."""
    try:
        import bokeh  # noqa: F401
    except ImportError:
        return False
    return True


@functools.lru_cache(maxsize=1)
def bokeh_script() -> str:
    """BokehJS (the core bundle only: no widgets, tables or MathJax), as ``<script>`` elements."""
    from .frozen import kept_text

    return kept_text("bokehjs", _render_bokeh_js)


def _render_bokeh_js() -> str:
    from bokeh.resources import Resources

    return Resources(mode="inline", components=["bokeh"]).render_js()


def color(controller: str) -> str:
    """The controller's colour of the PNG figures, as hex."""
    return HEX.get(COLORS.get(controller, ""), "#444444")


def label(controller: str) -> str:
    return LABELS.get(controller, controller)


def esc(x) -> str:
    return html.escape(str(x), quote=True)


def num(v) -> str:
    """A number in 4 significant digits (``-`` for ``None``), anything else as text."""
    if v is None:
        return "-"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else f"{float(v):.4g}"
    if isinstance(v, (list, tuple)) and all(isinstance(x, (int, float)) or x is None for x in v):
        return "[" + ", ".join(num(x) for x in v) + "]"
    return str(v)


def _cell(v) -> str:
    if isinstance(v, tuple) and len(v) == 2 and v[0] == "html":
        return f"<td>{v[1]}</td>"
    numeric = isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)
    return f'<td class="n">{esc(num(v))}</td>' if numeric else f"<td>{esc(num(v))}</td>"


def table(head, rows, *, row_attrs=None, table_id: str = "") -> str:
    """An HTML table; a cell ``("html", text)`` is inserted as is, anything else escaped (numbers right-aligned)."""
    ident = f' id="{esc(table_id)}"' if table_id else ""
    out = [f"<table{ident}><thead><tr>" + "".join(f"<th>{esc(h)}</th>" for h in head) + "</tr></thead><tbody>"]
    for i, r in enumerate(rows):
        attrs = row_attrs[i] if row_attrs else ""
        out.append(f"<tr{attrs}>" + "".join(_cell(v) for v in r) + "</tr>")
    return "".join(out) + "</tbody></table>"


def details(summary: str, inner: str, *, open_: bool = False) -> str:
    """A collapsible block (``summary`` is escaped, ``inner`` is HTML)."""
    return f"<details{' open' if open_ else ''}><summary>{esc(summary)}</summary>{inner}</details>"


def b64(values) -> str:
    """``float32`` values as base64 (the compact form the browser decodes into a Float32Array)."""
    return base64.b64encode(np.ascontiguousarray(values, dtype="<f4").tobytes()).decode("ascii")


def data_script(element_id: str, data) -> str:
    """``data`` as JSON in a non-executed ``<script type="application/json">`` (``</`` escaped)."""
    text = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    return f'<script type="application/json" id="{esc(element_id)}">{text}</script>'


def render(title: str, parts: list, *, head_js: str = "", script: str = "") -> str:
    """The page: ``parts`` are HTML strings or Bokeh models (placed where they are listed); ``script``: the
    Bokeh script of parts already serialised (their divs among ``parts``), if there are no models."""
    models = [p for p in parts if not isinstance(p, str)]
    if models:
        from bokeh.document import Document
        from bokeh.embed import components
    if models and all(m.document is None for m in models):
        # every root added under one freeze: Bokeh recomputes the document's models once, not after each root
        # (components() adding them one by one costs the square of the roots: 19 plots, half the report)
        doc = Document()
        with doc.models.freeze():
            for m in models:
                doc.add_root(m)
    script, divs = components(models) if models else (script, [])
    divs = iter(divs)
    body = "\n".join(p if isinstance(p, str) else next(divs) for p in parts)
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f'<meta name="viewport" content="width=device-width, initial-scale=1"><title>{esc(title)}</title>'
        f"<style>{CSS}</style>{bokeh_script()}"
        f"{head_js}</head><body>\n{body}\n{script}\n</body></html>\n"
    )


def guarded(write, log, *args, **kw) -> "int | None":
    """``write(*args, **kw)`` (a report writer; returns its size) if Bokeh is installed, else ``log`` is told
    :data:`MISSING` once.  A failure of the report is told in one line, not raised: the command's results
    are written by then and must not be lost for their report.  ``log=None``: :func:`warnings.warn`."""
    import warnings

    say = log if log is not None else (lambda msg: warnings.warn(f"dobtsmc: {msg}", stacklevel=3))
    if not available():
        say(MISSING)
        return None
    try:
        return write(*args, **kw)
    except Exception as exc:  # noqa: BLE001 - told, see above
        say(f"report.html not written: {type(exc).__name__}: {exc}")
        return None


def write_page(path: str, title: str, parts: list, *, head_js: str = "", script: str = "") -> int:
    """Write the page to ``path`` atomically (UTF-8); returns its size in bytes (``script``: :func:`render`)."""
    text = render(title, parts, head_js=head_js, script=script).encode("utf-8")

    def write(tmp):
        with open(tmp, "wb") as fh:
            fh.write(text)

    atomic_write(path, write)
    return os.path.getsize(path)
