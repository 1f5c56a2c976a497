"""The check as text: numbers, lists and roots as the items print them, and the table that
``dobtsmc check`` prints (:func:`format_table`)."""

from __future__ import annotations

from .report import FAIL, WARN, CheckReport

__all__ = ["fmt_list", "fmt_root", "format_table"]


def fmt_root(r: complex) -> str:
    """A root as ``-1.5`` or ``-1+2j`` (a repeated root's ~sqrt(eps) imaginary part dropped)."""
    r = complex(r)
    if abs(r.imag) < 1e-6 * max(1.0, abs(r)):  # a repeated root splits by ~sqrt(eps)
        return f"{r.real:.4g}"
    return f"{r.real:.4g}{'+' if r.imag >= 0 else '-'}{abs(r.imag):.4g}j"


def fmt_list(v) -> str:
    """``[1, 2.5, ...]`` with 6 significant digits."""
    return "[" + ", ".join(f"{float(x):.6g}" for x in v) + "]"


def format_table(report: CheckReport) -> str:
    """A readable table of the report (what ``dobtsmc check`` prints)."""
    lines = [f"design check: {report.scenario}, controller {report.controller}", ""]
    w = max(len(i.name) for i in report.items)
    for i in report.items:
        lines.append(f"  {i.status.upper():8s} {i.name:{w}s}  {i.summary}")
        if i.suggestion and i.status in (FAIL, WARN):
            lines.append(f"  {'':8s} {'':{w}s}  suggest: {i.suggestion}")
    n_fail = sum(i.status == FAIL for i in report.items)
    lines += [
        "",
        f"result: {'all checks pass' if report.ok else f'{n_fail} check(s) fail'} "
        "(warnings do not fail; exit code 0 pass, 1 fail, 2 bad input)",
        "note: " + report.note,
    ]
    return "\n".join(lines) + "\n"
