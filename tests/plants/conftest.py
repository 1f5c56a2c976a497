import os

import pytest
from physical_common import DC, EHA, FORMS, MAGLEV, X0, load_module


@pytest.fixture(autouse=True)
def _own_cache(tmp_path_factory, monkeypatch):
    """Every physical-plant test derives into a cache of the session's own (never the user's)."""
    monkeypatch.setenv("DOBTSMC_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "cache"))


@pytest.fixture(scope="module")
def compiled(tmp_path_factory):
    """``name -> (chain, source, imported module)``: the generated plant module of each example, compiled once."""
    from dobtsmc.plants.physical import choose_branch, derive, emit_module

    folder = str(tmp_path_factory.mktemp("gen"))
    out = {}
    for name, file in (("dc", DC), ("maglev", MAGLEV), ("eha", EHA), ("forms", FORMS)):
        chain = derive(file)
        branch = choose_branch(chain, X0[name], chain.nominal)
        src = emit_module(chain, branch, strict=name != "forms")  # forms: its map cannot be inverted
        out[name] = (chain, src, load_module(src, folder, f"gen_{name}_{chain.digest[:8]}_{os.getpid()}"))
    return out
