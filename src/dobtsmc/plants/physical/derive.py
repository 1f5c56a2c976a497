"""The chain form of eq. (33) derived from a physical plant file (input-output linearisation).

With the drift ``a(x) = F(x, 0, 0)`` and the input field ``b(x) = dF/du`` of the nominal
model (``w = 0``; F is checked affine in u, ``d^2F/du^2 = 0``, and jointly affine in the
disturbance inputs), the chain coordinates are ``z_1 = h``, ``z_{k+1} = L_a z_k + dz_k/dt``;
the relative degree ``r`` is the first k with ``L_b z_k != 0``; then ``f = L_a z_r + dz_r/dt``
and ``g = L_b z_r`` (eq. 33 with n = r: ``x_r' = f + g u + d_r``).  Each disturbance input
``w_j`` enters channel k with the coefficient ``(dz_k/dx)(dF/dw_j)`` (state dependent in
general, as the EHA's leakage term of eq. 47).  Parameters stay symbols: their values are
given at run time.

:func:`derive` caches the result by the file's text, in memory and on disk under the engine's
cache folder (:func:`dobtsmc.controllers.kernel.cache_dir`), so a second process derives nothing.
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
import tempfile
import time
from importlib import resources

import sympy

from ...errors import ConfigError
from . import inverse
from .chain import ChainForm, InChain
from .numeric import ZeroTest, evaluator, values
from .trace import KEY, SMOOTH_HINT, Traced, file_digest, load_plain, trace

__all__ = ["derive", "derive_traced", "clear_memory"]

_MEMORY: dict = {}
_CODE_FILES = ("trace.py", "derive.py", "inverse.py", "chain.py", "numeric.py", "names.py")


def derive(file: str) -> ChainForm:
    """The :class:`ChainForm` of the physical plant file ``file`` (cached by its text).

    Bad input is a :class:`~dobtsmc.errors.ConfigError` of one line naming the file and line.
    """
    path = os.path.abspath(os.fspath(file))
    if not os.path.isfile(path):
        trace(path)  # the one-line refusal of a missing file
    with open(path, "rb") as fh:
        key = _cache_key(fh.read())
    if key in _MEMORY:
        return _with_file(_MEMORY[key], path)
    chain = _load(key)
    if chain is None:
        chain = derive_traced(trace(path))
        _store(key, chain)
    _MEMORY[key] = chain
    return _with_file(chain, path)


def derive_traced(tr: Traced) -> ChainForm:
    """The derivation itself (no cache) from a traced file."""
    start = time.perf_counter()
    zt = ZeroTest(tr)
    _check_trace(tr)
    _check_affine(tr, zt)
    zero = {tr.u: 0, **{w: 0 for w in tr.w}}
    a = [e.xreplace(zero) for e in tr.F]
    b = [sympy.diff(e, tr.u).xreplace({w: 0 for w in tr.w}) for e in tr.F]
    zs, r, g = _chain(tr, a, b, zt)
    f = _lie(zs[-1], tr.x, a) + sympy.diff(zs[-1], tr.t)
    jac = tuple(tuple(sympy.diff(zk, s) for s in tr.x) for zk in zs)
    dfdw = [[sympy.diff(e, w) for w in tr.w] for e in tr.F]
    channels = tuple(
        tuple(sum((row[i] * dfdw[i][j] for i in range(len(tr.x))), sympy.Integer(0)) for j in range(len(tr.w)))
        for row in jac
    )
    _check_smooth(tr, [*zs, f, g, *(c for row in channels for c in row)])
    mismatched = tuple(k for k in range(r - 1) if any(not zt.vanishes(c) for c in channels[k]))
    labels = tr.labels or tuple(f"d{k}" for k in range(1, r + 1))
    if len(labels) != r:
        raise ConfigError(
            f"LABELS in {tr.where('LABELS')}", list(tr.labels), f"must name the {r} chain channels (r = {r})"
        )
    z = tuple(sympy.Symbol(f"x{k}", real=True) for k in range(1, r + 1))
    branches = _in_chain(tr, z, zs, f, g, channels)
    decl = {k: getattr(tr, k) for k in ("file", "digest", "states", "state_units", "input", "input_unit")}
    decl.update(
        {k: getattr(tr, k) for k in ("disturbances", "disturbance_units", "params", "limits", "scale", "lines")}
    )
    return ChainForm(
        **decl,
        labels=labels,
        x=tr.x,
        u=tr.u,
        w=tr.w,
        t=tr.t,
        p=tr.p,
        z=z,
        F=tr.F,
        h=tr.h,
        r=r,
        map=tuple(zs),
        jacobian=jac,
        f=f,
        g=g,
        channels=channels,
        mismatched=mismatched,
        time_varying=any(tr.t in zk.free_symbols for zk in zs),
        in_chain=branches,
        seconds=time.perf_counter() - start,
    )


def _lie(phi, x, field):
    return sum((sympy.diff(phi, s) * v for s, v in zip(x, field)), sympy.Integer(0))


def _chain(tr, a, b, zt) -> tuple:
    """``(z_1..z_r, r, g)``: the chain coordinates up to the first with ``L_b z_k != 0``."""
    zs = [tr.h]
    n = len(tr.x)
    for k in range(1, n + 1):
        lb = _lie(zs[-1], tr.x, b)
        if not zt.vanishes(lb):
            if k == 1:
                raise ConfigError(
                    KEY,
                    tr.where("output"),
                    f"the relative degree from {tr.input} to the output is 1 (the input acts on y' directly); "
                    "the chain form of eq. 33 needs r >= 2: choose an output the input reaches through a state",
                )
            return zs, k, lb
        if k < n:
            zs.append(_lie(zs[-1], tr.x, a) + sympy.diff(zs[-1], tr.t))
    raise ConfigError(
        KEY,
        tr.where("output"),
        f"the input {tr.input} never reaches the output (L_b L_a^(k-1) h = 0 for k = 1..{n}): the relative degree is undefined",
    )


def _check_smooth(tr, exprs) -> None:
    """No derivative of a non-smooth function (abs differentiated twice: a DiracDelta) in what the chain needs."""
    bad = (sympy.DiracDelta, sympy.Heaviside, sympy.Derivative, sympy.Subs)
    for e in exprs:
        if e.has(*bad):
            raise ConfigError(
                KEY,
                tr.where("dynamics"),
                "the chain form differentiates a non-smooth function (abs or a sign, differentiated to a step or an "
                f"impulse) in the first r derivatives of the output; {SMOOTH_HINT}",
            )


def _check_affine(tr, zt) -> None:
    """F affine in u (``d^2F/du^2 = 0``) and jointly affine in the disturbance inputs."""
    for i, e in enumerate(tr.F):
        du = sympy.diff(e, tr.u)
        if not zt.vanishes(sympy.diff(du, tr.u)):
            raise ConfigError(
                KEY,
                tr.where("dynamics"),
                f"dynamics is not affine in the input {tr.input} (d^2/d{tr.input}^2 of the equation of "
                f"{tr.states[i]} is not 0): the chain form needs F = a(x) + b(x)*{tr.input}",
            )
        for j, wj in enumerate(tr.w):
            dw = sympy.diff(e, wj)
            for wk in tr.w[j:]:
                if not zt.vanishes(sympy.diff(dw, wk)):
                    what = f"{wj}^2" if wk == wj else f"{wj}*{wk}"
                    raise ConfigError(
                        KEY,
                        tr.where("dynamics"),
                        f"dynamics is not affine in the disturbance input {wj} (a {what} term in the equation of "
                        f"{tr.states[i]}): each channel's disturbance is a coefficient times the input",
                    )


def _check_trace(tr) -> None:
    """The traced expressions equal the file's own Python values at the sample points.

    A branch the trace cannot see (``if omega:`` or ``if x == 0`` on a symbol is decided
    structurally, not by value) makes them differ.
    """
    mod = load_plain(tr.file)
    dyn = getattr(mod.dynamics, "py_func", mod.dynamics)
    out = getattr(mod.output, "py_func", mod.output)
    check = ZeroTest(tr, 4)
    args, points = check.args, check.points
    fn = evaluator(args, [*tr.F, tr.h])
    n, m = len(tr.x), len(tr.w)
    own_out = out.__code__.co_varnames[2 : out.__code__.co_argcount]
    for pt in points:
        xs, u, ws, t, ps = list(pt[:n]), pt[n], list(pt[n + 1 : n + 1 + m]), pt[n + 1 + m], pt[n + 2 + m :]
        kw = {q.name: v for q, v in zip(tr.params, ps)}
        sym = values(fn, pt)
        try:
            py = [float(v) for v in dyn(xs, u, ws, t, **kw)] + [float(out(xs, t, **{k: kw[k] for k in own_out}))]
        except Exception:  # noqa: BLE001 (a point outside the user's domain: not a verdict)
            continue
        if sym is None:
            continue
        for k, (a, b) in enumerate(zip(sym, py)):
            if not abs(a - b) <= 1e-9 * (abs(a) + abs(b)) + 1e-300:
                what = "output" if k == n else f"dynamics (the equation of {tr.states[k]})"
                raise ConfigError(
                    KEY,
                    tr.where("output" if k == n else "dynamics"),
                    f"{what} traced symbolically differs from its Python value ({a!r} vs {b!r}): it branches on a "
                    f"value the trace cannot see (if x:, if x == 0, ...); {SMOOTH_HINT}",
                )


def _in_chain(tr, z, zs, f, g, channels) -> tuple:
    """One :class:`InChain` per branch of the map's inverse."""
    branches = inverse.solve_states(tr.x, z, zs)
    eqs = [p - zk for p, zk in zip(zs, z)]
    out = []
    for known in branches:
        fz, gz = (inverse.in_z(e, known, eqs, tr.x) for e in (f, g))
        cz = tuple(tuple(inverse.in_z(c, known, eqs, tr.x) for c in row) for row in channels)
        missing = []
        for name, orig, got in (("f", f, fz), ("g", g, gz)):
            if got is None:
                deps = sorted(str(s) for s in orig.free_symbols & set(tr.x) if s not in known)
                missing.append(f"{name} depends on {', '.join(deps)}, which the chain state does not determine")
        if any(c is None for row in cz for c in row):
            missing.append("a disturbance coefficient depends on a state the chain state does not determine")
        recovered = tuple((tr.x.index(s), e) for s, e in known.items())
        out.append(InChain(tuple(sorted(recovered, key=lambda p: p[0])), fz, gz, cz, "; ".join(missing)))
    return tuple(out)


# ---------------------------------------------------------------------------- the cache


@functools.lru_cache(maxsize=1)
def _code_version() -> str:
    """The derivation's own code and SymPy's version: part of the cache key (a changed derivation derives again)."""
    h = hashlib.sha256(sympy.__version__.encode())
    pkg = resources.files("dobtsmc.plants.physical")
    for name in _CODE_FILES:
        h.update((pkg / name).read_bytes())
    return h.hexdigest()[:16]


def _cache_key(text: bytes) -> str:
    return hashlib.sha256(file_digest(text).encode() + _code_version().encode()).hexdigest()[:32]


def _cache_file(key: str) -> str:
    from ...controllers.kernel import cache_dir

    return os.path.join(cache_dir(), "physical", f"chain-{key}.pkl")


def _load(key: str):
    try:
        with open(_cache_file(key), "rb") as fh:
            chain = pickle.load(fh)  # our own cache folder, written by _store
    except (OSError, EOFError, pickle.UnpicklingError, AttributeError, ImportError, TypeError, ValueError):
        return None
    if not isinstance(chain, ChainForm):
        return None
    import dataclasses

    return dataclasses.replace(chain, origin="disk")


def _store(key: str, chain: ChainForm) -> None:
    target = _cache_file(key)
    try:
        os.makedirs(os.path.dirname(target), exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(target), suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            pickle.dump(chain, fh, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, target)
    except OSError:  # a read-only cache: derive again next time
        return


def _with_file(chain: ChainForm, path: str) -> ChainForm:
    if chain.file == path:
        return chain
    import dataclasses

    return dataclasses.replace(chain, file=path)


def clear_memory() -> None:
    """Forget the in-memory cache (the disk cache stays): what a new process sees."""
    _MEMORY.clear()
