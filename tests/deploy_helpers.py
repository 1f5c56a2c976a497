"""Shared pieces of the deployment tests: a held-out plant (tests/data/motor3.toml, a third-order DC motor servo
with its own signal names and units), an external trajectory with closed-form derivatives written as a
reference table, and a ctypes binding of an exported controller (as a user would write it)."""

from __future__ import annotations

import ctypes
import os
import subprocess

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
MOTOR = os.path.join(HERE, "data", "motor3.toml")
T_END = 1.5
DT = 1e-3


def trajectory(t: np.ndarray) -> np.ndarray:
    """``r, r', r'', r'''`` of ``r = 0.5 sin 2t + 0.1 t`` at ``t`` (closed forms: the external generator)."""
    return np.column_stack(
        [0.5 * np.sin(2 * t) + 0.1 * t, np.cos(2 * t) + 0.1, -2.0 * np.sin(2 * t), -4.0 * np.cos(2 * t)]
    )


def write_table(path: str, t: np.ndarray, columns=("r", "r_d1", "r_d2", "r_d3")) -> np.ndarray:
    """The trajectory at ``t`` as a reference table with ``columns`` (a subset of r..r_d3); returns all four."""
    ref = trajectory(t)
    index = {"r": 0, "r_d1": 1, "r_d2": 2, "r_d3": 3}
    with open(path, "w") as fh:
        fh.write(",".join(["t", *columns]) + "\n")
        for k in range(t.size):
            fh.write(",".join(repr(float(v)) for v in [t[k], *(ref[k, index[c]] for c in columns)]) + "\n")
    return ref


def samples(t_end: float = T_END, dt: float = DT) -> np.ndarray:
    """The run's sample times ``k dt``, as the simulator forms them."""
    return np.arange(int(round(t_end / dt)) + 1) * dt


def build_library(export_dir: str, prefix: str, work: str) -> ctypes.CDLL:
    """``P.c`` compiled as a shared library (ISO C99: no FMA contraction) and loaded."""
    lib = os.path.join(work, f"lib{prefix}.so")
    subprocess.run(
        ["gcc", "-std=c99", "-O2", "-fPIC", "-shared", "-o", lib, os.path.join(export_dir, f"{prefix}.c"), "-lm"],
        check=True,
    )
    return ctypes.CDLL(lib)


def header_sizes(export_dir: str, prefix: str) -> dict:
    """``s``, ``p`` and the parameters' struct sizes read from ``P.h`` (what a ctypes user copies from it)."""
    import re

    text = open(os.path.join(export_dir, f"{prefix}.h")).read()
    fields = re.search(r"typedef struct \{\n((?:    \w+_real_t \w+(?:\[\d+\])?;[^\n]*\n)+)\} \w+_params_t;", text)
    params = [(m.group(1), int(m.group(2) or 1)) for m in re.finditer(r"_real_t (\w+)(?:\[(\d+)\])?;", fields.group(1))]
    return {
        "s": int(re.search(r"_real_t s\[(\d+)\];", text).group(1)),
        "p": int(re.search(r"_real_t p\[(\d+)\];", text).group(1)),
        "cmd": "_HAS_COMMAND 1" in text,
        "params": params,
    }


class Exported:
    """An exported double-precision controller through ctypes: ``init(y0, ref0)``, ``step(y, ref)``,
    ``init_params(y0, ref0, **values)``, ``set_params(**values)`` (a code, 0 = accepted)."""

    def __init__(self, export_dir: str, prefix: str, work: str, nref: int):
        self.lib = build_library(export_dir, prefix, work)
        sizes = header_sizes(export_dir, prefix)
        real = ctypes.c_double
        fields = [("s", real * sizes["s"]), ("k", ctypes.c_int64)] + ([("cmd", real)] if sizes["cmd"] else [])

        class State(ctypes.Structure):
            _fields_ = fields + [("p", real * sizes["p"])]

        class Params(ctypes.Structure):
            _fields_ = [(name, real * n if n > 1 else real) for name, n in sizes["params"]]

        self.State, self.Params, self.nref = State, Params, nref
        self.state = State()
        P = prefix
        ref = [ctypes.POINTER(real)] if nref else []
        self._init = getattr(self.lib, f"{P}_init")
        self._init.argtypes = [ctypes.POINTER(State), ctypes.POINTER(real), *ref]
        self._step = getattr(self.lib, f"{P}_step")
        self._step.argtypes = [ctypes.POINTER(State), ctypes.POINTER(real), *ref]
        self._step.restype = real
        self._init_params = getattr(self.lib, f"{P}_init_params")
        self._init_params.argtypes = [ctypes.POINTER(State), ctypes.POINTER(real), *ref, ctypes.POINTER(Params)]
        self._set_params = getattr(self.lib, f"{P}_set_params")
        self._set_params.argtypes = [ctypes.POINTER(State), ctypes.POINTER(Params)]
        self._error = getattr(self.lib, f"{P}_params_error")
        self._error.restype = ctypes.c_char_p
        self.defaults = Params.in_dll(self.lib, f"{P}_DEFAULT_PARAMS")

    def _args(self, y, ref):
        y = (ctypes.c_double * len(y))(*[float(v) for v in y])
        return (y,) if not self.nref else (y, (ctypes.c_double * self.nref)(*[float(v) for v in ref]))

    def params(self, **values):
        q = self.Params()
        ctypes.pointer(q)[0] = self.defaults  # a copy of P_DEFAULT_PARAMS
        for name, v in values.items():
            if isinstance(v, (list, tuple)):
                for i, x in enumerate(v):
                    getattr(q, name)[i] = x
            else:
                setattr(q, name, v)
        return q

    def init(self, y0, ref0=None) -> None:
        self._init(ctypes.byref(self.state), *self._args(y0, ref0))

    def init_params(self, y0, ref0=None, **values) -> int:
        return self._init_params(ctypes.byref(self.state), *self._args(y0, ref0), ctypes.byref(self.params(**values)))

    def set_params(self, **values) -> int:
        return self._set_params(ctypes.byref(self.state), ctypes.byref(self.params(**values)))

    def error(self, code: int) -> str:
        return self._error(code).decode()

    def step(self, y, ref=None) -> float:
        return float(self._step(ctypes.byref(self.state), *self._args(y, ref)))

    def run(self, ys, refs=None, **values) -> np.ndarray:
        """``u`` of every sample: init (with ``values`` through ``P_init_params``, else ``P_init``), then steps."""
        r0 = None if refs is None else refs[0]
        if values:
            code = self.init_params(ys[0], r0, **values)
            if code:
                raise ValueError(self.error(code))
        else:
            self.init(ys[0], r0)
        return np.array([self.step(ys[k], None if refs is None else refs[k]) for k in range(len(ys))])


class Fmu:
    """An exported FMU driven sample by sample through FMPy's ``FMU2Slave`` (as a master would): ``start(y0,
    ref0, **params)`` sets the inputs (and parameters by name) in initialisation mode; ``step(y, ref)`` sets the
    inputs at ``t_k`` and returns ``u_k``: read after ``doStep(t_k)`` by default, before it with feedthrough."""

    def __init__(self, path: str, work: str, feedthrough: bool = False):
        import fmpy
        from fmpy.fmi2 import FMU2Slave

        md = fmpy.read_model_description(path)
        self.md, self.feedthrough = md, feedthrough
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.inputs = [v.valueReference for v in md.modelVariables if v.causality == "input"]
        self.u = next(v.valueReference for v in md.modelVariables if v.causality == "output")
        self.ts = float(md.defaultExperiment.stepSize)
        self.slave = FMU2Slave(
            guid=md.guid,
            unzipDirectory=fmpy.extract(path, work),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName="ctl",
        )
        self.slave.instantiate()
        self.k = 0

    def set(self, **values) -> None:
        """Parameters by name (``controller.gain`` or ``controller_gain``: dots written as ``_`` pass too)."""
        names = {n.replace(".", "_").replace("[", "_").replace("]", ""): n for n in self.vr}
        refs = [self.vr.get(n, self.vr.get(names.get(n, ""), -1)) for n in values]
        self.slave.setReal(refs, [float(v) for v in values.values()])

    def start(self, y0, ref0=(), **params) -> None:
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        if params:
            self.set(**params)
        self.slave.setReal(self.inputs, [float(v) for v in (*y0, *ref0)])
        self.slave.exitInitializationMode()

    def step(self, y, ref=()) -> float:
        self.slave.setReal(self.inputs, [float(v) for v in (*y, *ref)])
        if self.feedthrough:
            u = self.slave.getReal([self.u])[0]
        self.slave.doStep(currentCommunicationPoint=self.k * self.ts, communicationStepSize=self.ts)
        if not self.feedthrough:
            u = self.slave.getReal([self.u])[0]
        self.k += 1
        return u

    def run(self, ys, refs=None, **params) -> np.ndarray:
        refs = [()] * len(ys) if refs is None else refs
        self.start(ys[0], refs[0], **params)
        return np.array([self.step(ys[k], refs[k]) for k in range(len(ys))])

    def close(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()
