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

A *canonical* plant (the numerical example, or a user plant) is just ``f(x, t)`` and
``g(x, t)`` of eq. (33): the adapter of :mod:`dobtsmc.plants.canonical` is bound around
them, ``w`` holds ``d_1..d_n``.  ``PlantModel`` names where the functions live so the engine can be
compiled and cached for them.
"""

from __future__ import annotations

import hashlib
import os
import re
from dataclasses import dataclass

from ..errors import ConfigError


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

    def disturbance_labels(self) -> tuple:
        """Names of the lumped disturbances per canonical channel (the paper's names)."""
        return self.labels or tuple(f"d{i}" for i in range(1, self.n + 1))

    @property
    def nphys(self) -> int:
        return len(self.state_names)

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
        """Source binding ``_uf``, ``_ug`` (the canonical plant's f and g) and ``N_X``.

        It replaces the ``# <plant>`` block of :mod:`dobtsmc.plants.canonical`.
        """
        if self.file is None:
            head = f"from {self.module} import {self.f} as _uf_py, {self.g} as _ug_py\n"
        else:
            head = (
                "import importlib.util as _ilu\nimport sys as _sys\n"
                f"_name = 'dobtsmc_userplant_{self.digest()}'\n"
                f"_spec = _ilu.spec_from_file_location(_name, {self.file!r})\n"
                "_um = _sys.modules.get(_name) or _ilu.module_from_spec(_spec)\n"
                "if _name not in _sys.modules:\n    _sys.modules[_name] = _um\n    _spec.loader.exec_module(_um)\n"
                f"_uf_py = _um.{self.f}\n_ug_py = _um.{self.g}\n"
            )
        return (
            head + f"N_X = {self.n}\n"
            "_uf = _uf_py if hasattr(_uf_py, 'py_func') else njit(cache=True, forceinline=True)(_uf_py)\n"
            "_ug = _ug_py if hasattr(_ug_py, 'py_func') else njit(cache=True, forceinline=True)(_ug_py)\n"
        )

    def digest(self) -> str:
        """Content hash of a user file (so a changed file gets a fresh compile)."""
        if self.file is None:
            return "builtin"
        with open(self.file, "rb") as fh:
            return hashlib.sha256(fh.read()).hexdigest()[:16]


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


NUMERICAL = PlantModel(
    model_id="numerical-v1",
    n=2,
    kind="canonical",
    module="dobtsmc.plants.numerical",
    state_names=("x1", "x2"),
    input_names=("d1", "d2"),
    mismatched=(0,),
)


def canonical_plant(n, file, f="f", g="g", mismatched=None) -> PlantModel:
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
    )
