"""One definition of what crosses the kernel boundary: the parameter rows of controllers/params.py."""

import where  # tests/where.py: the tests folder and the repository
import json
import re
import shutil
import subprocess
import sys
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from dobtsmc import load_scenario
from dobtsmc.controllers.params import PARAMS, REQUIRED, SLOTS, toml_value
from dobtsmc.controllers.spec import DEFAULT_KEYS, ControllerSpec
from dobtsmc.errors import ConfigError
from dobtsmc.scenario import OVERRIDE_KEYS, resolve
from dobtsmc.scenario.docs import key_tables

ROOT = Path(where.ROOT)


def _get(data, key):
    for part in key.split("."):
        if not isinstance(data, dict) or part not in data:
            return None
        data = data[part]
    return data


def test_the_key_tables_in_the_docs_are_the_rows():
    # every key of docs/scenarios.md, the controller's rows among them, is written from the rows
    text = (ROOT / "docs" / "scenarios.md").read_text()
    block = re.search(r"<!-- keys: begin -->\n(.*?)<!-- keys: end -->", text, re.S)
    assert block and block.group(1) == key_tables(resolve("numerical", []))
    for p in PARAMS:
        if p.scenario:
            assert f"| `{p.key}` |" in block.group(1) and p.doc in block.group(1), p.key


def test_the_numerical_toml_sets_each_defaulted_key_to_its_default():
    # the base scenario may repeat a default (to carry the comment that records a choice): it must be the row's
    data = tomllib.loads((resources.files("dobtsmc") / "scenarios" / "numerical.toml").read_text())
    for p in PARAMS:
        value = _get(data, p.key)
        if p.scenario and p.default is not REQUIRED and value is not None:
            assert value == toml_value(p.default), p.key


def test_a_key_left_out_of_a_scenario_takes_the_row_default():
    data = resolve("numerical", [])
    sc = load_scenario({k: v for k, v in data.items() if k != "observer"} | {"observer": {}})
    spec = sc.spec("dobtsmc")
    for p in PARAMS:
        if p.key.startswith("observer.") and p.key.count(".") == 2:
            assert getattr(spec, p.field) == getattr(load_scenario("numerical").spec("dobtsmc"), p.field), p.key


def test_override_keys_and_error_keys_come_from_the_rows():
    # the rows marked override are the ones a controller's own table takes (the keys of 20a8ae1)
    assert set(OVERRIDE_KEYS) == {"c", "alpha", "T", "gain", "sign", "sign_lag", "compensate_matched", "feedback"}
    assert DEFAULT_KEYS["compensate"] == "controller.compensate_matched" and DEFAULT_KEYS["Ts"] == "sim.dt"
    with pytest.raises(ConfigError, match=r"controller\.esosmc\.sign_lag"):
        load_scenario("numerical", ["controller.esosmc.sign_lag=0"])
    with pytest.raises(ConfigError, match=r"observer\.dob2\.mu"):
        load_scenario("numerical", ["observer.dob2.mu=[1, 2]"])


def test_every_slot_is_documented_and_every_field_checked():
    assert len({s.name for s in SLOTS}) == len(SLOTS) and all(s.doc for s in SLOTS)
    fields = {f for f in ControllerSpec.__dataclass_fields__}
    assert {p.field for p in PARAMS} <= fields
    assert all(f"``{p.key}``" in ControllerSpec.__doc__ for p in PARAMS)


_DUMMY = """    Param("dummy", "controller.dummy", _positive, 0.5, override=True, slot="DUMMY", doc="a parameter of the test"),
"""
_PROBE = r"""
import json
from dobtsmc import load_scenario
from dobtsmc.controllers.kernel import kernel_source
from dobtsmc.export.cexport import translate
from dobtsmc.scenario import resolve
from dobtsmc.scenario.docs import key_tables
sc = load_scenario("numerical", ["controller.dobtsmc.dummy=0.25"])
spec, eso = sc.spec("dobtsmc"), sc.spec("esosmc")
k = spec.layout.constants()
src = kernel_source(spec.layout, sc.plant)
print(json.dumps({
    "spec": [spec.dummy, eso.dummy],
    "p": spec.params()[k["P_DUMMY"]],
    "kernel": [line for line in src.splitlines() if line.startswith("P_DUMMY")],
    "docs": "| `controller.dummy` |" in key_tables(resolve("numerical", [])),
    "doc": "controller.dummy" in type(spec).__doc__,
    "c": "controller.dummy = 0.25" in translate(sc, "dobtsmc")[1],
    "size": k["P_SIZE"],
}))
try:
    load_scenario("numerical", ["controller.dummy=-1"])
except Exception as exc:
    print(json.dumps(str(exc)))
"""


def test_a_new_parameter_is_one_row(tmp_path):
    # a copy of the package with one row added to PARAMS (and nothing else): the key is accepted in the
    # scenario (shared and per controller), checked, stored in the spec, given a kernel slot and constant,
    # written into p, the C comment, the spec's docstring and the key table of the docs
    pkg = tmp_path / "dobtsmc"
    shutil.copytree(ROOT / "src" / "dobtsmc", pkg, ignore=shutil.ignore_patterns("__pycache__"))
    params = pkg / "controllers" / "params.py"
    text = params.read_text()
    end = text.index(")\n# fmt: on", text.index("PARAMS = ("))
    params.write_text(text[:end] + _DUMMY + text[end:])
    env = {"PYTHONPATH": str(tmp_path), "DOBTSMC_CACHE_DIR": str(tmp_path / "cache"), "PATH": "/usr/bin:/bin"}
    proc = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, env=env, check=True)
    got, err = (json.loads(line) for line in proc.stdout.splitlines())
    assert got["spec"] == [0.25, 0.5] and got["p"] == 0.25
    before = load_scenario("numerical").spec("dobtsmc").layout.constants()["P_SIZE"]
    assert got["kernel"] == [f"P_DUMMY = {before}"] and got["size"] == before + 1  # a slot after the others
    assert got["docs"] and got["doc"] and got["c"]
    assert "controller.dummy" in err and "-1" in err


# ----------------------------------------------------------------------------- signals and units
# The EHA's units, written from the equations (docs/architecture.md has the reasons): canonical x1..x3
# are position, velocity, acceleration (eq. 46); d_i enters x_i' (units of x_i per s); the DOB's z_j of
# channel i is d_i^(j-2) (z1 ~ x_i, eq. 34); eq. (32)'s z4..z6 are x3, d2, d2'; the output chain
# estimates y = x1 and its derivatives, then D ~ y''' and D'; sigma ~ x3'; int q dt ~ x3; v ~ u per s.
EHA_UNITS = {
    "t": "s", "x1": "m", "x2": "m/s", "x3": "m/s^2", "plant_x": "m", "plant_xdot": "m/s", "plant_P1": "Pa",
    "plant_P2": "Pa", "u": "V", "un": "m/s^3", "v": "m/s^4", "sigma": "m/s^3", "sgn_used": "1", "sigma_est": "m/s^3",
    "d_x1": "m/s", "d1": "m/s^2", "d2": "m/s^3", "d1_hat": "m/s^2", "z1_ch2": "m/s", "z2_ch2": "m/s^2",
    "z3_ch2": "m/s^3", "z4_ch2": "m/s^4", "Z1_ch2": "m/s", "Z2_ch2": "m/s^2", "z4_ch3": "m/s^2",
    "z5_ch3": "m/s^3", "z6_ch3": "m/s^4", "yhat_d0": "m", "yhat_d1": "m/s", "yhat_d2": "m/s^2",
    "Dhat": "m/s^3", "Dhat_d1": "m/s^4", "h_integral": "m/s^2",
}  # fmt: skip
_EHA_RUNS = [[], ["controller.sign=exact"], ["controller.sign=observer"], ["controller.compensate_matched=true"]]
_EHA_RUNS += [["controller.feedback=output"], ["controller.feedback=output", "controller.sign=observer"]]


def _units(scenario, controller):
    from dobtsmc.sim.engine import signal_names
    from dobtsmc.sim.result import SimulationResult

    names = signal_names(scenario, scenario.spec(controller))
    return SimulationResult(np.zeros((1, 1 + len(names))), names, controller, scenario.data).units


def test_every_recorded_eha_signal_has_the_unit_of_its_equation():
    seen = set()
    for sets in _EHA_RUNS:
        sc = load_scenario("eha", sets + ["controller.esosmc.feedback=state"])
        for c in ("tsmc", "esosmc", "dobtsmc"):
            units = _units(sc, c)
            seen |= set(units)
            assert units == {k: EHA_UNITS[k] for k in units}, (sets, c)
    assert seen == set(EHA_UNITS)  # every row of the list is recorded somewhere


def test_the_unit_table_in_the_docs_is_the_list():
    text = (ROOT / "docs" / "architecture.md").read_text()
    block = text[text.index("<!-- units: begin -->") : text.index("<!-- units: end -->")]
    documented = {}
    for line in block.splitlines()[3:]:
        names, units = (re.findall(r"`([^`]+)`", cell) for cell in line.split("|")[1:3])
        documented.update(zip(names, units, strict=True))
    assert documented == EHA_UNITS


def test_a_plant_without_units_is_dimensionless():
    sc = load_scenario("numerical", ["controller.sign=observer"])
    units = _units(sc, "dobtsmc")
    assert units.pop("t") == "s" and set(units.values()) == {"1"} and "z4_ch2" in units


def test_python_control_names_every_state_in_use():
    # 20a8ae1 named eq. (32)'s states s3..s5_unused there (it did not pass the second observer)
    spec = load_scenario("numerical", ["controller.sign=observer"]).spec("dobtsmc")
    names = spec.all_state_names()
    assert names[:7] == ["z1_ch1", "z2_ch1", "z3_ch1", "z4_ch2", "z5_ch2", "z6_ch2", "h_integral"]
    assert not [n for n in names if "unused" in n]
    eso = load_scenario("numerical").spec("esosmc").all_state_names()
    assert eso[:4] == ["Z1_ch1", "Z2_ch1", "s2_unused", "s3_unused"]  # the ESO uses 2 of the N slots


# ----------------------------------------------------------------------------- the cache key
_KEY_PROBE = r"""
import sys
from dobtsmc import load_scenario
from dobtsmc.controllers.kernel import imported_sources, kernel_source
from dobtsmc.sim.codegen import engine_source
sc = load_scenario("eha")
src = kernel_source(sc.spec("dobtsmc").layout, sc.plant)
print(src.splitlines()[0])
print(" ".join(imported_sources(src)))
print(engine_source("k", sc.plant, None).splitlines()[0])
"""


def test_the_cache_key_follows_what_the_kernel_imports(tmp_path):
    # a new module imported by an inlined file (here _math.py) is part of the key the day it is imported;
    # 20a8ae1 hashed a hand-kept list, so a change to such a module kept the stale compiled binary
    pkg = tmp_path / "dobtsmc"
    shutil.copytree(ROOT / "src" / "dobtsmc", pkg, ignore=shutil.ignore_patterns("__pycache__"))
    (pkg / "_extra.py").write_text("SCALE = 1.0\n")
    math_py = pkg / "_math.py"
    math_py.write_text(
        math_py.read_text().replace("import math\n", "import math\n\nfrom ._extra import SCALE  # noqa: F401\n", 1)
    )
    env = {"PYTHONPATH": str(tmp_path), "DOBTSMC_CACHE_DIR": str(tmp_path / "cache"), "PATH": "/usr/bin:/bin"}

    def probe():
        out = subprocess.run([sys.executable, "-c", _KEY_PROBE], capture_output=True, text=True, env=env, check=True)
        return out.stdout.splitlines()

    head, files, engine = probe()
    assert "_extra.py" in files.split() and {"_math.py", "observers/dob.py", "plants/eha.py"} <= set(files.split())
    (pkg / "_extra.py").write_text("SCALE = 2.0\n")
    head2, _, engine2 = probe()
    assert head2 != head and engine2 != engine  # a new key: a fresh compile, not the stale binary
    (pkg / "report" / "claims.py").write_text((pkg / "report" / "claims.py").read_text() + "\n# an edit\n")
    assert probe()[0] == head2  # a file the kernel does not import leaves the key alone
