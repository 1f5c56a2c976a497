"""Gather the functions an exported controller needs, from the very files the simulator compiles.

Starting from the kernel's ``init`` and ``step`` (:mod:`dobtsmc.controllers.core`), every
call is resolved the way Python resolves it in the generated kernel module: a function
defined in the same file, or imported into it, or (for the names the ``# <layout>`` and
``# <plant>`` blocks bind) the plant's nominal model: :mod:`dobtsmc.plants.eha` for the
EHA, :mod:`dobtsmc.plants.canonical` around the user's ``f`` and ``g`` for a canonical
plant, the generated module of a physical plant file (its text, ``PlantModel.source``).  Constants come from the kernel's :class:`~dobtsmc.controllers.layout.Layout` and
from module-level numbers of the files; the layout's structural flags ``OUTPUT_FB`` and
``PREFILTER`` are decided here (:func:`~dobtsmc.export.cgen.fold_flags`), so a branch they
rule out, and every function called only from there, is not exported.  Without a reference
the kernel's reads of ``w[W_REF:]`` are folded away too (:func:`~dobtsmc.export.cgen.fold_reference`).
"""

from __future__ import annotations

import ast
from importlib import resources

import numpy as np

from ..controllers.layout import KF_TUPLES
from .cgen import Function, TranslationError, fold_flags, fold_reference

__all__ = ["Program"]


def _package_file(module: str) -> str:
    rel = module.split(".", 1)[1].replace(".", "/") + ".py"
    return f"dobtsmc/{rel}"


class _Module:
    """One parsed source file: its functions, imports and numeric constants."""

    def __init__(self, label: str, text: str):
        self.label = label
        try:
            tree = ast.parse(text)
        except SyntaxError as exc:
            raise TranslationError(label, exc.lineno or 0, f"a syntax error ({exc.msg})") from None
        self.defs, self.imports, self.consts = {}, {}, {}
        for node in tree.body:
            if isinstance(node, ast.FunctionDef):
                self.defs[node.name] = node
            elif isinstance(node, ast.ImportFrom):
                module = _absolute(label, node)
                if module and module.startswith("dobtsmc."):
                    for a in node.names:
                        self.imports[a.asname or a.name] = (module, a.name)
            elif isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
                v = _number(node.value)
                if v is not None:
                    self.consts[node.targets[0].id] = v


def _absolute(label: str, node: ast.ImportFrom):
    """The absolute module name of an import (relative imports resolved within the package)."""
    if node.level == 0:
        return node.module
    if not label.startswith("dobtsmc/"):
        return None
    package = label.removesuffix(".py").split("/")[:-1]
    base = package[: len(package) - node.level + 1]
    return ".".join(base + ([node.module] if node.module else []))


def _number(node):
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        v = _number(node.operand)
        return None if v is None else -v
    return None


class Program:
    """The functions of one exported controller, callees before callers.

    Parameters
    ----------
    layout : Layout
    plant : PlantModel
    prefix : str
        C prefix: function names become ``PREFIX_k_NAME``, constants ``PREFIX_NAME``.
    pn : array, optional
        The nominal parameters (``plant.params`` order) a canonical plant's ``f`` and ``g``
        read: baked in as constants ``PREFIX_PLANT_<name>`` (:attr:`plant_constants`).
    reference : bool
        The controller follows a reference (``[reference]``): the kernel's reads of
        ``w[W_REF:]`` stay.  Without one (regulation, ``r = 0``) they are folded away
        (:func:`~dobtsmc.export.cgen.fold_reference`): the C of before tracking.
    """

    def __init__(self, layout, plant, prefix: str, pn=None, reference: bool = False):
        self.layout, self.plant, self.prefix = layout, plant, prefix
        self.reference = reference
        self.plant_constants: dict = {}  # parameter name -> (C name, nominal value)
        self._no_params: set = set()  # "_uf"/"_ug" whose function takes no parameter: called as (x, t)
        self._nodes: dict = {}  # (label, name) -> the user's function with its parameters as constants
        self.modules: dict = {}
        self.functions: dict = {}  # (label, name) -> Function
        self.order: list = []
        self._active: set = set()
        self.defines: dict = {}  # C name -> value
        kc = {k: (f"{prefix}_{k}", "int") for k in layout.constants()}
        for name in ("CHAN", *KF_TUPLES):
            kc[name] = (f"{prefix}_{name}", "array")
        self.overrides = {
            "dobtsmc/controllers/core.py": {
                "consts": kc,
                "calls": self._plant_calls(),
                "flags": {"OUTPUT_FB": layout.output, "PREFILTER": layout.prefilter, "KALMAN": layout.kalman},
            },
            "dobtsmc/plants/canonical.py": {"consts": {"N_X": (f"{prefix}_N_X", "int")}, "calls": self._user_calls()},
        }
        # the plant protocol's signatures (a parameter a function ignores still has its type)
        self.forced = {}
        for py, (lab, nm) in self._plant_calls().items():
            self.forced[(lab, nm)] = (
                {"xp": "carr", "pn": "carr", "out": "arr"}
                if py == "plant_canonical"
                else {"xc": "carr", "t": "real", "pn": "carr"}
            )
        for py, (lab, nm) in self._user_calls().items():
            self._bake_params(lab, nm, pn, py)
        for entry in ("init", "step"):
            self.function("dobtsmc/controllers/core.py", entry)

    def _bake_params(self, lab, nm, pn, py) -> None:
        """The user's ``nm(x, t, **params)`` as ``nm(x, t, pn)`` whose parameters are the nominal constants
        (a function without parameters stays ``nm(x, t)``, and its calls drop ``pn``: the C of before)."""
        import copy

        node = self.module(lab).defs.get(nm)
        args = [a.arg for a in node.args.args] if node is not None else []
        own = args[2:]
        if len(args) < 2 or any(q not in self.plant.param_names for q in own):
            raise TranslationError(lab, 1, f"the function '{nm}' must take (x, t, **params)")
        if not own:
            self._no_params.add(py)
            self.forced[(lab, nm)] = {args[0]: "carr", args[1]: "real"}
            return
        values = np.zeros(len(self.plant.params)) if pn is None else np.atleast_1d(np.asarray(pn, dtype=float))
        for q in own:
            c = f"{self.prefix}_PLANT_{q}"
            self.plant_constants[q] = (c, float(values[self.plant.param_names.index(q)]))
            self.defines[c] = self.plant_constants[q][1]
        new = copy.deepcopy(node)
        new.args = ast.arguments(
            posonlyargs=[],
            args=[ast.arg(a) for a in args[:2]] + [ast.arg("_pn")],
            kwonlyargs=[],
            kw_defaults=[],
            defaults=[],
        )
        self._nodes[(lab, nm)] = new
        self.forced[(lab, nm)] = {args[0]: "carr", args[1]: "real", "_pn": "carr"}

    def _plant_calls(self) -> dict:
        if self.plant.derived:  # a physical plant file: its generated module (plants/physical/emit.py)
            mod = self.plant.source_label
            return {"plant_canonical": (mod, "canonical"), "plant_f": (mod, "f_nom"), "plant_g": (mod, "g_nom")}
        if self.plant.kind == "physical":
            mod = _package_file(self.plant.module)
            return {"plant_canonical": (mod, "canonical"), "plant_f": (mod, "f_nom"), "plant_g": (mod, "g_nom")}
        mod = "dobtsmc/plants/canonical.py"
        return {"plant_canonical": (mod, "canonical"), "plant_f": (mod, "f_nom"), "plant_g": (mod, "g_nom")}

    def _user_calls(self) -> dict:
        if self.plant.kind == "physical":
            return {}
        label = self.plant.file or _package_file(self.plant.module)
        return {"_uf": (label, self.plant.f), "_ug": (label, self.plant.g)}

    def module(self, label: str) -> _Module:
        if label not in self.modules:
            if self.plant.derived and label == self.plant.source_label:
                text = self.plant.source
            elif label.startswith("dobtsmc/"):
                text = (resources.files("dobtsmc") / label.split("/", 1)[1]).read_text()
            else:
                with open(label, encoding="utf-8") as fh:
                    text = fh.read()
            self.modules[label] = _Module(label, text)
        return self.modules[label]

    def function(self, label: str, name: str) -> Function:
        """The :class:`Function` ``name`` of file ``label``, its callees gathered first."""
        key = (label, name)
        if key in self.functions:
            return self.functions[key]
        mod = self.module(label)
        if name not in mod.defs:
            raise TranslationError(label, 1, f"the function '{name}' (not defined in the file)")
        source = self._nodes.get(key, mod.defs[name])
        if label == "dobtsmc/plants/canonical.py" and self._no_params:
            source = _drop_third_argument(source, self._no_params)
        if key in self._active:
            raise TranslationError(label, source.lineno, f"the recursive call of '{name}'")
        self._active.add(key)
        over = self.overrides.get(label, {})
        node = fold_flags(source, over["flags"]) if "flags" in over else source
        if label == "dobtsmc/controllers/core.py" and not self.reference:
            node = fold_reference(node)
        fn = Function(
            file=label,
            node=node,
            cname=f"{self.prefix}_k_{_tag(label)}_{name}",
            forced=self.forced.get(key, {}),
            source=source,
        )
        fn.consts.update(over.get("consts", {}))
        for q, (c, _) in self.plant_constants.items():
            if key in self._nodes:
                fn.consts[q] = (c, "real")
        for cname, value in mod.consts.items():
            if cname not in fn.consts:
                c = f"{self.prefix}_{_tag(label).upper()}_{cname}"
                self.defines[c] = value
                fn.consts[cname] = (c, "int" if isinstance(value, int) else "real")
        for call in ast.walk(node):
            if isinstance(call, ast.Call) and isinstance(call.func, ast.Name):
                target = self._resolve(label, mod, call.func.id, over)
                if target is not None:
                    fn.calls[call.func.id] = self.function(*target)
        self._active.discard(key)
        self.functions[key] = fn
        self.order.append(fn)
        return fn

    def _resolve(self, label, mod, name, over):
        if name in over.get("calls", {}):
            return over["calls"][name]
        if name in mod.defs:
            return (label, name)
        if name in mod.imports:
            module, orig = mod.imports[name]
            return (_package_file(module), orig)
        return None  # a builtin or math function: the translator decides


def _drop_third_argument(node: ast.FunctionDef, names: set) -> ast.FunctionDef:
    """A copy of ``node`` whose calls ``name(x, t, p)`` of ``names`` are ``name(x, t)``."""
    import copy

    new = copy.deepcopy(node)
    for call in ast.walk(new):
        if isinstance(call, ast.Call) and isinstance(call.func, ast.Name) and call.func.id in names:
            call.args = call.args[:2]
    return new


def _tag(label: str) -> str:
    base = label.rsplit("/", 1)[-1].removesuffix(".py")
    return "".join(ch if ch.isalnum() else "_" for ch in base).strip("_") or "m"
