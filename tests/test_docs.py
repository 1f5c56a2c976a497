"""The examples in the docstrings run and give what they say."""

import contextlib
import doctest
import importlib
import io
import os
import re
import shutil
import subprocess
import sys

import documented  # tests/documented.py
import pytest

MODULES = [
    "dobtsmc.plotting.comparison",
    "dobtsmc.controllers.spec",
    "dobtsmc.observers.dob",
    "dobtsmc.controllers.discrete",
    "dobtsmc.scenario",
    "dobtsmc.sim.result",
    "dobtsmc.export.fmu",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    mod = importlib.import_module(name)
    res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
    assert res.attempted > 0, f"{name} has no examples"
    assert res.failed == 0


# --------------------------------------------------------------------------- docs/deploy.md
DEPLOY = os.path.join(os.path.dirname(__file__), "..", "docs", "deploy.md")
STUBS = r"""
#include <stdio.h>
#include "dobtsmc.h"
static double rows[64][dobtsmc_NY];
static int row = 0, nan_at = -1;
static dobtsmc_real_t last_u;
static void read_sensors(dobtsmc_real_t *y) {
    for (int j = 0; j < dobtsmc_NY; ++j) y[j] = (dobtsmc_real_t)(row == nan_at ? NAN : rows[row][j]);
    ++row;
}
static void write_actuator(dobtsmc_real_t u) { last_u = u; }
static void timer_start_periodic(double ts) { (void)ts; }
static void timer_clear_flag(void) {}
"""
MAIN = r"""
int main(void) {
    FILE *f = fopen("ctl/dobtsmc_vectors.csv", "r");
    char line[4096];
    double ug[64];
    if (f == NULL || fgets(line, sizeof line, f) == NULL) return 2;
    for (int k = 0; k < 64 && fgets(line, sizeof line, f) != NULL; ++k) {
        char *p = line, *e;
        strtod(p, &e);
        for (int j = 0; j < dobtsmc_NY; ++j) { p = e + 1; rows[k][j] = strtod(p, &e); }
        ug[k] = strtod(e + 1, &e);
    }
    nan_at = 20;
    control_start();
    row = 0;                                       /* the first interrupt reads y_0 again */
    for (int k = 0; k < 64; ++k) {
        TIMER_IRQHandler();
        if (k < 20 && last_u != ug[k]) { printf("mismatch at %d\n", k); return 1; }
        if (!isfinite(last_u)) { printf("non-finite u at %d\n", k); return 1; }
    }
    printf("ok %.6f %.6f\n", (double)last_u, ug[63]);
    return 0;
}
"""


def _blocks(text: str) -> list:
    return re.findall(r"```(bash|python|c)\n(.*?)```", text, re.S)


def test_deploy_doc_blocks_run(tmp_path, monkeypatch):
    """Every bash, Python and C block of docs/deploy.md runs, in order, in an empty folder."""
    pytest.importorskip("fmpy")
    pytest.importorskip("control")
    if shutil.which("gcc") is None or shutil.which("make") is None:
        pytest.skip("needs gcc and make")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("PATH", os.path.dirname(sys.executable) + os.pathsep + os.environ["PATH"])
    blocks = _blocks(open(DEPLOY).read())
    assert [k for k, _ in blocks].count("python") >= 4 and any(k == "c" for k, _ in blocks)
    # FMPy's validator by its real name (not `fmpy.validate_fmu`), run below
    assert any("from fmpy.validation import validate_fmu" in c for k, c in blocks if k == "python")
    for i, (kind, code) in enumerate(blocks):
        if kind == "bash":
            out = subprocess.run(["bash", "-e", "-c", code], capture_output=True, text=True)
            assert out.returncode == 0, out.stderr
        elif kind == "python":
            buf = io.StringIO()
            with contextlib.redirect_stdout(buf):
                exec(compile(code, f"deploy.md block {i}", "exec"), {})
            printed = buf.getvalue().split()
            assert "False" not in printed, (i, printed)
        else:
            src = tmp_path / "isr.c"
            src.write_text("#include <stdlib.h>\n#include <math.h>\n" + STUBS + code + MAIN)
            exe = str(tmp_path / "isr")
            subprocess.run(
                [
                    "gcc",
                    "-std=c99",
                    "-O2",
                    "-Wall",
                    "-Wextra",
                    "-Werror",
                    "-I",
                    "ctl",
                    "-o",
                    exe,
                    str(src),
                    "ctl/dobtsmc.c",
                    "-lm",
                ],
                check=True,
                capture_output=True,
                text=True,
            )
            out = subprocess.run([exe], capture_output=True, text=True)
            assert out.returncode == 0 and out.stdout.startswith("ok"), out.stdout


# --------------------------------------------------------------------------- docs/design.md's numbers
EXAMPLES = os.path.join(os.path.dirname(__file__), "..", "docs", "examples")


# the spread of the pendulum block's numbers when only the last bits of the runs change (docs/engine.md,
# "Reproducibility"): none measured (glibc's libm without FMA; numpy 2.2.6 / scipy 1.13.1 / numba 0.68.0; OpenBLAS's
# Prescott and SkylakeX kernels): 2 % is a choice, the block's medians moving a little on an unmeasured libm
PENDULUM_REL = 0.02


PENDULUM_TUNE = "dobtsmc tune docs/examples/pendulum-tune.toml --out tune-pendulum --workers 2"  # docs/design.md's


@pytest.mark.slow
def test_pendulum_tuning_numbers_are_what_the_script_prints(documented_scripts):
    """docs/design.md's pendulum tuning block is what docs/examples/pendulum_tune_table.py prints
    (30 trials of 20 short runs, about 30 s on 2 workers): the same numbers under the lock (tests/documented.py),
    within the measured spread elsewhere.  The tuning is docs/design.md's command as written (the script's
    ``run_tune`` with the same arguments), run once for this test and the page's run (``documented_scripts``)."""
    pytest.importorskip("optuna")
    sys.path.insert(0, EXAMPLES)
    try:
        import pendulum_tune_table as ptt
    finally:
        sys.path.remove(EXAMPLES)
    code, _, stderr, folder = documented_scripts.run(PENDULUM_TUNE)
    assert code == 0, stderr[-3000:]
    diff = documented.differences(ptt.table(str(folder / "tune-pendulum")), ptt.documented(), PENDULUM_REL)
    assert diff == [], "\n".join(diff)


# --------------------------------------------------------------------------- docs/studies.md
STUDIES = os.path.join(os.path.dirname(__file__), "..", "docs", "studies.md")


def _section_blocks(path: str, heading: str) -> list:
    text = open(path, encoding="utf-8").read()
    part = text.split(heading, 1)[1].split("\n## ", 1)[0]
    return [code for kind, code in _blocks(part) if kind == "python"]


@pytest.mark.slow
def test_studies_from_python_block_runs_as_a_script(tmp_path):
    """docs/studies.md's "From Python" block saved as a script (process pool of 2) runs; then the
    table-reading block of "Outputs" (pandas is not a dependency: it uses polars) reads its folder."""
    (code,) = _section_blocks(STUDIES, "## From Python")
    (tmp_path / "fig6_script.py").write_text(code)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    out = subprocess.run(
        [sys.executable, "fig6_script.py"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.splitlines()[0].startswith("60 ")
    read = [c for c in _section_blocks(STUDIES, "## Outputs") if "read_parquet" in c]
    assert len(read) == 1 and "pandas" not in read[0]
    buf = io.StringIO()
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        with contextlib.redirect_stdout(buf):
            exec(compile(read[0].replace("DIR", "out/fig6"), "studies.md", "exec"), {})
    finally:
        os.chdir(cwd)
    assert "dobtsmc" in buf.getvalue()


def test_a_sweep_from_an_unguarded_script_says_what_happened(tmp_path):
    script = (
        "from dobtsmc.analysis.study import run_study\n"
        'study = {"name": "g", "base": "numerical", "samples": 4, "set": {"sim.t_end": 0.05},\n'
        '         "random": [{"key": "noise.seed", "distribution": "uniform", "low": 0, "high": 9, "integer": True}],\n'
        '         "plots": {"enabled": False}}\n'
        'run_study(study, "out/g", workers=2, progress=False)\n'
    )
    (tmp_path / "noguard.py").write_text(script)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    out = subprocess.run(
        [sys.executable, "noguard.py"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300
    )
    assert out.returncode != 0
    last = out.stderr.strip().splitlines()[-1]
    # the workers' and the main process's stderr interleave, and which exception class carries the
    # message depends on which process fails first: what is checked is that the output says what happened
    assert "a sweep was started inside a worker process" in out.stderr, out.stderr[-2000:]
    assert 'guard the script\'s entry point with `if __name__ == "__main__":`' in out.stderr, out.stderr[-2000:]
    assert last
    assert "in use by another sweep" not in out.stderr


# --------------------------------------------------------------------------- README.md
README = os.path.join(os.path.dirname(__file__), "..", "README.md")


def test_readme_api_block_runs_and_its_window_shows_the_rejected_disturbance(tmp_path, monkeypatch):
    """The README's Python API block runs as written (in an empty folder); its metrics window lies
    after d1's switch-on, so x1's band is the rejected disturbance's (the old window
    [5, 10] s held the switch-on transient, x1_band [-9e-07, 0.166])."""
    (code,) = [c for kind, c in _blocks(open(README, encoding="utf-8").read()) if kind == "python"]
    monkeypatch.chdir(tmp_path)
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        exec(compile(code, "README.md", "exec"), {})
    import ast

    lines = buf.getvalue().splitlines()
    lo, hi = ast.literal_eval(lines[1])
    assert -1e-8 < lo < 0 < hi < 1e-8
    ns = {}
    exec(compile(code.split("res = simulate")[0], "README.md", "exec"), ns)
    on = ns["sc"].data["disturbance"]["d1_on"]
    assert ns["sc"].data["metrics"]["window"][0] > on


@pytest.mark.slow
def test_bench_sim_runs_from_the_repository_alone(tmp_path):
    """README's `python benchmarks/bench_sim.py --pairs 1` in a clone (no ../shared/perf yardstick, no old
    tree): it compares against the project's own C loop and says so (not a timing test)."""
    if shutil.which("gcc") is None:
        pytest.skip("needs gcc")
    root = os.path.join(os.path.dirname(__file__), "..")
    cmd = [sys.executable, os.path.join(root, "benchmarks", "bench_sim.py"), "--pairs", "1", "--engines", "new,old"]
    cmd += ["--ref", str(tmp_path / "absent.c"), "--old-src", str(tmp_path / "absent")]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "yardstick: benchmarks/c_ref/closed_loop.c (the project's own C loop" in out.stderr
    assert "engine 'old' skipped" in out.stderr
    assert "new      dobtsmc" in out.stdout and "new      tsmc" in out.stdout


def test_one_compile_time_figure_everywhere():
    """The docs and the CLI's message gave 5-15, 10-15, 20, 20-40 and 30 s for a first
    compile; they give one figure, measured by benchmarks/bench_compile.py (about 20 s)."""
    root = os.path.join(os.path.dirname(__file__), "..")
    files = [os.path.join(root, "README.md"), os.path.join(root, "src", "dobtsmc", "runner.py")]
    files += [os.path.join(root, "docs", f) for f in os.listdir(os.path.join(root, "docs")) if f.endswith(".md")]
    figures = {}
    for f in files:
        text = " ".join(open(f, encoding="utf-8").read().split())
        for m in re.finditer(r"compil\w*[^.;]{0,250}?(?:about|~)\s?([\d.\-]+) s\b", text):
            figures.setdefault(m.group(1), []).append(os.path.basename(f))
    assert set(figures) == {"20"}, figures


# --------------------------------------------------------------------------- every command of the README and docs
ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
GENERATED = ("scenarios.md",)  # written by code (its own test); it shows no commands
MARK = re.compile(r"<!-- commands: (slow|not run)(?::\s*(.*?))?\s*-->\s*$")
# what the test environment itself is: the package installed with the test extra, and CI's own lint step
ENVIRONMENT = ("pip install", "python -m pytest", "ruff ")
PLACEHOLDER = re.compile(r"\.\.\.|\b[A-Z][A-Z_]{1,}\b|\[--")  # synopsis text: NAME, DIR, [--trials N], ...


def _doc_files() -> list:
    docs = sorted(f for f in os.listdir(os.path.join(ROOT, "docs")) if f.endswith(".md") and f not in GENERATED)
    return ["README.md"] + [os.path.join("docs", f) for f in docs]


def command_blocks(rel: str) -> list:
    """``[(marker, [command, ...])]`` of the bash (or sh) blocks of ``rel`` (relative to the repository), lines
    joined at a trailing backslash; ``marker`` is ``"slow"`` or ``"not run"`` when the line before the block
    is ``<!-- commands: slow -->`` or ``<!-- commands: not run: why -->``, else ``""``."""
    lines = open(os.path.join(ROOT, rel), encoding="utf-8").read().splitlines()
    out, i = [], 0
    while i < len(lines):
        if lines[i].strip() in ("```bash", "```sh"):
            prev = next((ln for ln in reversed(lines[:i]) if ln.strip()), "")
            m = MARK.search(prev)
            body, i = [], i + 1
            while lines[i].strip() != "```":
                body.append(lines[i])
                i += 1
            text = "\n".join(body).replace("\\\n", " ")
            cmds = [c.strip() for c in text.splitlines() if c.strip() and not c.strip().startswith("#")]
            out.append((m.group(1) if m else "", cmds))
        i += 1
    return out


def _strip_comment(cmd: str) -> str:
    import shlex

    lex = shlex.shlex(cmd, posix=True, punctuation_chars=False)
    lex.whitespace_split = True
    lex.commenters = "#"
    return " ".join(shlex.quote(t) for t in lex)


def _inline_commands(rel: str) -> list:
    text = open(os.path.join(ROOT, rel), encoding="utf-8").read()
    return [c for c in re.findall(r"`(dobtsmc [^`]+)`", text) if len(c.split()) > 2 and not PLACEHOLDER.search(c)]


def _check_command(cmd: str, made: set) -> "str | None":
    """Why ``cmd`` would not run as written from the repository's root (``None``: it would): its arguments
    parse, and the scenario, recipe, study or script it names exists (or an earlier command made it)."""
    import shlex

    from dobtsmc.cli import build_parser
    from dobtsmc.scenario import builtin_names

    words = shlex.split(_strip_comment(cmd))
    if ">" in words:  # `dobtsmc show eha > my_eha.toml`: the redirection makes a file
        made.add(words[words.index(">") + 1])
        words = words[: words.index(">")]
    if words[0] == "make":
        target = words[words.index("-C") + 1]
        return None if target in made else f"make -C {target}: no earlier command writes {target}"
    if words[0] == "python":
        script = words[1] if words[1] != "-m" else None
        return None if script is None or os.path.isfile(os.path.join(ROOT, script)) else f"{script}: no such file"
    if words[0] != "dobtsmc":
        return None
    try:
        args = build_parser().parse_args(words[1:])
    except SystemExit as exc:  # --version and --help exit 0
        return None if exc.code == 0 else "its arguments do not parse"
    if getattr(args, "out", None):
        made.add(args.out)
    named = getattr(args, "scenario", None) or getattr(args, "recipe", None) or getattr(args, "study", None)
    if named and not (named.endswith(".toml") or named in builtin_names()):
        from dobtsmc.analysis.study import builtin_studies
        from dobtsmc.analysis.tune.recipe import builtin_recipes

        if named not in builtin_studies() + builtin_recipes() and args.command not in ("reproduce",):
            return f"{named}: no such built-in"
    if named and named.endswith(".toml"):
        if not (os.path.isfile(os.path.join(ROOT, named)) or named in made or os.path.dirname(named) in made):
            return f"{named}: no such file, and no earlier command writes it"
    if args.command in ("simulate", "show", "export", "check") and os.path.isfile(os.path.join(ROOT, named)) | (
        named in builtin_names()
    ):
        from dobtsmc import load_scenario
        from dobtsmc.errors import ConfigError

        try:
            load_scenario(os.path.join(ROOT, named) if named.endswith(".toml") else named, args.set)
        except ConfigError as exc:
            return f"the scenario does not load: {exc}"
    return None


@pytest.mark.parametrize("rel", _doc_files())
def test_every_documented_command_parses_and_names_what_exists(rel):
    """Each command of a bash block (and each complete ``dobtsmc ...`` in backticks) of the README and docs: its
    arguments parse, the built-in or file it names exists (or an earlier command of the page writes it) and
    its scenario with its ``--set`` loads.  Running them all is the slow test below."""
    made, bad = set(), []
    for marker, cmds in command_blocks(rel):
        if marker == "not run":
            continue
        for cmd in cmds:
            for part in cmd.split(" && "):
                if not part.startswith(ENVIRONMENT):
                    why = _check_command(part, made)
                    if why:
                        bad.append(f"{part}: {why}")
    for cmd in _inline_commands(rel):
        why = _check_command(cmd, set(made) | {"tune-pendulum", "tune-eha", "DIR"})
        if why and "no earlier command" not in why:
            bad.append(f"`{cmd}`: {why}")
    assert not bad, "\n".join(bad)


def test_every_bash_block_is_run_or_says_why_not():
    """A block that cannot run in a test (a Dask cluster, the test suite itself) says so in its marker."""
    for rel in _doc_files():
        text = open(os.path.join(ROOT, rel), encoding="utf-8").read()
        for m in re.finditer(r"<!-- commands: not run(?::\s*(.*?))?\s*-->", text):
            assert m.group(1), f"{rel}: a 'not run' block says why"


def _run_page(rel: str, tmp_path, scripts, markers=("", "slow")) -> None:
    """Run every command of ``rel``'s blocks in order, in a fresh folder that holds the repository's docs/ and
    benchmarks/ (as a clone does): each must exit 0, or the code its comment states (``# ...: exit 1``).

    A command another test checks the output of (``documented.SHARED_COMMANDS``: a script whose numbers the docs
    print) is run once per session by ``scripts`` (the ``documented_scripts`` fixture), as written in a clone
    folder of its own; what it wrote there is linked into this page's folder for the commands after it."""
    work = documented.clone_folder(tmp_path / "clone")
    env = documented.command_env()
    for marker, cmds in command_blocks(rel):
        if marker not in markers:
            continue
        for cmd in cmds:
            if cmd.startswith(ENVIRONMENT):
                continue
            said = re.search(r"#.*:\s*exit (\d+)\b", cmd)  # "# two checks fail: exit 1"
            want = int(said.group(1)) if said else 0
            bare = _strip_comment(cmd)
            if bare in documented.SHARED_COMMANDS:
                code, _, stderr, there = scripts.run(bare)
                for made in there.iterdir():
                    if not (work / made.name).exists():
                        os.symlink(made, work / made.name)
            else:
                out = subprocess.run(["bash", "-c", cmd], cwd=work, env=env, capture_output=True, text=True)
                code, stderr = out.returncode, out.stderr
            assert code == want, f"{rel}: {cmd}\n{stderr[-3000:]}"


@pytest.mark.slow
@pytest.mark.parametrize("rel", _doc_files())
def test_every_documented_command_runs_as_written(rel, tmp_path, documented_scripts):
    """Every command of the README's and the docs' bash blocks, run as written from a clone's root (the long
    jobs are written shortened, e.g. ``--trials 2``; a block that cannot run here is marked ``not run``)."""
    _run_page(rel, tmp_path, documented_scripts)


def test_the_shared_commands_are_the_docs_as_written():
    """Each command run once for two tests (documented.SHARED_COMMANDS) is a command of the docs' run blocks."""
    written = {
        _strip_comment(cmd)
        for rel in _doc_files()
        for marker, cmds in command_blocks(rel)
        if marker in ("", "slow")
        for cmd in cmds
    }
    assert set(documented.SHARED_COMMANDS) <= written, set(documented.SHARED_COMMANDS) - written


def test_the_quick_start_writes_report_html(tmp_path):
    """The README's quick start (its first block, after the install) writes results with report.html."""
    (marker, cmds), *_ = command_blocks("README.md")
    sim = [c for c in cmds if c.startswith("dobtsmc simulate")]
    assert marker == "" and sim, cmds
    out = subprocess.run(["bash", "-c", sim[0]], cwd=tmp_path, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    words = sim[0].split()
    folder = tmp_path / words[words.index("--out") + 1]
    assert (folder / "report.html").is_file() and "skipped" not in out.stdout + out.stderr


def test_dobtsmc_list_names_every_file_the_package_ships():
    from importlib import resources

    out = subprocess.run(
        [sys.executable, "-c", "from dobtsmc.cli import main; raise SystemExit(main(['list']))"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr
    for package in ("dobtsmc.scenarios", "dobtsmc.tunes", "dobtsmc.studies"):
        for p in resources.files(package).iterdir():
            if p.name.endswith(".toml"):
                import tomllib

                desc = tomllib.loads(p.read_text(encoding="utf-8"))["description"]
                assert re.search(rf"^  {re.escape(p.name[:-5])} +{re.escape(desc)}$", out.stdout, re.M), p.name
    from dobtsmc.cli import build_parser

    assert "dobtsmc list" in build_parser().format_help()
