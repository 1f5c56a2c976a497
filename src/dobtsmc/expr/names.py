"""The name space of an expression: which names it may use and what each one reads.

The caller gives it (a plant, the reference, a test), the expression language does not
hard-code it.  A :class:`Symbol` binds a name to one argument of the compiled function that
evaluates the expressions, ``disturbances(t, xp, xc, u, p, on, dc, w)`` of the loop
(:data:`SOURCES`): the time, an element of the physical state, of the canonical state or of
the true parameters, or the held input.  Every form of an expression (the compiled code, the
interpreter, the C text, the Python value) reads the name from that argument, so a new kind
of name is a new :class:`Symbol`, not a change of the language.

A name that two bindings claim (a plant parameter called ``u``, ``t``, ``x1``, ``pi`` or
``e``) is *ambiguous*: an expression that uses it is refused with one line, the others are not
affected.
"""

from __future__ import annotations

from dataclasses import dataclass

from .table import CONSTANTS

__all__ = ["SOURCES", "ARRAYS", "Symbol", "Names", "describe", "TIME", "INPUT", "time_names", "canonical_names"]

# argument of the compiled function -> what it holds (arrays are indexed by Symbol.index)
SOURCES = {
    "t": "time",
    "xp": "physical state",
    "xc": "canonical state",
    "u": "held input",
    "p": "true parameter",
}
ARRAYS = frozenset({"xp", "xc", "p"})


@dataclass(frozen=True)
class Symbol:
    """A name an expression may use: ``name`` reads argument ``source`` (element ``index`` of an array)."""

    name: str
    source: str
    index: int | None = None

    def __post_init__(self):
        if self.source not in SOURCES:
            raise ValueError(f"symbol {self.name!r}: source {self.source!r} is not one of {', '.join(SOURCES)}")
        if (self.source in ARRAYS) != (self.index is not None):
            raise ValueError(f"symbol {self.name!r}: an index goes with an array source ({', '.join(sorted(ARRAYS))})")

    def read(self, values: dict) -> "float | None":
        """Its value among the arguments ``values`` (source -> number or array), ``None`` if not given."""
        v = values.get(self.source)
        if v is None:
            return None
        return float(v if self.index is None else v[self.index])


@dataclass(frozen=True)
class Names:
    """An ordered name space: the :class:`Symbol` objects an expression may name.

    ``ambiguous`` maps a name to why it cannot be used (two bindings claim it).  Build one with
    :meth:`of` (which finds the ambiguous names itself) or the helpers below.
    """

    symbols: tuple = ()
    ambiguous: tuple = ()  # ((name, why), ...)

    @classmethod
    def of(cls, *groups, reserved: dict | None = None) -> "Names":
        """The symbols of ``groups`` (iterables of :class:`Symbol`) in order; a name given twice, or one of
        ``reserved`` (name -> what it is, e.g. the constants), is ambiguous and left out."""
        taken = {name: f"the constant {name}" for name in CONSTANTS} | dict(reserved or {})
        seen: dict = {}
        clash: dict = {}
        for sym in (s for group in groups for s in group):
            if sym.name in taken or sym.name in seen:
                first = taken.get(sym.name) or describe(seen[sym.name])
                clash.setdefault(sym.name, [first]).append(describe(sym))
            else:
                seen[sym.name] = sym
        symbols = tuple(s for name, s in seen.items() if name not in clash)
        why = tuple((name, " and ".join(claims)) for name, claims in clash.items())
        return cls(symbols, why)

    def get(self, name: str) -> "Symbol | None":
        for sym in self.symbols:
            if sym.name == name:
                return sym
        return None

    def why_ambiguous(self, name: str) -> "str | None":
        return dict(self.ambiguous).get(name)

    @property
    def names(self) -> tuple:
        return tuple(s.name for s in self.symbols)

    def sources(self) -> frozenset:
        """The arguments its symbols read (``{"t", "xc"}`` for a plain disturbance)."""
        return frozenset(s.source for s in self.symbols)


def describe(sym: Symbol) -> str:
    """``"the canonical state x1"``, ``"the plant parameter L"``, ``"the time t"``."""
    what = {"p": "plant parameter", "t": "time", "u": "input"}.get(sym.source, SOURCES[sym.source])
    return f"the {what} {sym.name}"


TIME = Symbol("t", "t")
INPUT = Symbol("u", "u")


def time_names() -> Names:
    """``t`` alone: the name space of a reference ``r(t)``."""
    return Names((TIME,))


def canonical_names(n: int, params: tuple = (), *, with_input: bool = False) -> Names:
    """``t``, the canonical states ``x1..xn`` (``xc``), with ``with_input`` the held input ``u``, and the
    plant parameters ``params`` (their true values ``p``, in that order)."""
    states = [Symbol(f"x{i + 1}", "xc", i) for i in range(n)]
    return Names.of([TIME], states, [INPUT] if with_input else [], [Symbol(q, "p", i) for i, q in enumerate(params)])
