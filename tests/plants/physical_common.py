"""What the physical-plant tests share: the example files, the symbols, importing a generated module."""

import importlib.util
import os

import numpy as np
import sympy

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
EXAMPLES = os.path.join(ROOT, "docs", "examples")
DATA = os.path.join(ROOT, "tests", "data", "physical")
DC, MAGLEV, EHA = (os.path.join(EXAMPLES, f"{n}.py") for n in ("dc_motor", "maglev", "eha_physical"))
FORMS = os.path.join(DATA, "forms.py")
X0 = {"dc": [0.0, 0.0, 0.0], "maglev": [0.01, 0.0, 0.7], "eha": [0.0, 0.0, 3e6, 4.69e6], "forms": [0.1] * 3}


def symbols(*names):
    """SymPy symbols as the chain form makes them (real)."""
    return [sympy.Symbol(n, real=True) for n in names]


def load_module(src, folder, name):
    """The source ``src`` written to ``folder/name.py`` and imported."""
    path = os.path.join(folder, f"{name}.py")
    with open(path, "w") as fh:
        fh.write(src)
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def eha_states(rng, n):
    """Random EHA states within its stroke and pressure range (x, xdot, P1, P2)."""
    return np.column_stack(
        [rng.uniform(-0.14, 0.14, n), rng.uniform(-0.5, 0.5, n), rng.uniform(1e5, 1.4e7, n), rng.uniform(1e5, 1.4e7, n)]
    )
