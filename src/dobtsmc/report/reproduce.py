"""``dobtsmc reproduce``: the paper's figures, ``claims.json`` and ``report.md``."""

from __future__ import annotations

import json
import os
import sys
import time

from ..errors import ConfigError
from ..outdir import OutputFolder
from .claims import VERDICTS, paper_claims, sort_claims
from .eha import reproduce_eha
from .numerical import reproduce_numerical

__all__ = ["Progress", "summary_line", "reproduce", "tolerance_rules", "render_report"]


class Progress:
    """Step-by-step progress: step count, elapsed time, what runs now; on ``stream`` (``None``: silent).

    :func:`reproduce` sets :attr:`total` from the sections it runs.
    """

    def __init__(self, total: int = 0, stream=sys.stderr):
        self.total, self.n, self.t0, self.stream = total, 0, time.perf_counter(), stream

    def __call__(self, msg: str) -> None:
        self.n += 1
        el = time.perf_counter() - self.t0
        if self.stream is not None:
            print(f"[{min(self.n, self.total):2d}/{self.total}] {el:6.1f} s  {msg}", file=self.stream, flush=True)


def summary_line(claims: list, out: str) -> str:
    """One line: how many claims reproduce, and where the report is."""
    counts = {v: sum(c["verdict"] == v for c in claims) for v in VERDICTS}
    return (
        f"claims: {counts['reproduced']} reproduced, {counts['not reproduced']} not reproduced, "
        f"{counts['not comparable']} not comparable; report: {os.path.join(os.path.abspath(out), 'report.md')}"
    )


def _table(claims):
    rows = ["| id | paper | obtained | verdict | note |", "|---|---|---|---|---|"]
    for c in claims:
        cells = [
            str(c[k]).replace("|", "\\|").replace("\n", " ") for k in ("id", "paper", "obtained", "verdict", "note")
        ]
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows)


def reproduce(
    study: str,
    out: str,
    *,
    quick: bool = False,
    workers=None,
    overwrite: bool = False,
    progress: Progress | None = None,
    report: bool = True,
    eha_scenario: str = "eha",
) -> list:
    """Reproduce Section 4.1 (``"numerical"``), 4.2 (``"eha"``) or both (``"all"``) into ``out``.

    Writes figure PNGs (``numerical/``, ``eha/``), ``claims.json`` (a list of
    ``{id, paper, obtained, verdict, note}``), ``report.md`` and the resolved scenarios.
    Returns the list of claims.  Progress goes to ``progress`` (default: silent); the
    CLI passes a :class:`Progress` on stderr and prints :func:`summary_line`.  ``workers``: processes for
    the Fig. 6 study (default: the usable cores; from a script, guard its entry point with
    ``if __name__ == "__main__":``, as for a sweep) and, when given, for the EHA's closed loops (default: in
    this process: a pool's start costs about what it saves on those ~130 short runs on a busy 2-core machine).  ``report``: also write
    ``report.html`` (:mod:`dobtsmc.plotting.html.claims`; without Bokeh ``progress`` is told).  ``eha_scenario``:
    the scenario of Section 4.2 (the built-in ``eha``, or a file building on it: docs/examples/eha_physical.toml
    runs the claims on the EHA written as physics).
    """
    if study not in ("numerical", "eha", "all"):
        raise ConfigError("study", study, "must be numerical, eha or all")
    if eha_scenario != "eha":
        if study == "numerical":
            raise ConfigError("--scenario", eha_scenario, "is the EHA section's scenario: use it with eha or all")
        from ..scenario import load_scenario

        load_scenario(eha_scenario)  # bad input: one line before anything is written
    parts = ["numerical", "eha"] if study == "all" else [study]
    prog = progress if progress is not None else Progress(stream=None)
    prog.total = (8 if "numerical" in parts else 0) + (6 if "eha" in parts else 0) + 1
    sections = {}
    with OutputFolder(out, "reproduce", overwrite=overwrite) as folder:
        for part in parts:
            sub = folder.path(part)
            os.makedirs(sub, exist_ok=True)
            if part == "numerical":
                sections[part] = reproduce_numerical(sub, prog, fig6=not quick, workers=workers)
            else:
                sections[part] = reproduce_eha(
                    sub, prog, workers=1 if workers is None else workers, scenario=eha_scenario
                )
        prog("writing claims.json and report.md")
        claims = sort_claims([c for s in sections.values() for c in s["claims"]])
        with open(folder.path("claims.json"), "w") as fh:
            json.dump(claims, fh, indent=2, default=str)
        with open(folder.path("report.md"), "w") as fh:
            fh.write(render_report(sections, claims))
        if report:
            from ..plotting.html.claims import claims_report

            where = {p["id"]: p.get("where", "") for p in paper_claims()["claim"]}
            claims_report(claims, sections, where, folder.tmp, rules=tolerance_rules(), log=prog)
    return claims


def tolerance_rules() -> list:
    """The verdict rules of report.md, one Markdown bullet per kind of claim, from the sections' constants."""
    from .eha import mode_rule
    from .eha_claims import TOL_FACTOR
    from .numerical import REL, T_TOL

    return [
        f"- Section 4.1, times (settle times): the paper quotes them to 0.1 s, so ours must be within "
        f"+-{T_TOL:g} s of the paper's.",
        f'- Section 4.1, values read off a plot ("about X", one significant digit): within +-{REL * 100:.0f} % '
        "of the paper's; an interval the paper states must contain ours.",
        f"- Section 4.2, quantitative values (a band, a velocity, a voltage, an error): the paper's numbers are "
        f"read off figures and depend on settings it does not give (T, switching gain, ESO gains, initial "
        f"state, noise), so ours must be within a factor {TOL_FACTOR:g} of the paper's (ratio ours/paper in "
        f"[1/{TOL_FACTOR:g}, {TOL_FACTOR:g}]): wider than what the noise realisation alone moves a value from "
        "the middle of noise seeds 0-4 (measured in the report: the deployable DOBTSMC band, the most "
        "seed-sensitive, spans a factor of about 2 between its extreme seeds, so each seed lies within a factor "
        "1.5 of their geometric middle), narrower than the factors of 10 and more between the readings compared.",
        "- Orderings and qualitative statements (e.g. Fig. 6: convergence time falls and noise RMS rises with L; "
        "which controller is better): the ordering must hold strictly, no tolerance.",
        "- `not comparable`: the two cannot be compared (a run skipped or diverged, or the paper gives no number).",
        f"- Which observer mode, Section 4.2: {mode_rule()}",
        "- Which observer mode, Section 4.1 (and its Fig. 6 study): its claims reproduce the paper's own "
        "figures in the paper's Simulink setting, so they use the scenario's default `sim.observer = "
        '"continuous"` (the observer integrated with the plant); the section\'s choices give the discrete '
        "block's effect.",
    ]


def render_report(sections, claims) -> str:
    titles = {
        "numerical": "Section 4.1: numerical example (eq. 38)",
        "eha": "Section 4.2: electro-hydrostatic actuator",
    }
    out = [
        "# dobtsmc: reproduction of the paper",
        "",
        "Paper: *Disturbance observer-based terminal sliding mode control* (Applied Sciences 11, 8158). "
        "Each claim of the paper (`dobtsmc/report/paper_claims.toml` in the package: the paper's "
        "checkable statements, one `[[claim]]` per id) beside what we obtain; verdicts are `reproduced`, "
        "`not reproduced` (with the reason) or `not comparable`.",
        "",
        "## Claims",
        "",
        _table(claims),
        "",
        "## Tolerance rules (how a verdict is reached)",
        "",
        *tolerance_rules(),
        "",
    ]
    for part, sec in sections.items():
        out += [f"## {titles[part]}", ""]
        out += [line for para in sec.get("summary", []) for line in (para, "")]
        out += ["### Choices where the paper is silent (and their measured effect)", ""]
        out += [f"- {c}" for c in sec["choices"]]
        out += ["", "### Figures", ""]
        out += [f"![{f}]({part}/{f})" for f in sec["figures"]]
        if "metrics" in sec:
            out += ["", "### Metrics", "", "```json", json.dumps(sec["metrics"], indent=1), "```"]
        out.append("")
    return "\n".join(out)
