"""The layers of docs/architecture.md, enforced: no module imports one of a higher layer.

The graph is the static one of tests/test_imports.py (benchmarks/code_shape.py), module-level and lazy
imports both.  Inside a layer any import is allowed (test_imports forbids the cycles).  A package's
``__init__`` is its public face and re-exports what it likes: ``dobtsmc/__init__.py`` (the package top) is
above every layer, a sub-package's ``__init__`` sits in its package's layer.
"""

import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import test_imports  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
LAYERS = {  # module prefix -> layer (docs/architecture.md, "Layers")
    "dobtsmc.errors": 1, "dobtsmc.validate": 1, "dobtsmc._io": 1, "dobtsmc._math": 1, "dobtsmc.expr": 1,
    "dobtsmc._version": 1, "dobtsmc.outdir": 1, "dobtsmc.linalg": 1,
    "dobtsmc.plants": 2, "dobtsmc.observers": 2, "dobtsmc.controllers": 2, "dobtsmc.sensors": 2,
    "dobtsmc.scenario": 3, "dobtsmc.scenarios": 3,
    "dobtsmc.sim": 4,
    "dobtsmc.analysis": 5, "dobtsmc.plotting": 5, "dobtsmc.studies": 5, "dobtsmc.tunes": 5,
    "dobtsmc.runner": 6, "dobtsmc.report": 6, "dobtsmc.export": 6, "dobtsmc.interop": 6,
    "dobtsmc.cli": 7,
    "dobtsmc": 8,  # the package top: imports what it offers
}  # fmt: skip


def layer(module: str) -> int:
    parts = module.split(".")
    for k in range(len(parts), 0, -1):
        if ".".join(parts[:k]) in LAYERS:
            return LAYERS[".".join(parts[:k])]
    raise KeyError(f"{module}: in no layer of LAYERS (add it, and to docs/architecture.md)")


def upward(graph: dict) -> list:
    """``(importer, imported)`` pairs where the imported module is in a higher layer."""
    return sorted((m, t) for m, ts in graph.items() for t in ts if layer(t) > layer(m))


def test_no_import_goes_up():
    _, _, top, lazy = test_imports._graphs()
    assert upward({m: top[m] | lazy[m] for m in top}) == []


def test_the_layer_check_finds_an_upward_import():
    assert upward({"dobtsmc.scenario": {"dobtsmc.sim.engine", "dobtsmc.errors"}}) == [
        ("dobtsmc.scenario", "dobtsmc.sim.engine")
    ]
    assert upward({"dobtsmc.sim.codegen": {"dobtsmc.controllers.kernel"}}) == []


def test_every_module_has_a_layer_and_the_docs_list_the_layers():
    _, mods, _, _ = test_imports._graphs()
    for m in mods:
        layer(m)
    text = (ROOT / "docs" / "architecture.md").read_text()
    listed = text[text.index("## Layers") : text.index("## Where a change goes")]
    for prefix, k in LAYERS.items():
        if (
            k <= 7
            and prefix.count(".") == 1
            and prefix not in ("dobtsmc.scenarios", "dobtsmc.studies", "dobtsmc.tunes")
        ):
            name = prefix.split(".")[1]
            assert re.search(rf"^{k}\. .*`{re.escape(name)}(/|\.py)`", listed, re.M), (prefix, k)
