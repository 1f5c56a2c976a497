"""The compiled engine of a plant file is keyed by the file's text, not by its path.

The same text in two folders (under two names) is one kernel and one engine, compiled once; a
changed text is a new one.  (Keyed by the path, a test's plant file written into a fresh
temporary folder compiled afresh on every run.)
"""

import where  # tests/where.py: the tests folder and the repository
import os
import shutil

import numpy as np

from dobtsmc import load_scenario, simulate
from dobtsmc.controllers.kernel import cache_dir, kernel_source, load_kernel
from dobtsmc.sim.codegen import engine_source, load_engine

DATA = os.path.join(where.TESTS, "data")
SHORT = ["sim.t_end=0.05"]


def _copy(folder, name, text=None):
    """tests/data/arm.toml with its plant file as ``folder/name`` (``text``: another text in it)."""
    folder.mkdir()
    if text is None:
        shutil.copy(os.path.join(DATA, "arm.py"), folder / name)
    else:
        (folder / name).write_text(text)
    (folder / "arm.toml").write_text(open(os.path.join(DATA, "arm.toml")).read().replace('"arm.py"', f'"{name}"'))
    return load_scenario(str(folder / "arm.toml"), SHORT)


def test_the_same_plant_text_is_one_engine_anywhere_and_another_text_a_new_one(tmp_path):
    here = load_scenario(os.path.join(DATA, "arm.toml"), SHORT)
    a = _copy(tmp_path / "a", "arm.py")
    b = _copy(tmp_path / "b", "other_name.py")
    changed = open(os.path.join(DATA, "arm.py")).read().replace("9.81 / l", "9.80 / l")
    c = _copy(tmp_path / "c", "arm.py", changed)
    assert a.plant.file != b.plant.file != here.plant.file
    layout = a.spec("dobtsmc").layout
    # the generated sources name no path: the same text, the same sources (the same files in the cache)
    for sc in (a, b):
        assert kernel_source(layout, sc.plant) == kernel_source(layout, here.plant)
        assert str(tmp_path) not in kernel_source(layout, sc.plant)
    assert kernel_source(layout, c.plant) != kernel_source(layout, a.plant)
    assert engine_source("k", c.plant, None) == engine_source("k", a.plant, None)  # (the kernel's name differs)
    engines = {k: load_engine(sc, layout)[0] for k, sc in (("here", here), ("a", a), ("b", b), ("c", c))}
    assert engines["a"] is engines["b"] is engines["here"]  # one module: one compile, in this process or any
    assert engines["c"] is not engines["a"] and engines["c"].__name__ != engines["a"].__name__
    names = {os.path.basename(engines[k].__file__) for k in engines}
    assert len(names) == 2 and all(os.path.isfile(os.path.join(cache_dir(), n)) for n in names)
    # each kernel runs its own text: the changed file's f, not the first one's
    ka, kb, kc = (load_kernel(layout, sc.plant) for sc in (a, b, c))
    assert ka is kb and kc is not ka
    x = np.array([0.5, 0.2])
    assert ka._uf_py(x, 0.0) == kb._uf_py(x, 0.0) != kc._uf_py(x, 0.0)
    assert kc._uf_py(x, 0.0) == -(9.80 / 0.5) * np.sin(0.5) - 0.1 / (0.5 * 0.5 * 0.5) * 0.2
    # the folders' runs are the same bits, one compiled run function serving both
    ra, rb = simulate(a, "dobtsmc"), simulate(b, "dobtsmc")
    np.testing.assert_array_equal(ra.data, rb.data)
    assert len(engines["a"].run.signatures) == 1


def test_an_edited_plant_file_is_loaded_as_the_text_its_kernel_was_written_for(tmp_path):
    # the kernel imports the plant's module by its text's hash: the text read when the source was written,
    # even if the file changes before the import
    from dobtsmc.plants.base import load_user_plant

    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "p.py").write_text("def f(x, t):\n    return -4.0 * x[0]\n\n\ndef g(x, t):\n    return 1.0\n")
    (tmp_path / "a" / "p.toml").write_text('[plant]\nmodel = "user"\nfile = "p.py"\nx0 = [0.5, 0.0]\n')
    a = load_scenario(str(tmp_path / "a" / "p.toml"))
    layout = a.spec("dobtsmc").layout
    kernel_source(layout, a.plant)
    digest = a.plant.digest()
    (tmp_path / "a" / "p.py").write_text("def f(x, t):\n    return -5.0 * x[0]\n\n\ndef g(x, t):\n    return 1.0\n")
    mod = load_user_plant(digest)
    assert mod.f(np.array([1.0, 0.0]), 0.0) == -4.0
    assert mod.__file__ == str(tmp_path / "a" / "p.py")
