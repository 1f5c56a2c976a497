"""Build (and cache) the compiled controller kernel for one structure and nominal plant.

The kernel module is :mod:`dobtsmc.controllers.core` with its ``# <layout>`` block
replaced by the constants of one :class:`~dobtsmc.controllers.layout.Layout` and the
binding of the plant's nominal model.  It depends on nothing else: not on the
disturbance expressions, not on the true plant's parameters, so changing either never
rebuilds the deployable controller.  The simulator's engine imports it and inlines its
functions; :class:`~dobtsmc.controllers.discrete.DiscreteController` calls them directly.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib.util
import json
import os
import sys
import tempfile
import threading
from importlib import resources
from types import ModuleType

from .. import linalg as design_linalg
from .._version import __version__
from .layout import Layout

__all__ = [
    "package_source",
    "imported_sources",
    "dependency_fingerprint",
    "replace_block",
    "cache_dir",
    "plant_binding",
    "kernel_source",
    "load_generated",
    "light_cache_loads",
    "skip_blas_probe",
    "load_kernel",
]


def package_source(rel: str) -> str:
    """Text of one of the package's own source files."""
    return (resources.files("dobtsmc") / rel).read_text()


def _module_file(module: str):
    """The package file (relative path) of a ``dobtsmc.*`` module, or ``None`` (a package's ``__init__``, or not ours).

    A package's ``__init__`` is left out: it defines no compiled function (the package top
    imports the whole library, so counting it would make every edit anywhere a recompile).
    """
    parts = module.split(".")
    if parts[0] != "dobtsmc" or len(parts) < 2:
        return None
    rel = "/".join(parts[1:]) + ".py"
    return rel if (resources.files("dobtsmc") / rel).is_file() else None


def _statements(tree: ast.AST):
    """Every statement of a parsed module, at any depth (imports are statements: the expressions, most of
    the tree, are never visited)."""
    todo = [tree]
    while todo:
        node = todo.pop()
        yield node
        for field in ("body", "orelse", "finalbody", "handlers", "cases"):
            block = getattr(node, field, None)
            if isinstance(block, list):
                todo.extend(block)


@functools.lru_cache(maxsize=256)
def _imported_modules(src: str, rel: str | None) -> frozenset:
    """Absolute names of the modules a source imports (``rel``: its package path, for relative imports)."""
    found = set()
    for node in _statements(ast.parse(src)):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                if rel is None:
                    continue
                base = ["dobtsmc", *rel.removesuffix(".py").split("/")[:-1]]
                base = base[: len(base) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            found.add(module)
            found |= {f"{module}.{a.name}" for a in node.names}  # `from pkg import module`
    return frozenset(found)


@functools.lru_cache(maxsize=64)
def imported_sources(src: str) -> tuple:
    """Every package file a module source imports, directly or through the files it imports (sorted).

    Cached by the text (each simulate builds the same kernel and engine source: parsing them
    every time would cost a run tens of milliseconds); the package's files do not change
    under a running process (an edit takes a new process, and a new key).
    """
    stored = _stored_closure(src)
    if stored is not None:
        return stored
    seen, todo = set(), [(src, None)]
    while todo:
        text, rel = todo.pop()
        for module in _imported_modules(text, rel):
            path = _module_file(module)
            if path is not None and path not in seen:
                seen.add(path)
                todo.append((package_source(path), path))
    found = tuple(sorted(seen))
    _store_closure(src, found)
    return found


def _closure_path(src: str) -> str:
    return os.path.join(cache_dir(), "closures", hashlib.sha256(src.encode()).hexdigest()[:24] + ".json")


def _stored_closure(src: str) -> "tuple | None":
    """The import closure of ``src`` found by an earlier process, if none of its files changed since.

    The closure is fixed by the texts of ``src`` and of the files in it (nothing else is read to
    find it), so while their hash is the one stored with it, it is still the closure; otherwise
    (or if the record is missing or unreadable) ``None``, and the sources are parsed again.
    Parsing them costs every short command about 40 ms.
    """
    try:
        with open(_closure_path(src)) as fh:
            rec = json.load(fh)
        files = tuple(rec["files"])
        if all(isinstance(f, str) for f in files) and _hash_files(files) == rec["hash"]:
            return files
    except (OSError, ValueError, KeyError, TypeError):
        pass
    return None


def _store_closure(src: str, files: tuple) -> None:
    path = _closure_path(src)
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(path), suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            json.dump({"files": list(files), "hash": _hash_files(files)}, fh)
        os.replace(tmp, path)
    except (OSError, ValueError):  # a read-only cache: parsed again next time
        pass


def _hash_files(files: tuple) -> str:
    """Hash of the package files ``files``: their paths and texts (a missing file: its path alone)."""
    h = hashlib.sha256()
    for rel in files:
        try:
            text = package_source(rel)
        except OSError:
            text = "\0missing"
        h.update(rel.encode() + b"\0" + text.encode())
    return h.hexdigest()


@functools.lru_cache(maxsize=64)
def dependency_fingerprint(src: str) -> str:
    """Hash of every package source that the generated module ``src`` imports (transitively).

    numba's cache checks only the file a function is defined in, so the generated module
    carries this hash: a change to any function it inlines yields a new module (and a fresh
    compile) instead of a stale cached binary.  The files are found by reading the imports
    (:func:`imported_sources`), not from a list, so a new module inlined into the kernel or
    the loop is covered the day it is imported.
    """
    h = hashlib.sha256()
    for rel in imported_sources(src):
        h.update(rel.encode() + b"\0" + package_source(rel).encode())
    return h.hexdigest()[:16]


def replace_block(src: str, tag: str, body: str) -> str:
    """``src`` with the lines between ``# <tag>`` and ``# </tag>`` replaced by ``body``."""
    start, end = f"# <{tag}>\n", f"# </{tag}>\n"
    i, j = src.index(start), src.index(end)
    return src[:i] + start + body + src[j:]


def cache_dir() -> str:
    """Folder for generated modules (``$DOBTSMC_CACHE_DIR`` or ``~/.cache/dobtsmc``)."""
    base = os.environ.get("DOBTSMC_CACHE_DIR") or os.path.join(os.path.expanduser("~"), ".cache", "dobtsmc")
    return os.path.join(base, f"engine-{__version__}")


# the names a physical plant file's generated module (plants/physical/emit.py) is bound under in the kernel
PHYSICAL_ALIASES = (
    "plant_canonical, plant_f, plant_g = canonical, f_nom, g_nom\n"
    "plant_rhs, plant_canonical_dot, plant_project = rhs, canonical_dot, project\n"
    "plant_jacobian, plant_f_phys, plant_g_phys = canonical_jacobian, f_phys, g_phys\n"
    "\n\n@njit(cache=True)\n"
    "def plant_g_along(xs, ts, pn, out):  # g of the physical states xs[k] at ts[k] (a run's singularity check)\n"
    "    for k in range(xs.shape[0]):\n"
    "        out[k] = g_phys(xs[k], ts[k], pn)\n"
)


def plant_binding(plant) -> str:
    """Source binding ``plant_canonical``, ``plant_f``, ``plant_g`` (and the adapter of a canonical plant, or the
    generated module of a physical plant file, as text: the module's functions are compiled with the kernel)."""
    if getattr(plant, "derived", False):
        return plant.compiled_source + "\n" + PHYSICAL_ALIASES
    if plant.kind == "physical":
        return (
            f"from {plant.module} import canonical as plant_canonical, f_nom as plant_f, "
            f"g_nom as plant_g, rhs as plant_rhs, canonical_dot as plant_canonical_dot, "
            f"project as plant_project\n"
        )
    adapter = replace_block(package_source("plants/canonical.py"), "plant", plant.user_binding())
    return (
        adapter + "\nplant_canonical, plant_f, plant_g = canonical, f_nom, g_nom\n"
        "plant_rhs, plant_canonical_dot, plant_project = rhs, canonical_dot, project\n"
    )


def kernel_source(layout: Layout, plant) -> str:
    """Source of the kernel module for one structure and plant."""
    core = package_source("controllers/core.py")
    body = replace_block(core, "layout", plant_binding(plant) + layout.python_constants())
    return f"# generated by dobtsmc {__version__} (sources {dependency_fingerprint(body)}); do not edit\n" + body


_LOADED: dict = {}
_LOADING = threading.RLock()  # threads that load the same module share one (and numba compiles it once)


def load_generated(prefix: str, src: str, key_extra: str = "") -> ModuleType:
    """Import (writing first if needed) a generated module; returns the module.

    The file name is a hash of the source, so concurrent workers and later processes
    share it and numba's cache beside it.
    """
    key = hashlib.sha256((src + key_extra).encode()).hexdigest()[:20]
    name = f"dobtsmc_{prefix}_{key}"
    with _LOADING:
        return _LOADED.get(name) or _load(name, src)


def _load(name: str, src: str):
    """Write (once, atomically) and import the module ``name`` of source ``src``."""
    folder = cache_dir()
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, f"{name}.py")
    if not os.path.exists(path):
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            fh.write(src)
        os.replace(tmp, path)  # atomic: concurrent workers never see half a file
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    light_cache_loads(mod)
    _LOADED[name] = mod
    return mod


def light_cache_loads(mod: ModuleType) -> None:
    """Load the cached machine code of ``mod``'s compiled functions without numba's context refresh.

    numba's ``load_overload`` first refreshes its target and typing contexts: it imports and
    installs every registry of implementations (numpy's, unicode, typed containers...), about
    0.25 s of CPU in every short command, although a cached function needs none of them (they
    serve the typing and lowering of a *compile*, and a compile refreshes the contexts itself).
    Here a cache load only starts numba's runtime (NRT, whose symbols the loaded code links
    against) and reads the cache; a cache miss (a compile follows) first skips the BLAS probe
    (:func:`skip_blas_probe`).  Any other numba object is left as numba made it.
    """
    try:
        from numba.core.caching import FunctionCache
        from numba.core.registry import CPUDispatcher
        from numba.core.runtime import rtsys
    except ImportError:  # pragma: no cover - another numba layout: keep numba's own path
        return

    def light(cache, sig, target_context):
        rtsys.initialize(target_context)
        data = cache._load_overload(sig, target_context)
        if data is None:  # a compile follows
            skip_blas_probe()
        return data

    for obj in vars(mod).values():
        c = getattr(obj, "_cache", None) if isinstance(obj, CPUDispatcher) else None
        if type(c) is FunctionCache and "load_overload" not in vars(c):
            c.load_overload = functools.partial(light, c)


light_cache_loads(design_linalg)  # the design's linear algebra (Kalman estimator, prefilter) loads the same way


def skip_blas_probe() -> None:
    """Start numba's array support without importing scipy.linalg (about 0.3 s of a compile).

    When its array implementations load (numba's context refresh, before any compile), numba
    imports ``numba.np.arraymath``, which probes for a BLAS by importing
    ``scipy.linalg.cython_blas`` (for ``np.dot``, which the engine never uses).  With scipy
    installed the answer is known, so the probe is skipped here; compiling an ``np.dot``
    still imports scipy and checks it (``numba.np.linalg``).
    """
    if "numba.np.arraymath" in sys.modules:
        return
    if importlib.util.find_spec("scipy") is None:  # let numba find out (and say) that there is no BLAS
        return
    from numba.np import linalg

    real = linalg.ensure_blas
    linalg.ensure_blas = lambda: None
    try:
        import numba.np.arraymath  # noqa: F401
    finally:
        linalg.ensure_blas = real


def load_kernel(layout: Layout, plant) -> ModuleType:
    """The compiled kernel module for ``layout`` and ``plant`` (its nominal model only)."""
    return load_generated("kernel", kernel_source(layout, plant), plant.digest())
