"""One output-folder rule for every command that writes; a user's files are never lost.

One test per numbered case of the issue, each run through the command line (``main``) and
through the Python entry point (``via="api"``).  Each asserts that the user's files are
byte-identical afterwards (contents, modes, links), or that the command was refused with one
line, exit code 2 (``ConfigError`` in Python) and nothing written anywhere.  Every run is tiny
(t_end of hundredths of a second, two golden-vector samples, one tuning trial).
"""

import where  # tests/where.py: the tests folder and the repository
import json
import os
import stat
import subprocess
import sys
import textwrap
import time

import pytest

from dobtsmc.cli import main
from dobtsmc.errors import ConfigError

HERE = where.TESTS
SMALL_TUNE = os.path.join(HERE, "data", "tune-small.toml")
VIAS = ["cli", "api"]
TINY_STUDY = textwrap.dedent("""
    base = "numerical"
    controllers = ["tsmc"]
    [set]
    "sim.t_end" = 0.01
    [grid]
    "observer.dob.L" = [1.0, 2.0]
    [plots]
    enabled = false
""")


def snapshot(root) -> dict:
    """Everything under ``root``: each file's bytes and mode, each folder's mode, each link's target."""
    out = {}
    for dirpath, dirs, files in os.walk(root):
        for n in dirs + files:
            p = os.path.join(dirpath, n)
            r = os.path.relpath(p, root)
            if os.path.islink(p):
                out[r] = ("link", os.readlink(p))
            elif os.path.isdir(p):
                out[r] = ("dir", stat.S_IMODE(os.lstat(p).st_mode))
            else:
                with open(p, "rb") as fh:
                    out[r] = ("file", fh.read(), stat.S_IMODE(os.lstat(p).st_mode))
    return out


def refused(via, call, capsys, *needles):
    """``call()`` is refused: one line naming ``--out`` (and each needle), exit 2 / ConfigError."""
    capsys.readouterr()  # what earlier calls printed
    if via == "cli":
        rc = call()
        err = capsys.readouterr().err
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert rc == 2 and len(lines) == 1 and lines[0].startswith("dobtsmc: error: --out"), (rc, err)
    else:
        with pytest.raises(ConfigError) as exc:
            call()
        err = str(exc.value)
        assert exc.value.key == "--out" and "\n" not in err, err
    for n in needles:
        assert n in err, (n, err)
    return err


def user_file(path, text="mine\n", mode=0o640):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as fh:
        fh.write(text)
    os.chmod(path, mode)


def simulate(via, out, *extra, overwrite=False):
    sets = ["sim.t_end=0.02"]
    if via == "cli":
        argv = ["simulate", "numerical", "--controller", "tsmc", "--no-plots", "--out", str(out)]
        return main(argv + [a for s in sets for a in ("--set", s)] + (["--overwrite"] if overwrite else []))
    from dobtsmc.runner import simulate_to_folder

    simulate_to_folder("numerical", controllers=["tsmc"], sets=sets, out=out, plots=False, overwrite=overwrite)
    return 0


def export(via, out, overwrite=False):
    if via == "cli":
        argv = ["export", "numerical", "--out", str(out), "--samples", "2", "--set", "sim.t_end=0.01"]
        return main(argv + (["--overwrite"] if overwrite else []))
    from dobtsmc import load_scenario
    from dobtsmc.export import export_controller

    export_controller(load_scenario("numerical", ["sim.t_end=0.01"]), "dobtsmc", out, samples=2, overwrite=overwrite)
    return 0


def sweep(via, tmp_path, out, resume=False):
    study = tmp_path / "tiny-study.toml"
    if not study.exists():
        study.write_text(TINY_STUDY)
    if via == "cli":
        argv = ["sweep", str(study), "--out", str(out), "--workers", "1", "--no-progress"]
        return main(argv + (["--resume"] if resume else []))
    from dobtsmc.analysis.study import run_study

    run_study(str(study), out, workers=1, resume=resume, progress=False)
    return 0


def tune(via, out, resume=False):
    pytest.importorskip("optuna")
    if via == "cli":
        argv = ["tune", SMALL_TUNE, "--out", str(out), "--trials", "1", "--workers", "1", "--no-progress"]
        return main(argv + (["--resume"] if resume else []))
    from dobtsmc.analysis.tune import run_tune

    run_tune(SMALL_TUNE, out, trials=1, workers=1, resume=resume)
    return 0


@pytest.fixture
def stub_numerical(monkeypatch):
    """``reproduce numerical`` without its simulations: one small figure, the real folder handling."""
    import dobtsmc.report.reproduce as rep

    def section(folder, progress=None, **kw):
        with open(os.path.join(folder, "fig.png"), "wb") as fh:
            fh.write(b"\x89PNG stand-in")
        return {"claims": [], "choices": ["stand-in"], "figures": ["fig.png"], "summary": []}

    monkeypatch.setattr(rep, "reproduce_numerical", section)
    real = rep.Progress
    monkeypatch.setattr(
        rep, "Progress", lambda stream=None: real(stream=stream or sys.stderr)
    )  # default bound at import


def reproduce(via, out, overwrite=False):
    if via == "cli":
        return main(["reproduce", "numerical", "--quick", "--out", str(out)] + (["--overwrite"] if overwrite else []))
    from dobtsmc.report.reproduce import reproduce as run

    run("numerical", out, quick=True, overwrite=overwrite)
    return 0


def temporaries(folder):
    return sorted(n for n in os.listdir(folder) if n.startswith(".dobtsmc-") and n != ".dobtsmc-settings")


# ----------------------------------------------------------------------------- the seven cases
@pytest.mark.parametrize("via", VIAS)
def test_case1_users_folder_named_like_a_temporary_survives_simulate(tmp_path, capsys, via):
    user_file(tmp_path / ".dobtsmc-settings" / "editor.conf", "tabs = 4\n")
    two_hours_ago = time.time() - 7200
    os.utime(tmp_path / ".dobtsmc-settings", (two_hours_ago, two_hours_ago))
    before = snapshot(tmp_path / ".dobtsmc-settings")
    assert simulate(via, tmp_path / "out") == 0
    assert (tmp_path / ".dobtsmc-settings").is_dir() and snapshot(tmp_path / ".dobtsmc-settings") == before
    assert (tmp_path / "out" / "tsmc.parquet").is_file() and temporaries(tmp_path) == []


@pytest.mark.parametrize("via", VIAS)
def test_case2_export_overwrite_never_deletes_a_users_files(tmp_path, capsys, monkeypatch, via):
    d = tmp_path / "dir"
    user_file(d / "main.c", "int main(void) { return 0; }\n")
    user_file(d / "src" / "app.c", "/* my app */\n")
    before = snapshot(tmp_path)
    refused(via, lambda: export(via, d, overwrite=True), capsys, "main.c")
    assert snapshot(tmp_path) == before
    # --out . --overwrite in the user's working folder: refused, the folder and the shell in it intact
    work = tmp_path / "thesis"
    user_file(work / "thesis.txt", "chapter 1\n")
    user_file(work / "src" / "app.c", "/* mine */\n")
    monkeypatch.chdir(work)
    before = snapshot(tmp_path)
    refused(via, lambda: export(via, ".", overwrite=True), capsys, "thesis.txt")
    assert snapshot(tmp_path) == before and os.getcwd() == str(work)


@pytest.mark.parametrize("via", VIAS)
def test_case3_sweep_refuses_a_users_folder_and_a_simulate_folder(tmp_path, capsys, via):
    mine = tmp_path / "mine"
    user_file(mine / "summary.md", "# my notes\n")
    assert simulate(via, tmp_path / "sim") == 0
    (tmp_path / "tiny-study.toml").write_text(TINY_STUDY)
    before = snapshot(tmp_path)
    for resume in (False, True):  # --resume must not start afresh over it either
        refused(via, lambda r=resume: sweep(via, tmp_path, mine, r), capsys, "summary.md", ".dobtsmc.json")
        refused(via, lambda r=resume: sweep(via, tmp_path, tmp_path / "sim", r), capsys, "dobtsmc simulate")
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("via", VIAS)
def test_case4_tune_refuses_a_users_folder_and_an_empty_out(tmp_path, capsys, monkeypatch, via):
    mine = tmp_path / "mine"
    user_file(mine / "report.md", "# my report\n")
    monkeypatch.chdir(tmp_path)
    before = snapshot(tmp_path)
    for resume in (False, True):
        refused(via, lambda r=resume: tune(via, mine, r), capsys, "report.md")
        refused(via, lambda r=resume: tune(via, "", r), capsys, "must name a folder")
    assert snapshot(tmp_path) == before  # nothing written into the current folder either


@pytest.mark.parametrize("via", VIAS)
def test_case5_reproduce_overwrite_keeps_a_file_inside_a_subfolder(tmp_path, capsys, stub_numerical, via):
    out = tmp_path / "rep"
    assert reproduce(via, out) == 0
    user_file(out / "numerical" / "my-notes.txt", "keep me\n")
    before = snapshot(tmp_path)
    refused(via, lambda: reproduce(via, out, overwrite=True), capsys, "numerical/my-notes.txt")
    assert snapshot(tmp_path) == before
    os.unlink(out / "numerical" / "my-notes.txt")
    with open(out / "report.md", "a") as fh:  # a result file the user edited is theirs now
        fh.write("my remark\n")
    before = snapshot(tmp_path)
    refused(via, lambda: reproduce(via, out, overwrite=True), capsys, "report.md", "changed")
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("via", VIAS)
def test_case6_symlink_out_is_refused_and_nothing_left(tmp_path, capsys, via):
    real = tmp_path / "real"
    assert simulate(via, real) == 0
    (tmp_path / "link").symlink_to(real)
    (tmp_path / "empty").mkdir()
    (tmp_path / "link-to-empty").symlink_to(tmp_path / "empty")
    before = snapshot(tmp_path)
    refused(via, lambda: simulate(via, tmp_path / "link", overwrite=True), capsys, "symbolic link")
    refused(via, lambda: simulate(via, tmp_path / "link-to-empty"), capsys, "symbolic link")
    assert snapshot(tmp_path) == before and (tmp_path / "link").is_symlink() and temporaries(tmp_path) == []


def _forged_marker(folder, **fields):
    """A temporary-folder marker as a dead process of this machine would have left it."""
    from dobtsmc import outdir

    os.makedirs(folder)
    with open(os.path.join(folder, outdir.TMP_MARKER), "w") as fh:
        json.dump({"dobtsmc": "temporary", "path": os.path.realpath(folder), "pid": 4_000_000, **fields}, fh)


@pytest.mark.parametrize("via", VIAS)
def test_case7_cleanup_removes_no_folder_by_its_name(tmp_path, capsys, via):
    import socket

    user_file(tmp_path / ".dobtsmc-4000000-backup" / "data.csv", "1,2\n")
    user_file(tmp_path / ".dobtsmc-settings" / "a.conf", "x\n")
    user_file(tmp_path / ".dobtsmc-old" / "b.txt", "y\n")
    old = time.time() - 86400
    for n in (".dobtsmc-4000000-backup", ".dobtsmc-old"):
        os.utime(tmp_path / n, (old, old))
    # a temporary folder copied here from elsewhere, and one of another machine: not ours to remove
    _forged_marker(str(tmp_path / "elsewhere"), host=socket.gethostname())
    os.rename(tmp_path / "elsewhere", tmp_path / ".dobtsmc-copied")
    _forged_marker(str(tmp_path / ".dobtsmc-other-host"), host="another-machine")
    before = snapshot(tmp_path)
    if via == "cli":
        assert simulate(via, tmp_path / "out") == 0
    else:
        from dobtsmc.outdir import clean_stale

        assert clean_stale(str(tmp_path)) == []
    after = snapshot(tmp_path)
    assert {k: v for k, v in after.items() if not k.startswith("out")} == before


# ----------------------------------------------------------------------------- the rule's other promises
def test_temporary_of_a_killed_run_is_removed_by_its_marker_and_a_live_one_kept(tmp_path, capsys):
    code = "import sys; from dobtsmc.outdir import make_temporary; print(make_temporary(sys.argv[1], 'simulate'))"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    dead = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, env=env)
    dead = dead.stdout.strip()  # its process has ended: as if killed by SIGKILL mid-run
    from dobtsmc.outdir import make_temporary

    alive = make_temporary(str(tmp_path), "simulate")  # this process: still running
    assert os.path.isdir(dead) and os.path.isdir(alive)
    assert simulate("cli", tmp_path / "out") == 0
    assert not os.path.exists(dead) and os.path.isdir(alive)


def test_folders_and_files_get_the_users_umask(tmp_path, capsys):
    old = os.umask(0o022)
    try:
        assert export("cli", tmp_path / "x") == 0
        assert simulate("cli", tmp_path / "s") == 0
        assert sweep("cli", tmp_path, tmp_path / "w") == 0
    finally:
        os.umask(old)
    for top in ("x", "s", "w"):
        for r, entry in snapshot(tmp_path / top).items():
            assert entry[-1] == (0o755 if entry[0] == "dir" else 0o644), (top, r, oct(entry[-1]))
        assert stat.S_IMODE(os.stat(tmp_path / top).st_mode) == 0o755, top


def test_finished_sweep_leaves_no_lock_and_resumes_only_its_own_folder(tmp_path, capsys):
    out = tmp_path / "w"
    assert sweep("cli", tmp_path, out) == 0
    assert not (out / ".lock").exists()
    assert sweep("cli", tmp_path, out, resume=True) == 0
    assert not (out / ".lock").exists()
    err = refused("cli", lambda: sweep("cli", tmp_path, out), capsys, "--resume")
    assert "earlier result of dobtsmc sweep" in err


def test_overwrite_replaces_an_unchanged_export_and_an_empty_folder_keeps_its_inode(tmp_path, capsys, monkeypatch):
    out = tmp_path / "x"
    out.mkdir()
    os.chmod(out, 0o750)
    ino = os.stat(out).st_ino
    assert export("cli", out) == 0
    assert os.stat(out).st_ino == ino and stat.S_IMODE(os.stat(out).st_mode) == 0o750  # filled, not replaced
    assert export("cli", out, overwrite=True) == 0
    assert (out / "dobtsmc.c").is_file() and temporaries(tmp_path) == []
    monkeypatch.chdir(out)  # never replace the folder a shell is in
    refused("cli", lambda: export("cli", ".", overwrite=True), capsys, "current folder")


@pytest.mark.parametrize("command", ["simulate", "export", "sweep", "reproduce"])
def test_empty_out_is_refused_everywhere(tmp_path, capsys, monkeypatch, command, stub_numerical):
    monkeypatch.chdir(tmp_path)
    call = {
        "simulate": lambda: simulate("cli", ""),
        "export": lambda: export("cli", ""),
        "sweep": lambda: sweep("cli", tmp_path, ""),
        "reproduce": lambda: reproduce("cli", ""),
    }[command]
    (tmp_path / "tiny-study.toml").write_text(TINY_STUDY)
    before = snapshot(tmp_path)
    refused("cli", call, capsys, "must name a folder")
    assert snapshot(tmp_path) == before


def test_a_result_folder_of_an_earlier_version_is_replaced_only_if_its_manifest_lists_all(tmp_path, capsys):
    # dobtsmc <= 20a8ae1 listed top-level entries only ({"entries": {name: "file" | "dir"}}, no command)
    def old_folder(name, entries):
        d = tmp_path / name
        for n, kind in entries.items():
            (d / n).mkdir(parents=True) if kind == "dir" else user_file(d / n, "old\n", 0o644)
        (d / ".dobtsmc.json").write_text(json.dumps({"written_by": "dobtsmc", "entries": entries}))
        return d

    sim = old_folder("sim", {"metrics.json": "file", "tsmc.parquet": "file"})
    assert simulate("cli", sim, overwrite=True) == 0  # only top-level files it listed: replaced
    assert (sim / "tsmc.parquet").read_bytes() != b"old\n" and json.loads((sim / ".dobtsmc.json").read_text())["files"]
    rep = old_folder("rep", {"claims.json": "file", "numerical": "dir"})
    user_file(rep / "numerical" / "mine.txt")  # what the old manifest cannot vouch for
    before = snapshot(tmp_path)
    refused("cli", lambda: simulate("cli", rep, overwrite=True), capsys, "numerical/")
    assert snapshot(tmp_path) == before
    bare = tmp_path / "bare"  # no manifest at all (as folders written before manifests were): a user's folder
    user_file(bare / "metrics.json")
    refused("cli", lambda: simulate("cli", bare, overwrite=True), capsys, ".dobtsmc.json")
