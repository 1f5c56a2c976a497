"""The paper's claims, the one :class:`Claim` record and the verdict rule.

A leaf of ``dobtsmc.report``: it imports nothing from the package, so every report
section (:mod:`.numerical`, :mod:`.fig6`, :mod:`.eha`) imports it and :mod:`.reproduce`
imports the sections, without a cycle.

- :func:`paper_claims` reads ``paper_claims.toml``, the copy of ``shared/paper/claims.toml``
  shipped with the package (a fresh machine has no ``shared/``).
- :class:`Claim` is one line of ``claims.json``: the paper's statement, our value, the
  verdict and why.  It refuses a verdict outside :data:`VERDICTS`.
- :func:`verdict` is the rule every section uses: ``"not comparable"`` when the two cannot
  be compared (e.g. the run was skipped), else ``"reproduced"`` when the section's
  criterion holds and ``"not reproduced"`` when it does not.  Each section states its
  criterion (a tolerance, an interval, an ordering) in the claim's note.
"""

from __future__ import annotations

import functools
import tomllib
from dataclasses import dataclass
from importlib import resources
from typing import Any

__all__ = [
    "VERDICTS",
    "paper_claims",
    "paper_claim",
    "paper_statement",
    "claim_order",
    "verdict",
    "Claim",
    "sort_claims",
]

VERDICTS = ("reproduced", "not reproduced", "not comparable")


@functools.lru_cache(maxsize=1)
def _claims_text() -> str:
    return (resources.files("dobtsmc.report") / "paper_claims.toml").read_text()


def paper_claims() -> dict:
    """Claims of the paper (a copy of shared/paper/claims.toml shipped with the package); a fresh dict per call."""
    return tomllib.loads(_claims_text())


def paper_claim(cid: str) -> dict:
    """The ``[[claim]]`` entry with id ``cid``; ``KeyError`` naming it if the paper has no such claim."""
    for c in paper_claims()["claim"]:
        if c["id"] == cid:
            return c
    raise KeyError(f"paper_claims.toml has no claim {cid!r}")


def paper_statement(cid: str) -> str:
    """The paper's side of claim ``cid`` as the report prints it.

    ``"<value> <unit> (<text>)"`` when the claim has a numeric value with a unit, the value
    itself when it is a string, else the claim's text.
    """
    c = paper_claim(cid)
    if "unit" in c and "value" in c:
        return f"{c['value']:g} {c['unit']} ({c['text']})"
    value = c.get("value", c["text"])
    return value if isinstance(value, str) else c["text"]


def claim_order() -> list[str]:
    """Claim ids in the paper's order (the order of ``claims.json``)."""
    return [c["id"] for c in paper_claims()["claim"]]


def verdict(ok: bool, comparable: bool = True) -> str:
    """The verdict rule: not comparable, else reproduced iff the section's criterion ``ok`` holds."""
    if not comparable:
        return "not comparable"
    return "reproduced" if ok else "not reproduced"


@dataclass(frozen=True)
class Claim:
    """One claim of the paper beside what we obtain (one entry of ``claims.json``).

    ``values`` optionally carries the measured numbers behind ``obtained`` (JSON-able).
    """

    id: str
    paper: str
    obtained: str
    verdict: str
    note: str
    values: Any = None

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise ValueError(f"claim {self.id}: verdict {self.verdict!r} is not one of {', '.join(VERDICTS)}")

    def as_dict(self) -> dict:
        """``{id, paper, obtained, verdict, note}`` (and ``values`` when set), as written to ``claims.json``."""
        d = {"id": self.id, "paper": self.paper, "obtained": self.obtained, "verdict": self.verdict, "note": self.note}
        if self.values is not None:
            d["values"] = self.values
        return d


def sort_claims(claims: list[dict]) -> list[dict]:
    """``claims`` in the paper's order; ids the paper does not list go last (stable)."""
    order = claim_order()
    return sorted(claims, key=lambda c: order.index(c["id"]) if c["id"] in order else len(order))
