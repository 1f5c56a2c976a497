"""The derived chain form as formulas (``dobtsmc show``), so an engineer can check it against their own."""

from __future__ import annotations

import os

import sympy

__all__ = ["describe"]


def _text(e) -> str:
    return "0" if e == 0 else sympy.sstr(e)


def _lumped(chain, row) -> str:
    terms = [c * w for c, w in zip(row, chain.w) if c != 0]
    return _text(sympy.Add(*terms)) if terms else "0"


def describe(chain, branch: int | None = None) -> str:
    """The map, f, g and each disturbance's channel coefficients of ``chain``, one formula a line.

    ``branch``: the branch of the map's inverse to show f and g of the chain state on (all when None).
    """
    n, r = len(chain.x), chain.r
    internal = f"{n - r} internal state{'s' * (n - r > 1)}" if n > r else "no internal dynamics"
    out = [
        f"# chain form of {os.path.basename(chain.file)} (eq. 33, derived): relative degree r = {r} from "
        f"{chain.input} to the output, {n} states, {internal}",
        f"# y = {_text(chain.h)}",
    ]
    out += [f"x{k + 1} = {_text(e)}" for k, e in enumerate(chain.map)]
    out += [f"x{r}' = f + g*{chain.input} + {chain.labels[-1]}", f"f = {_text(chain.f)}", f"g = {_text(chain.g)}"]
    if chain.w:
        out.append(f"# lumped disturbances, x_k' = x_(k+1) + d_k (disturbance inputs {', '.join(map(str, chain.w))}):")
        out += [f"{chain.labels[k]} = {_lumped(chain, row)}" for k, row in enumerate(chain.channels)]
        channels = ", ".join(str(k + 1) for k in chain.mismatched) or "none"
        out.append(f"# mismatched channels (observed by default): {channels}")
    shown = range(len(chain.in_chain)) if branch is None else [branch]
    for b in shown:
        br = chain.in_chain[b]
        tag = f" (branch {b + 1} of {len(chain.in_chain)})" if len(chain.in_chain) > 1 else ""
        rec = ", ".join(f"{chain.x[i]} = {_text(e)}" for i, e in br.recovered) or "none"
        out.append(f"# in the chain state{tag}: {rec}")
        if br.f is not None:
            out.append(f"f = {_text(br.f)}")
        if br.g is not None:
            out.append(f"g = {_text(br.g)}")
        if br.missing:
            out.append(f"# not in the chain state: {br.missing}")
    return "\n".join(out)
