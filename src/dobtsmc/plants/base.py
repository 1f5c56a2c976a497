"""The plant protocol.

A plant is a set of small pure numba functions over explicit arrays:

``rhs(t, xp, u, p, w, out)``
    Physical state derivative; ``p`` true parameters, ``w`` disturbance inputs.
``canonical(xp, pn, out)``
    The controller's canonical state (eq. 1 / 33 / 46) computed with nominal ``pn``.
``canonical_dot(xp, dxp, pn, out)``
    Derivative of that map along ``dxp``.
``f_nom(xc, t, pn)``, ``g_nom(xc, t, pn)``
    The controller's model of ``x_n' = f + g u + d_n``.
``project(xp, p)``
    In-place physical limits after each integration step (end stops, relief valve).

A *canonical* plant (the numerical example, or a user plant) is just ``f(x, t, **params)``
and ``g(x, t, **params)`` of eq. (33), the plant's parameters keyword arguments with their
nominal values as defaults: the adapter of :mod:`dobtsmc.plants.canonical` is bound around
them (the true plant calls them with ``p``, the controller's model with ``pn``, both passed
at run time, so a changed value never compiles), ``w`` holds ``d_1..d_n``.  Every plant
declares its parameters as :class:`Param` (name, nominal default, unit, default variance);
``p`` and ``pn`` follow that order.  ``PlantModel`` names where the functions live so the engine can be
compiled and cached for them.
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import os
import re
import sys
import types
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from ..expr.names import INPUT, TIME, Names, Symbol, canonical_names

__all__ = [
    "Param",
    "Limit",
    "VARIATION_MODES",
    "perturb",
    "PlantModel",
    "load_user_module",
    "load_user_plant",
    "per_second",
    "canonical_plant",
]


@dataclass(frozen=True)
class Param:
    """One declared plant parameter: its name, nominal (default) value, unit and default variance."""

    name: str
    value: float
    unit: str = "1"
    variance: float = 0.0
    positive: bool = False  # a physical magnitude (mass, area): the true and nominal values must be > 0


@dataclass(frozen=True)
class Limit:
    """A physical limit of one state: ``low <= x <= high`` (the EHA's end stops, its relief valve).

    ``what`` names it in messages (``"stroke"``, ``"relief valve"``).
    """

    state: str
    low: float
    high: float
    what: str = "limit"

    def holds(self, value: float) -> bool:
        return self.low <= value <= self.high

    def text(self, unit: str = "") -> str:
        """``"+-0.15 m"`` (a symmetric limit) or ``"[0, 1.5e+07] Pa"``."""
        unit = f" {unit}" if unit and unit != "1" else ""
        if self.low == -self.high:
            return f"+-{self.high:g}{unit}"
        return f"[{self.low:g}, {self.high:g}]{unit}"


VARIATION_MODES = ("nominal", "listed", "signs", "random")


def perturb(mode: str, base, variance, signs=None, rng=None) -> np.ndarray:
    """The simulated plant's parameters: ``base`` (``plant.params``) moved by ``variance``.

    ``"nominal"``: ``base``; ``"listed"``: ``base + variance`` (every variance "+", as Table 4
    prints the EHA's); ``"signs"``: ``base + signs * variance``, ``signs`` in {-1, 0, 1} per
    parameter; ``"random"``: ``base + variance * rng.uniform(-1, 1, n)``, one draw per
    parameter in the declared order (``PlantModel.params``) from the numpy Generator ``rng``.
    """
    base = np.asarray(base, dtype=np.float64)
    variance = np.asarray(variance, dtype=np.float64)
    if mode == "nominal":
        return np.array(base, dtype=np.float64)
    if mode == "listed":
        return np.array(base + variance, dtype=np.float64)
    if mode == "signs":
        return np.array(base + np.asarray(signs, dtype=np.float64) * variance, dtype=np.float64)
    if mode == "random":
        return np.array(base + variance * rng.uniform(-1.0, 1.0, size=base.size), dtype=np.float64)
    raise ValueError(f"unknown variation mode {mode!r}; allowed: {', '.join(VARIATION_MODES)}")


@dataclass(frozen=True)
class PlantModel:
    """Where a plant's functions live and how its signals are named.

    Parameters
    ----------
    model_id : str
        Versioned id, e.g. ``"numerical-v1"``; kept forever once results are published.
    n : int
        Order of the canonical form.
    kind : {"canonical", "physical"}
    module : str
        Importable module name (built-ins) holding the functions.
    file : str or None
        Path of a user's Python file holding ``f`` and ``g`` (canonical plants only).
    f, g : str
        Names of the canonical-form functions.
    state_names : tuple of str
        Physical state names (``x1..xn`` for canonical plants).
    input_names : tuple of str
        Names of the disturbance inputs ``w`` (scenario keys under ``[disturbance]``).
    mismatched : tuple of int
        Default 0-based mismatched channels (``x_i' = x_{i+1} + d_i``).
    labels : tuple of str
        The paper's names of the lumped disturbances per canonical channel (default ``d1..dn``).
    state_units : tuple of str
        Unit of each entry of ``state_names`` (CF/UDUNITS text, e.g. ``"m"``, ``"m/s"``,
        ``"Pa"``); empty: every state dimensionless (``"1"``).
    canonical_units : tuple of str
        Unit of each canonical state ``x1..xn`` (eq. 33); empty: the same as ``state_units``
        for a canonical plant, dimensionless otherwise.
    input_unit : str
        Unit of the control input ``u``.
    input_name : str
        Name of the control input (``plant.input_name``; default ``u``): the exports' output (C header,
        golden vectors, FMU, python-control) carry it; a physical plant's model may declare its own.
    state_labels : tuple of str
        Display names of ``state_names`` (figures, metadata, report; ``plant.state_names``);
        empty: the names themselves.  Record columns keep ``state_names``.
    params : tuple of Param
        The plant's parameters in their fixed order (the order of ``p``, ``pn`` and of the
        random variation's draws): a canonical plant's keyword arguments of ``f``, then
        those of ``g`` that ``f`` has not.
    f_params, g_params : tuple of str
        The parameter names ``f`` and ``g`` take (canonical plants), in their own order.
    scale : tuple of float
        A typical magnitude of each physical state; a run is divergence once a state is
        beyond :data:`dobtsmc.sim.divergence.FACTOR` times it (empty: ``max(1, max |x0|)``).
    limits : tuple of Limit
        The physical limits of states by name (the EHA's stroke and relief valve): ``plant.x0``
        must lie within them, and a limit on the first state (the canonical ``x1``) bounds the
        reference.  Empty: none.
    source : str
        A physical plant file's generated plant module (:func:`dobtsmc.plants.physical.emit_module`: the
        protocol's functions from its derived chain form), bound into the kernel as text; ``""`` for the
        built-ins and canonical plants.
    branch : int
        The branch of the chain map's inverse ``source`` was generated for (:func:`~dobtsmc.plants.physical.choose_branch`).
    """

    model_id: str
    n: int
    kind: str
    module: str
    file: str | None = None
    f: str = "f"
    g: str = "g"
    state_names: tuple = ()
    input_names: tuple = ()
    mismatched: tuple = (0,)
    labels: tuple = ()
    state_units: tuple = ()
    canonical_units: tuple = ()
    input_unit: str = "1"
    input_name: str = "u"
    state_labels: tuple = ()
    params: tuple = ()
    f_params: tuple = ()
    g_params: tuple = ()
    scale: tuple = ()
    limits: tuple = ()
    source: str = ""
    branch: int = 0

    @property
    def param_names(self) -> tuple:
        return tuple(q.name for q in self.params)

    @property
    def derived(self) -> bool:
        """A physical plant file (``plant.model = "physical"``): its chain form derived, its module generated."""
        return self.kind == "physical" and bool(self.source)

    @property
    def compiled_source(self) -> str:
        """``source`` without its docstring, which names the file: the code the kernel binds (and
        :meth:`digest` hashes), so the same file text under another name or folder is the same kernel."""
        if not self.source.startswith('"""'):
            return self.source
        return self.source[self.source.index('"""', 3) + 3 :].lstrip("\n")

    @property
    def source_label(self) -> str:
        """The name a physical plant file's generated module goes by in messages and the exported C (``maglev_chain.py``)."""
        return f"{os.path.splitext(os.path.basename(self.file or 'plant'))[0]}_chain.py"

    def expression_names(self) -> Names:
        """The name space of this plant's disturbance expressions (:mod:`dobtsmc.expr.names`): ``t`` and
        the canonical states ``x1..xn``; for a canonical plant also the held input ``u`` and the
        parameters (their true values, ``plant.params``, so a Monte Carlo over one moves them); for a
        physical plant file also its physical states by name (the true state)."""
        if self.derived:
            states = [Symbol(s, "xp", i) for i, s in enumerate(self.state_names)]
            chain = [Symbol(f"x{k + 1}", "xc", k) for k in range(self.n)]
            params = [Symbol(q, "p", i) for i, q in enumerate(self.param_names)]
            return Names.of([TIME], states, chain, [INPUT], params)
        if self.kind != "canonical":
            return canonical_names(self.n)
        return canonical_names(self.n, self.param_names, with_input=True)

    def disturbance_labels(self) -> tuple:
        """Names of the lumped disturbances per canonical channel (the paper's names)."""
        return self.labels or tuple(f"d{i}" for i in range(1, self.n + 1))

    @property
    def nphys(self) -> int:
        return len(self.state_names)

    def state_label(self, i: int) -> str:
        """Display name of state ``i`` (0-based) of ``state_names``."""
        return self.state_labels[i] if self.state_labels else self.state_names[i]

    def limit(self, name: str) -> "Limit | None":
        """The declared :class:`Limit` of state ``name`` (one of ``state_names``), else ``None``."""
        return next((lim for lim in self.limits if lim.state == name), None)

    def state_unit(self, name: str) -> str:
        """Unit of the physical state ``name`` (one of ``state_names``)."""
        if not self.state_units:
            return "1"
        return self.state_units[self.state_names.index(name)]

    def canonical_unit(self, i: int, per_s: int = 0) -> str:
        """Unit of canonical state ``x_{i+1}`` (0-based ``i``) divided by ``s**per_s``."""
        units = self.canonical_units or (self.state_units if self.kind == "canonical" else ())
        return per_second(units[i] if units else "1", per_s)

    def user_binding(self) -> str:
        """Source binding ``_uf(x, t, p)``, ``_ug(x, t, p)`` (the canonical plant's f and g) and ``N_X``.

        It replaces the ``# <plant>`` block of :mod:`dobtsmc.plants.canonical`.  ``p`` is a
        parameter array in :attr:`params` order; each function gets its own parameters by
        position.  A user's functions are compiled with bounds-checked indexing and without
        numba's on-disk cache (which keys on a file's size and time, not its content: the
        generated module, named by the content's hash, is the cache).

        The binding names the file by its content's hash alone, never by its path
        (:func:`load_user_plant`): the same text in two folders is one kernel and one engine,
        compiled once (a test's plant file in a fresh temporary folder compiled afresh every
        run); another text is another hash, so another kernel.
        """
        if self.file is None:
            head = f"from {self.module} import {self.f} as _uf_py, {self.g} as _ug_py\n"
            opts = "forceinline=True"
        else:
            head = (
                "from dobtsmc.plants.base import load_user_plant as _load_user\n"
                f"_um = _load_user({_register_user_file(self.file)!r})\n"
                f"_uf_py = _um.{self.f}\n_ug_py = _um.{self.g}\n"
            )
            opts = "forceinline=True, boundscheck=True"
        names = self.param_names
        out = head + f"N_X = {self.n}\n"
        for fn, own in (("_uf", self.f_params), ("_ug", self.g_params)):
            args = "".join(f", p[{names.index(q)}]" for q in own)
            out += (
                f"{fn}_j = njit({opts})(getattr({fn}_py, 'py_func', {fn}_py))\n\n\n"
                f"@njit(cache=True, forceinline=True)\ndef {fn}(x, t, p):\n    return {fn}_j(x, t{args})\n\n\n"
            )
        return out

    def digest(self) -> str:
        """Content hash of a user file (so a changed file gets a fresh compile)."""
        if self.file is None:
            return "builtin"
        if self.derived:  # the generated module: the derivation's code and the branch are in it too
            return hashlib.sha256(self.compiled_source.encode()).hexdigest()[:16]
        with open(self.file, "rb") as fh:
            return hashlib.sha256(fh.read()).hexdigest()[:16]


_USER_FILES: dict = {}  # content digest -> (path, bytes) of the user plant files this process bound into a kernel


def _register_user_file(file: str) -> str:
    """The content digest of the user plant file ``file`` (:meth:`PlantModel.digest`), its text kept under it for
    :func:`load_user_plant`."""
    with open(file, "rb") as fh:
        data = fh.read()
    digest = hashlib.sha256(data).hexdigest()[:16]
    _USER_FILES[digest] = (file, data)
    return digest


def load_user_plant(digest: str) -> types.ModuleType:
    """The user plant file of content ``digest`` as module ``dobtsmc_userplant_<digest>`` (one per text in a
    process): imported from the text read when its kernel's source was written (:meth:`PlantModel.user_binding`,
    in this process), so the module is the text its name says even if the file changed since, and its code
    names the file it was read from (numba's messages)."""
    name = f"dobtsmc_userplant_{digest}"
    if name in sys.modules:
        return sys.modules[name]
    if digest not in _USER_FILES:
        raise ImportError(f"{name}: no user plant file with this content was read in this process")
    file, data = _USER_FILES[digest]
    return load_user_module(name, file, data=data)


class _SourceOnly(importlib.machinery.SourceFileLoader):
    """A loader that compiles the file's text every time: never a ``.pyc``, which Python trusts
    when the file's size and modification time are unchanged (an edit keeping both would run the
    old code)."""

    def get_code(self, fullname):  # noqa: ANN201 (importlib's protocol)
        return self.source_to_code(self.get_data(self.path), self.path)


class _FromText(_SourceOnly):
    """A loader that compiles a text read earlier (under the file's name), never the file as it is now."""

    def __init__(self, fullname, path, data: bytes):
        super().__init__(fullname, path)
        self._data = data

    def get_code(self, fullname):  # noqa: ANN201 (importlib's protocol)
        return self.source_to_code(self._data, self.path)


def load_user_module(name: str, file: str, register: bool = True, data: "bytes | None" = None) -> types.ModuleType:
    """The user's plant file ``file`` imported as module ``name`` from its source text (``data``: a text read
    earlier, not the file as it is now; ``register``: kept in ``sys.modules``, so every generated module shares
    one)."""
    if register and name in sys.modules:
        return sys.modules[name]
    loader = _SourceOnly(name, file) if data is None else _FromText(name, file, data)
    spec = importlib.util.spec_from_file_location(name, file, loader=loader)
    mod = importlib.util.module_from_spec(spec)
    if register:
        sys.modules[name] = mod
    try:
        loader.exec_module(mod)
    except BaseException:
        sys.modules.pop(name, None) if register else None
        raise
    return mod


def per_second(unit: str, k: int) -> str:
    """``unit`` divided by ``s**k`` in CF text: ``per_second("m", 2) == "m/s^2"``,
    ``per_second("m/s", 1) == "m/s^2"``, ``per_second("1", 1) == "s-1"``."""
    if k == 0:
        return unit
    if unit == "1":
        return "s-1" if k == 1 else f"s-{k}"
    m = re.fullmatch(r"(.+)/s(?:\^(\d+))?", unit)
    if m:
        base, power = m.group(1), int(m.group(2) or 1) + k
        return f"{base}/s^{power}"
    return f"{unit}/s" if k == 1 else f"{unit}/s^{k}"


def canonical_plant(n, file, f="f", g="g", mismatched=None, **labels) -> PlantModel:
    """A user plant in the canonical form of eq. (33) from a Python file.

    Parameters
    ----------
    n : int
        Order (>= 2).
    file : str or path
        Python file defining ``f(x, t)`` and ``g(x, t)`` (numba-compilable: use
        ``math`` and indexing of ``x``).
    f, g : str
        Function names in that file.
    mismatched : sequence of int, optional
        0-based mismatched channels to observe (default: ``0 .. n-2``).
    labels
        Further :class:`PlantModel` fields: ``params``, ``f_params``, ``g_params``,
        ``state_names``, ``state_units``, ``input_unit``, ``input_name``.
    """
    if not isinstance(n, int) or n < 2:
        raise ConfigError("plant.n", n, "must be an integer >= 2")
    path = os.path.abspath(os.fspath(file))
    if not os.path.isfile(path):
        raise ConfigError("plant.file", str(file), "must be an existing Python file defining f(x, t) and g(x, t)")
    if mismatched is None:
        mismatched = tuple(range(n - 1))
    return PlantModel(
        model_id=f"user:{os.path.basename(path)}",
        n=n,
        kind="canonical",
        module="",
        file=path,
        f=f,
        g=g,
        state_names=tuple(f"x{i}" for i in range(1, n + 1)),
        input_names=tuple(f"d{i}" for i in range(1, n + 1)),
        mismatched=tuple(mismatched),
        **labels,
    )
