"""``report.html`` of ``dobtsmc reproduce``: every claim with its verdict, the paper's value, ours, the
tolerance rule, the figure it rests on; a filter by verdict; short cells, long text expandable."""

from __future__ import annotations

import os
import re

from .page import deterministic, details, guarded, esc, table, write_page

__all__ = [
    "VERDICTS",
    "CLASS",
    "SHORT",
    "FILTER_JS",
    "short",
    "rule",
    "figure_links",
    "write_claims_report",
    "claims_report",
]

VERDICTS = ("reproduced", "not reproduced", "not comparable")  # as report.claims.VERDICTS (a layer above)
CLASS = {"reproduced": "ok", "not reproduced": "bad", "not comparable": "nc"}
SHORT = 110  # characters of a cell before the rest is folded away
_RULE = re.compile(r"toleran|criterion|within|ratio in|inside the paper|reproduced (when|if)", re.I)
_CLAUSE = re.compile(r"(?<=[.;])\s+")  # a clause ends at '.' or ';' before a space (not at a decimal point)

FILTER_JS = r"""<script>
function dobtsmcFilter() {
  const on = new Set([...document.querySelectorAll("input.verdict")].filter((c) => c.checked).map((c) => c.value));
  for (const tr of document.querySelectorAll("#claims tbody tr")) tr.classList.toggle("hide", !on.has(tr.dataset.verdict));
}
</script>"""


def short(text: str, n: int = SHORT) -> tuple:
    """A cell: the text itself if short, else its first ``n`` characters with the whole text expandable."""
    text = str(text)
    if len(text) <= n:
        return ("html", esc(text))
    return ("html", f"<details><summary>{esc(text[:n].rstrip())}...</summary>{esc(text)}</details>")


def rule(note: str) -> str:
    """The tolerance rule as the claim's note states it (the clauses that say what counts as reproduced)."""
    found = [c.strip(" .;") for c in _CLAUSE.split(note) if _RULE.search(c)]
    text = "; ".join(dict.fromkeys(found)).replace(" (module docstring)", "")
    return text or "no numeric tolerance: an exact or qualitative check, as the reason says"


def figure_links(where: str, sections: dict) -> str:
    """Links to the reproduction's PNGs of the paper figures that ``where`` names (``Fig. 3`` -> ``fig3_*.png``)."""
    links = []
    for num in re.findall(r"Figs?\.\s*(\d+)", where):
        for part, sec in sections.items():
            links += [
                f"<a href='{esc(part)}/{esc(f)}'>{esc(f)}</a>"
                for f in sec.get("figures", [])
                if re.match(rf"fig{num}[_.]", f)
            ]
    return "<br>".join(links) or "-"


def _counts_figure(claims: list):
    from bokeh.plotting import figure

    counts = [sum(c["verdict"] == v for c in claims) for v in VERDICTS]
    fig = figure(
        x_range=list(VERDICTS),
        height=220,
        width=520,
        title="claims by verdict",
        tools="save,hover",
        tooltips=[("claims", "@top")],
    )
    fig.vbar(x=list(VERDICTS), top=counts, width=0.6, color=["#2ca02c", "#d62728", "#999999"])
    fig.yaxis.axis_label = "claims (-)"
    fig.xaxis.axis_label = "verdict"
    return fig


@deterministic
def write_claims_report(claims: list, sections: dict, where: dict, path: str, rules=()) -> int:
    """Write the reproduction report: ``claims`` (``claims.json``'s list), ``sections`` (``{part: {"figures",
    "choices", ...}}``), ``where`` (claim id -> where the paper states it), ``rules`` (the verdict rules, one
    Markdown bullet each, as report.md lists them).  Returns the size in bytes."""
    filt = "".join(
        f"<label class='ctl {CLASS[v]}'><input type='checkbox' class='verdict' value='{esc(v)}' checked "
        f"onchange='dobtsmcFilter()'> {esc(v)} ({sum(c['verdict'] == v for c in claims)})</label>"
        for v in VERDICTS
    )
    rows, attrs = [], []
    for c in claims:
        w = where.get(c["id"], "")
        verdict = ("html", f"<span class='{CLASS.get(c['verdict'], '')}'>{esc(c['verdict'])}</span>")
        rows.append(
            [
                c["id"],
                verdict,
                short(c["paper"]),
                short(c["obtained"]),
                short(rule(c["note"])),
                ("html", f"{esc(w)}<br>{figure_links(w, sections)}"),
                short(c["note"], 60),
            ]
        )
        attrs.append(f" data-verdict='{esc(c['verdict'])}'")
    parts = [
        "<h1>dobtsmc: reproduction of the paper</h1>",
        "<p>Disturbance observer-based terminal sliding mode control (Applied Sciences 11, 8158): each claim "
        "beside what we obtain.</p>",
        _counts_figure(claims),
        f"<p>Show: {filt}</p>",
        table(
            ["id", "verdict", "paper", "obtained", "tolerance rule", "paper figure / ours", "reason (note)"],
            rows,
            row_attrs=attrs,
            table_id="claims",
        ),
    ]
    if rules:
        items = "".join(f"<li>{esc(r.removeprefix('- ').replace('`', ''))}</li>" for r in rules)
        parts.append(f"<h2>Tolerance rules (how a verdict is reached)</h2><ul class='note'>{items}</ul>")
    for part, sec in sections.items():
        choices = "".join(f"<li>{esc(x)}</li>" for x in sec.get("choices", []))
        parts.append(details(f"{part}: choices where the paper is silent", f"<ul class='note'>{choices}</ul>"))
    return write_page(path, "dobtsmc reproduce", parts, head_js=FILTER_JS)


def claims_report(claims: list, sections: dict, where: dict, out: str, *, rules=(), log=None) -> "int | None":
    """:func:`write_claims_report` into ``out/report.html`` (:func:`.page.guarded`: without Bokeh ``log`` is told)."""
    return guarded(write_claims_report, log, claims, sections, where, os.path.join(out, "report.html"), rules)
