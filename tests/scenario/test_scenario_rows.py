"""Every scenario key is a row (name, type, default, unit rule, meaning, validation), and the modules read
typed sections, not the raw tables."""

import where  # tests/where.py: the tests folder and the repository
import ast
import dataclasses
import tomllib
from importlib import resources
from pathlib import Path

import pytest

from dobtsmc import load_scenario
from dobtsmc.errors import ConfigError
from dobtsmc.scenario import ROWS, Sections, builtin_names, plant_of, read_sections, resolve
from dobtsmc.scenario import rows
from dobtsmc.scenario.merge import context

ROOT = Path(where.ROOT)
SRC = ROOT / "src" / "dobtsmc"


def _leaves(tree, prefix=""):
    for k, v in tree.items():
        if isinstance(v, dict) and v:
            yield from _leaves(v, f"{prefix}{k}.")
        elif not isinstance(v, dict):
            yield f"{prefix}{k}"


def _toml(package, name):
    return tomllib.loads((resources.files(package) / name).read_text())


def test_every_row_is_complete():
    assert len({k.name for k in ROWS}) == len(ROWS)
    for k in ROWS:
        assert k.type and k.unit and k.doc and k.stage in rows.STAGES, k.name
        assert k.section in ("",) + rows.SECTIONS, k.name
        for part in ("<", ">"):
            assert k.name.count(part) == sum(k.name.count(p) for p in rows.PATTERNS), k.name


@pytest.mark.parametrize("name", builtin_names())
def test_every_key_of_a_builtin_scenario_has_its_row(name):
    # the file as written and the scenario as resolved (every key the built-ins give, defaults filled in)
    data = resolve(name)
    plant = plant_of(data)
    raw = _toml("dobtsmc.scenarios", f"{name}.toml")
    for key in set(_leaves(data)) | set(_leaves(raw)):
        assert rows.find(key, plant) is not None, key


def _study_keys(raw):
    """The scenario keys a study or tuning recipe names: [set], [grid], [[random]], [[space]], [[start]],
    [robustness] and the summary's and plots' keys (a key's ":kind" and "[i]" dropped)."""
    keys = list(raw.get("set", {})) + list(raw.get("grid", {})) + [a["key"] for a in raw.get("random", [])]
    keys += [s["key"] for s in raw.get("space", [])] + [k for s in raw.get("start", []) for k in s]
    rob = raw.get("robustness", {})
    keys += list(rob.get("grid", {})) + [a["key"] for a in rob.get("random", [])]
    for part in ("terms", "constraints"):
        keys += [k for t in raw.get("objective", {}).get(part, []) for k in t.get("where", {})]
    keys += raw.get("summary", {}).get("by", []) + [p for p in raw.get("plots", {}).get("params", [])]
    return {k.split(":")[0].split("[")[0] for k in keys if not k.startswith("plant_dev.")}


@pytest.mark.parametrize(
    "package,name",
    [("dobtsmc.studies", p.name) for p in (SRC / "studies").glob("*.toml")]
    + [("dobtsmc.tunes", p.name) for p in (SRC / "tunes").glob("*.toml")],
)
def test_every_scenario_key_of_a_study_and_a_recipe_has_its_row(package, name):
    raw = _toml(package, name)
    plant = plant_of(resolve(raw["base"]))
    keys = _study_keys(raw)
    assert keys
    for key in keys:
        assert rows.find(key, plant) is not None, (name, key)


@pytest.mark.parametrize("name", builtin_names())
def test_the_builtins_set_every_key_but_the_optional_ones(name):
    # what a file and --set may name (rows.key_tree) is what the resolved built-in holds, plus the keys a
    # scenario may leave out (no default: reference.*, controller.<kind>.<key>, plant.params.<param>)
    data = resolve(name)
    plant = plant_of(data)
    tree = set(_leaves(rows.key_tree(plant)))
    optional = {k for k in tree if rows.default_of(k, plant) is rows.ABSENT}
    assert set(_leaves(data)) <= tree
    assert tree - set(_leaves(data)) <= optional, sorted(tree - set(_leaves(data)) - optional)


def test_a_pattern_row_fills_in_the_plants_names():
    eha = plant_of(resolve("eha"))
    keys = rows.expand(eha)
    assert keys["plant.nominal.beta_e"].name == "plant.nominal.<param>"
    assert keys["disturbance.delta31_on"].name == "disturbance.<input>_on"
    assert keys["controller.esosmc.sign_lag"].name == "controller.<kind>.<key>"
    assert keys["plant.x0.P2"].name == "plant.x0.<state>"
    assert "plant.file" not in keys and "disturbance.d1" not in keys and "plant.nominal.zz" not in keys
    user = context("user", {"n": 3})
    assert {"plant.file", "plant.n", "disturbance.d3"} <= set(rows.expand(user))
    assert rows.default_of("plant.variance.m", eha) == eha.params[0].variance  # the declared one
    assert rows.default_of("noise.level", eha) == [0.0] * 4 and rows.default_of("sim.dt", eha) is rows.REQUIRED


def test_a_controller_row_is_the_params_row():
    from dobtsmc.controllers.params import PARAMS

    for p in PARAMS:
        if p.scenario:
            k = rows.row(p.key)
            assert k.controller is p and p.doc in k.doc and k.stage == "specs", p.key


def test_x0_may_be_a_table_by_state_name():
    sc = load_scenario("eha", [("plant.x0", {"x": 0.05, "xdot": 0.0, "P1": 1919938.88, "P2": 3.0e6})])
    assert list(sc.x0) == list(load_scenario("eha").x0)
    with pytest.raises(ConfigError, match=r"plant\.x0 = .*a table of every state \(x, xdot, P1, P2\)"):
        load_scenario("eha", [("plant.x0", {"x": 0.05})])


def test_the_plants_limits_come_from_its_model():
    from dobtsmc.plants.registry import EHA
    from dobtsmc.plants.eha import P_MAX, STROKE

    assert [(lim.state, lim.low, lim.high) for lim in EHA.limits] == [
        ("x", -STROKE, STROKE),
        ("P1", 0.0, P_MAX),
        ("P2", 0.0, P_MAX),
    ]
    with pytest.raises(ConfigError, match=r"plant\.x0 = .*x = x0\[0\] must lie within \+-0\.15 m \(stroke\)"):
        load_scenario("eha", ["plant.x0=[0.2, 0, 2e6, 3e6]"])
    with pytest.raises(ConfigError, match=r"P2 = x0\[3\] must lie within \[0, 1\.5e\+07\] Pa \(relief valve\)"):
        load_scenario("eha", ["plant.x0=[0.05, 0, 2e6, 1.6e7]"])
    load_scenario("numerical", ["plant.x0=[100.0, -100.0]"])  # no limits declared: any finite x0
    for path in [*(SRC / "scenario").glob("*.py"), SRC / "plants" / "registry.py"]:
        assert "eha-v1" not in path.read_text(), path  # the model declares its limits: no module names it


def test_read_sections_gives_the_typed_sections_of_stored_data():
    sc = load_scenario("eha-steps")
    sec = read_sections(sc.data)
    assert isinstance(sec, Sections) and sec == sc.sections
    assert sec.sim.nsteps == sc.nsteps and sec.reference.steps[0] == (1.0, 0.05) and sec.reference.bandwidth == 5.0
    assert sec.plant.channels == (1,) and sec.plant.x0 == tuple(sc.x0) and sec.noise.std == tuple(sc.noise_std)
    assert sec.controller.value("controller.c", "esosmc") == [8000.0, 1200.0, 60.0]  # as written
    assert sec.controller.value("controller.c", "dobtsmc") == [315.6, 500.0, 270.0]  # the shared one
    assert sec.metrics.window == () and sec.metrics.settle_until is None
    with pytest.raises(dataclasses.FrozenInstanceError):
        sec.sim.dt = 1.0


# ----------------------------------------------------------------------------- no raw tables outside
SECTIONS = set(rows.SECTIONS)
NOT_SCENARIO = {  # dicts keyed by the same words that are not a scenario's
    ("report/reproduce.py", "sec"),  # a report section
    ("sim/result.py", "attrs"),  # a result file's attributes
    ("analysis/study/summary.py", "row"),  # a summary row
    ("analysis/study/loading.py", "raw"),  # a study file
    ("analysis/study/worker.py", "payload"),  # what a worker receives (its "design": a tuning trial's values)
    ("analysis/study/loading.py", "plots"),  # a study's [plots]
    ("analysis/study/checks.py", "study.plots"),
    ("plotting/study.py", "study.plots"),
    ("plotting/html/study.py", "study.plots"),
    ("plotting/study.py", "cols"),  # a study table's columns (its "controller" column)
    ("plotting/html/study.py", "cols"),
    ("analysis/tune/score.py", "cols"),
    ("plotting/html/study.py", "r"),  # a summary row
    ("analysis/tune/recipe.py", "raw"),  # a tuning recipe file (its "controller" key)
    ("analysis/check/info.py", "v"),  # a check's nominal-against-plant values of one parameter
}


def section_reads(path: Path, rel: str) -> list:
    """``(line, text)`` of every ``X["sim"]`` / ``X.get("plant")`` read of a section name in one module."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        target = None
        if isinstance(node, ast.Subscript) and isinstance(node.ctx, ast.Load):
            target, word = node.value, getattr(node.slice, "value", None)
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "get":
            target, word = node.func.value, getattr(node.args[0], "value", None) if node.args else None
        if target is not None and word in SECTIONS and (rel, ast.unparse(target)) not in NOT_SCENARIO:
            found.append((node.lineno, ast.unparse(node)))
    return found


def test_no_module_outside_the_scenario_package_reads_a_section_by_name():
    bad = {}
    for path in SRC.rglob("*.py"):
        rel = str(path.relative_to(SRC))
        if rel.startswith("scenario/"):
            continue
        if found := section_reads(path, rel):
            bad[rel] = found
    assert bad == {}


def test_the_section_check_finds_a_read(tmp_path):
    f = tmp_path / "m.py"
    f.write_text('x = sc.data["sim"]["dt"]\ny = res.scenario.get("plant", {})\nz = row["controller"]\n')
    assert sorted(section_reads(f, "m.py")) == [
        (1, "sc.data['sim']"),
        (2, "res.scenario.get('plant', {})"),
        (3, "row['controller']"),
    ]


_ROW = """    Key("sim.dummy", "float", 0.5, "s", "a key of the test", "> 0", "sim"),
"""
_PROBE = r"""
import json
from dobtsmc import load_scenario
from dobtsmc.errors import ConfigError
from dobtsmc.scenario import UNSET, resolve
from dobtsmc.scenario.docs import key_tables
out = {"default": resolve("eha")["sim"]["dummy"], "set": resolve("numerical", ["sim.dummy=2"])["sim"]["dummy"]}
out["unset"] = resolve("numerical", ["sim.dummy=2", ("sim.dummy", UNSET)])["sim"]["dummy"]
out["docs"] = "| `sim.dummy` | float | `0.5` | s | a key of the test; > 0 |" in key_tables(resolve("numerical"))
try:
    resolve("numerical", ["sim.dumy=1"])
except ConfigError as exc:
    out["hint"] = str(exc)
out["loads"] = load_scenario("numerical").data["sim"]["dummy"]
print(json.dumps(out))
"""


def test_a_new_key_is_one_row(tmp_path):
    # a copy of the package with one row added (nothing else): every scenario has the key at its default, a
    # file, --set and --unset may name it, a typo is pointed to it, the docs' table lists it
    import json
    import shutil
    import subprocess
    import sys

    pkg = tmp_path / "dobtsmc"
    shutil.copytree(SRC, pkg, ignore=shutil.ignore_patterns("__pycache__"))
    path = pkg / "scenario" / "rows.py"
    text = path.read_text()
    at = text.index('    Key("sim.substeps"')
    path.write_text(text[:at] + _ROW + text[at:])
    env = {"PYTHONPATH": str(tmp_path), "DOBTSMC_CACHE_DIR": str(tmp_path / "cache"), "PATH": "/usr/bin:/bin"}
    proc = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, env=env, check=True)
    got = json.loads(proc.stdout)
    assert got["default"] == 0.5 and got["set"] == 2 and got["unset"] == 0.5 and got["loads"] == 0.5
    assert got["docs"] and "did you mean 'sim.dummy'" in got["hint"]
