"""The key tables of docs/scenarios.md, written from the rows (:mod:`dobtsmc.scenario.rows`).

tests/controllers/test_schema.py fails when the file's block differs from :func:`key_tables`; after adding or
changing a row, rewrite it with ``python -c "from dobtsmc.scenario.docs import write_docs;
write_docs('docs/scenarios.md')"``.
"""

from __future__ import annotations

import re

from .rows import ABSENT, PATTERNS, REQUIRED, ROWS, SECTIONS, Derived

__all__ = ["BEGIN", "END", "toml_text", "key_tables", "replace_block", "write_docs"]

BEGIN, END = "<!-- keys: begin -->", "<!-- keys: end -->"
_TITLES = {
    "": "Top level",
    "plant": "`[plant]`",
    "disturbance": "`[disturbance]`",
    "reference": "`[reference]` (absent: regulation, r = 0)",
    "noise": "`[noise]`",
    "sim": "`[sim]`",
    "controller": "`[controller]` (the controller's rows: controllers/params.py)",
    "observer": "`[observer]` (controllers/params.py)",
    "sensors": "`[sensors]` (controllers/params.py)",
    "metrics": "`[metrics]`",
}


def toml_text(x) -> str:
    """A value as TOML text (``true``, ``"remark3"``, ``[5.0, 5.0]``)."""
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, str):
        return f'"{x}"'
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(toml_text(e) for e in x) + "]"
    return repr(x)


def _get(data: dict, key: str):
    for part in key.split("."):
        if not isinstance(data, dict) or part not in data:
            return None
        data = data[part]
    return data


def _default(k, example: dict) -> str:
    if k.default is REQUIRED:
        shown = _get(example, k.name)
        return "required" + (f" (numerical: `{toml_text(shown)}`)" if shown is not None else "")
    if k.default is ABSENT:
        return "(none)"
    if isinstance(k.default, Derived):
        return k.default.text
    return f"`{toml_text(k.default)}`"


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def key_tables(example: dict) -> str:
    """The block between :data:`BEGIN` and :data:`END`: the pattern parts, then one table per section (key,
    type, default, unit rule, meaning and what is allowed).  A required key shows ``example``'s value (the
    resolved numerical scenario's)."""
    out = ["A part in angle brackets is filled in by the plant or the controllers:", ""]
    out += [f"- `{part}`: {what}" for part, what in PATTERNS.items()]
    for section in ("",) + SECTIONS:
        rows = [k for k in ROWS if k.section == section]
        out += [
            "",
            f"### {_TITLES[section]}",
            "",
            "| key | type | default | unit | meaning; allowed |",
            "|---|---|---|---|---|",
        ]
        for k in rows:
            meaning = k.doc + (f"; {k.rule}" if k.rule else "")
            out.append(
                f"| `{k.name}` | {_cell(k.type)} | {_cell(_default(k, example))} | {_cell(k.unit)} | {_cell(meaning)} |"
            )
    return "\n".join(out) + "\n"


def replace_block(text: str, block: str) -> str:
    """``text`` with its key block (between the markers) replaced by ``block``."""
    pattern = re.compile(re.escape(BEGIN) + r"\n.*?" + re.escape(END), re.S)
    if not pattern.search(text):
        raise ValueError(f"no {BEGIN} ... {END} block")
    return pattern.sub(lambda _: f"{BEGIN}\n{block}{END}", text, count=1)


def write_docs(path: str) -> None:
    """Rewrite the key block of the Markdown file ``path`` (docs/scenarios.md) from the rows."""
    from .merge import resolve

    with open(path, encoding="utf-8") as fh:
        text = fh.read()
    new = replace_block(text, key_tables(resolve("numerical", [])))
    if new != text:
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(new)
