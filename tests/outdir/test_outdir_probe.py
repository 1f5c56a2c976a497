"""An adversarial review: what a user with data to lose tried against the output-folder rule.

Each test is a probe that lost or changed a user's file, left a half-written ``--out``, or
failed with a traceback or a misleading line on the first implementation (d657f41); the
user's files must be byte-identical afterwards, or the command refused with one line.
Every run is tiny (hundredths of a second of simulated time, one tuning trial).
"""

import json
import os
import signal
import subprocess
import sys

import pytest
from test_outdir import refused, simulate, snapshot, sweep, tune, user_file

from dobtsmc import outdir
from dobtsmc.outdir import manifest, moves, target
from dobtsmc.errors import ConfigError


def test_resume_refuses_a_lock_that_is_a_link_to_a_users_file(tmp_path, capsys):
    out = tmp_path / "w"
    assert sweep("api", tmp_path, out) == 0
    user_file(tmp_path / "thesis.txt", "chapter 1\n" * 10)
    os.symlink(tmp_path / "thesis.txt", out / ".lock")  # was truncated to the sweep's pid
    before = snapshot(tmp_path)
    for via in ("cli", "api"):
        refused(via, lambda v=via: sweep(v, tmp_path, out, resume=True), capsys, ".lock", "link")
    assert snapshot(tmp_path) == before


def test_the_lock_is_never_taken_through_a_link(tmp_path):
    user_file(tmp_path / "thesis.txt", "chapter 1\n")
    os.symlink(tmp_path / "thesis.txt", tmp_path / ".lock")
    with pytest.raises(ConfigError, match="lock"):
        with outdir.store_lock(str(tmp_path)):
            pass
    assert (tmp_path / "thesis.txt").read_text() == "chapter 1\n"


def test_resume_refuses_a_folder_linked_to_a_users_folder(tmp_path, capsys):
    out = tmp_path / "w"
    assert sweep("api", tmp_path, out) == 0
    for p in (out / "parts").iterdir():
        p.unlink()
    (out / "parts").rmdir()
    user_file(tmp_path / "mine" / "keep.txt")
    os.symlink(tmp_path / "mine", out / "parts")  # the part files were written into the user's folder
    before = snapshot(tmp_path)
    refused("cli", lambda: sweep("cli", tmp_path, out, resume=True), capsys, "parts", "link")
    assert snapshot(tmp_path) == before


def _hand_edited(tmp_path, name, edit):
    out = tmp_path / name
    assert simulate("api", out) == 0
    user_file(out / "mine.txt")
    man = json.loads((out / ".dobtsmc.json").read_text())
    edit(man)
    (out / ".dobtsmc.json").write_text(json.dumps(man))
    return out


@pytest.mark.parametrize(
    "edit",
    [
        lambda m: m["files"].update({"metrics.json": "not a record"}),
        lambda m: m.update(dirs=5),
        lambda m: m["files"].update({"mine.txt": None}),  # unverifiable: only an old manifest may say so
        lambda m: m["files"].update({"mine.txt": {"size": 5}}),
    ],
    ids=["entry-not-a-record", "dirs-not-a-list", "null-entry", "no-hash"],
)
def test_a_hand_edited_manifest_never_gives_a_traceback_nor_a_users_file_away(tmp_path, capsys, edit):
    out = _hand_edited(tmp_path, "s", edit)
    before = snapshot(tmp_path)
    for via in ("cli", "api"):
        refused(via, lambda v=via: simulate(v, out, overwrite=True), capsys)
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("kind", ["folder", "link", "corrupt"])
def test_a_broken_manifest_is_named_as_such_not_as_missing(tmp_path, capsys, kind):
    out = tmp_path / "s"
    assert simulate("api", out) == 0
    man = out / ".dobtsmc.json"
    text = man.read_text()
    man.unlink()
    if kind == "folder":
        man.mkdir()
    elif kind == "link":
        (tmp_path / "copy.json").write_text(text)
        man.symlink_to(tmp_path / "copy.json")
    else:
        man.write_text("{not json")
    before = snapshot(tmp_path)
    err = refused("cli", lambda: simulate("cli", out, overwrite=True), capsys, ".dobtsmc.json")
    assert "has no .dobtsmc.json" not in err and "not a readable" in err, err
    assert snapshot(tmp_path) == before


def test_interrupt_while_filling_an_empty_folder_leaves_it_empty(tmp_path, capsys, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    calls = []

    def interrupting(real):
        def rename(a, b):  # Ctrl-C between two entries moved into --out
            real(a, b)
            if os.path.dirname(os.fspath(b)) == str(out):
                calls.append(b)
                if len(calls) == 2:
                    raise KeyboardInterrupt

        return rename

    monkeypatch.setattr(os, "rename", interrupting(os.rename))  # (the first implementation's move)
    monkeypatch.setattr(moves, "rename_new", interrupting(moves.rename_new))
    with pytest.raises(KeyboardInterrupt):
        simulate("api", out)
    monkeypatch.undo()
    assert os.listdir(out) == [] and [n for n in os.listdir(tmp_path) if n.startswith(".dobtsmc-")] == []
    assert simulate("cli", out) == 0  # and the same command may use it again


def test_ctrl_c_during_the_commit_waits_for_the_folder_to_be_complete(tmp_path, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()

    def signalling(real):
        def rename(a, b):  # a real SIGINT arriving mid-commit
            real(a, b)
            if os.path.dirname(os.fspath(b)) == str(out):
                os.kill(os.getpid(), signal.SIGINT)

        return rename

    monkeypatch.setattr(os, "rename", signalling(os.rename))
    monkeypatch.setattr(moves, "rename_new", signalling(moves.rename_new))
    with pytest.raises(KeyboardInterrupt, match="written in full"):  # and it says so
        simulate("api", out)
    monkeypatch.undo()
    assert outdir.written_by(str(out)) == "simulate" and outdir.foreign_entries(str(out)) == []
    assert [n for n in os.listdir(tmp_path) if n.startswith(".dobtsmc-")] == []


@pytest.mark.parametrize("existed", [False, True])
def test_an_interrupted_sweep_removes_only_what_it_made(tmp_path, capsys, monkeypatch, existed):
    import dobtsmc.analysis.study.run as run

    out = tmp_path / "w"
    if existed:
        out.mkdir()

    def executor(*a, **k):  # the user saves a note into the new folder, then presses Ctrl-C
        user_file(out / "notes.md", "while it ran\n")
        raise KeyboardInterrupt

    monkeypatch.setattr(run.executors, "executor", executor)
    with pytest.raises(KeyboardInterrupt):
        sweep("api", tmp_path, out)
    assert sorted(os.listdir(out)) == [".dobtsmc.json", "notes.md"]  # still the sweep's, to --resume
    assert (out / "notes.md").read_text() == "while it ran\n"
    monkeypatch.undo()
    assert sweep("cli", tmp_path, out, resume=True) == 0 and (out / "notes.md").read_text() == "while it ran\n"


def test_an_interrupted_sweep_leaves_no_trace(tmp_path, monkeypatch):
    import dobtsmc.analysis.study.run as run

    (tmp_path / "empty").mkdir()
    monkeypatch.setattr(run.executors, "executor", lambda *a, **k: (_ for _ in ()).throw(KeyboardInterrupt))
    for name in ("new", "empty"):
        with pytest.raises(KeyboardInterrupt):
            sweep("api", tmp_path, tmp_path / name)
    assert not (tmp_path / "new").exists() and os.listdir(tmp_path / "empty") == []
    monkeypatch.undo()
    assert sweep("api", tmp_path, tmp_path / "empty") == 0  # an empty folder again: started afresh


def test_sweep_into_a_writable_folder_under_a_read_only_parent(tmp_path, capsys, monkeypatch):
    out = tmp_path / "parent" / "w"
    out.mkdir(parents=True)
    real = os.access
    parent = str(tmp_path / "parent")  # root ignores modes: the parent's are simulated
    monkeypatch.setattr(os, "access", lambda p, m: False if os.fspath(p) == parent else real(p, m))
    assert sweep("cli", tmp_path, out) == 0  # written in place: only the folder itself must be writable
    err = refused("cli", lambda: simulate("cli", tmp_path / "parent" / "s"), capsys, "not writable")
    assert parent in err
    (tmp_path / "ro").mkdir()  # an empty folder of its own that cannot be written: refused before running
    monkeypatch.setattr(os, "access", lambda p, m: False if os.fspath(p).endswith("ro") else real(p, m))
    refused("cli", lambda: simulate("cli", tmp_path / "ro"), capsys, "not writable")


def test_two_runs_filling_one_empty_folder_never_mix(tmp_path, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    a, b = outdir.OutputFolder(out, "simulate"), outdir.OutputFolder(out, "simulate")
    for f, text in ((a, "a\n"), (b, "b\n")):
        for name in ("metrics.json", "scenario.toml"):
            with open(f.path(name), "w") as fh:
                fh.write(text)
    a.commit()
    monkeypatch.setattr(target, "check_target", lambda *a_, **k: str(out))  # b checked before a moved
    with pytest.raises(ConfigError):
        b.commit()
    assert {(out / n).read_text() for n in ("metrics.json", "scenario.toml")} == {"a\n"}
    assert outdir.foreign_entries(str(out)) == [] and not os.path.exists(b.tmp)


def test_a_file_saved_into_the_folder_while_it_is_replaced_is_kept(tmp_path, capsys, monkeypatch):
    out = tmp_path / "s"
    assert simulate("api", out) == 0
    real = manifest.foreign_entries
    seen = []

    def check(folder):  # the user saves a file just after the last --overwrite check (at the commit) passed
        found = real(folder)
        seen.append(folder)
        if len(seen) == 2:
            user_file(out / "late.txt", "saved meanwhile\n")
        return found

    monkeypatch.setattr(manifest, "foreign_entries", check)
    refused("api", lambda: simulate("api", out, overwrite=True), capsys, "late.txt")
    assert (out / "late.txt").read_text() == "saved meanwhile\n"
    assert [n for n in os.listdir(tmp_path) if n.startswith(".dobtsmc-")] == []


def test_out_inside_another_runs_temporary_folder_is_refused(tmp_path, capsys):
    code = "import sys; from dobtsmc.outdir import make_temporary; print(make_temporary(sys.argv[1], 'simulate'))"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    stale = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, env=env)
    stale = stale.stdout.strip()  # a run killed by SIGKILL: the next run beside it removes this folder
    before = snapshot(tmp_path)
    for via in ("cli", "api"):
        refused(via, lambda v=via: simulate(v, os.path.join(stale, "result")), capsys, "temporary folder")
        refused(via, lambda v=via: sweep(v, tmp_path, os.path.join(stale, "w")), capsys, "temporary folder")
    assert {k: v for k, v in snapshot(tmp_path).items() if k != "tiny-study.toml"} == before


def test_build_fmu_never_replaces_a_users_fmu(tmp_path):
    import shutil

    import standin_export

    pytest.importorskip("fmpy")
    if shutil.which("gcc") is None:
        pytest.skip("building an FMU needs gcc")
    from dobtsmc.export.fmu import build_fmu

    standin_export.write_standin(str(tmp_path), "ctl", "double")  # a C export of the user's own
    user_file(tmp_path / "ctl.fmu", "my own FMU, built by hand\n")
    before = snapshot(tmp_path)
    with pytest.raises(ConfigError, match="ctl.fmu"):
        build_fmu(str(tmp_path), "ctl", list(standin_export.NAMES), standin_export.TS, "mine")
    assert snapshot(tmp_path) == before


def test_a_mount_point_is_refused_before_the_run_not_after(tmp_path, capsys):
    mnt = tmp_path / "usb"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(mnt)], capture_output=True).returncode:
        pytest.skip("cannot mount a tmpfs here")
    try:
        refused("cli", lambda: simulate("cli", mnt), capsys, "mount point")  # was: runs, then EXDEV
        assert os.listdir(mnt) == [] and [n for n in os.listdir(tmp_path) if n.startswith(".dobtsmc")] == []
        assert simulate("cli", mnt / "results") == 0  # a folder inside it is fine
        assert sweep("cli", tmp_path, mnt / "w") == 0
    finally:
        subprocess.run(["umount", str(mnt)], capture_output=True)


def test_resume_removes_a_killed_writes_temporary_but_not_a_users_hidden_file(tmp_path, capsys):
    out = tmp_path / "w"
    assert sweep("api", tmp_path, out) == 0
    user_file(out / "parts" / ".my-backup.tmp", "mine\n")  # was deleted: any ".*.tmp" counted as unfinished
    user_file(out / "parts" / ".k3j_9x0a.tmp", "half a Parquet file")  # what a SIGKILL mid-write leaves
    assert sweep("api", tmp_path, out, resume=True) == 0
    assert (out / "parts" / ".my-backup.tmp").read_text() == "mine\n"
    assert not (out / "parts" / ".k3j_9x0a.tmp").exists()


def test_odd_names_are_shown_readably(tmp_path, capsys):
    out = tmp_path / "s"
    assert simulate("api", out) == 0
    with open(os.path.join(os.fsencode(out), b"\xff-mine.txt"), "w") as fh:  # not UTF-8: was shown as \udcff
        fh.write("mine\n")
    before = snapshot(tmp_path)
    refused("cli", lambda: simulate("cli", out, overwrite=True), capsys, "\\xff-mine.txt")
    os.symlink(tmp_path / "nowhere", tmp_path / "dangling")  # was: "which is a file, not a folder"
    refused("cli", lambda: simulate("cli", tmp_path / "dangling" / "sub"), capsys, "broken symbolic link")
    assert {k: v for k, v in snapshot(tmp_path).items() if k != "dangling"} == before


def test_resume_never_rewrites_a_result_file_the_user_edited(tmp_path, capsys):
    out = tmp_path / "w"
    assert sweep("api", tmp_path, out) == 0
    with open(out / "summary.md", "a") as fh:  # was rewritten by the next --resume
        fh.write("\nMy reading of these numbers.\n")
    before = snapshot(tmp_path)
    for via in ("cli", "api"):
        refused(via, lambda v=via: sweep(v, tmp_path, out, resume=True), capsys, "summary.md", "changed")
    assert snapshot(tmp_path) == before
    os.unlink(out / "summary.md")  # moved away: the resume writes it afresh
    assert sweep("cli", tmp_path, out, resume=True) == 0 and (out / "summary.md").is_file()
    assert sweep("cli", tmp_path, out, resume=True) == 0  # its own rewrite is no change


def test_tune_resume_never_rewrites_a_report_the_user_edited(tmp_path, capsys):
    out = tmp_path / "t"
    assert tune("api", out) == 0
    with open(out / "report.md", "a") as fh:
        fh.write("\nNotes for the meeting.\n")
    before = snapshot(tmp_path)
    refused("cli", lambda: tune("cli", out, resume=True), capsys, "report.md", "changed")
    assert snapshot(tmp_path) == before


def test_a_second_tuning_of_one_folder_is_refused_while_one_runs(tmp_path, capsys):
    out = tmp_path / "t"
    assert tune("api", out) == 0
    # tune closed tune.db: no journal left for the garbage collector to fold in between two snapshots later
    # (the last stop's CI failure: the folder changed under a test that compared it)
    assert not (out / "tune.db-wal").exists() and not (out / "tune.db-shm").exists()
    before = snapshot(tmp_path)
    with outdir.store_lock(str(out), "tune"):  # a tuning still running there (its lock held)
        # was: both ran; the second marked the first one's running trial FAIL and crashed
        refused("cli", lambda: tune("cli", out, resume=True), capsys, "in use by another tune")
    assert snapshot(tmp_path) == before
    assert not (out / ".lock").exists()


def test_a_temporary_removed_midway_keeps_its_marker(tmp_path, monkeypatch):
    folder = outdir.OutputFolder(tmp_path / "out", "simulate")
    for n in ("a.csv", "b.csv", "c.csv"):
        user_file(folder.path(n), "x\n")
    real, calls = os.unlink, []

    def unlink(p, *a, **k):  # the run is killed after one entry was removed
        calls.append(p)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(p, *a, **k)

    monkeypatch.setattr(os, "unlink", unlink)
    with pytest.raises(KeyboardInterrupt):
        folder.discard()
    monkeypatch.undo()
    assert os.path.isfile(folder.path(outdir.TMP_MARKER))  # still known as a temporary: removed later


def test_an_edited_file_in_a_result_of_an_earlier_version_is_not_replaced(tmp_path, capsys):
    import time

    old = tmp_path / "sim"  # dobtsmc <= 20a8ae1: top-level names, no hashes, the manifest written last
    for n in ("metrics.json", "tsmc.parquet"):
        user_file(old / n, "old\n", 0o644)
    entries = {"metrics.json": "file", "tsmc.parquet": "file"}
    (old / ".dobtsmc.json").write_text(json.dumps({"written_by": "dobtsmc", "entries": entries}))
    later = time.time() + 60
    with open(old / "metrics.json", "a") as fh:  # the user's remark, after the run: was replaced
        fh.write("my remark\n")
    os.utime(old / "metrics.json", (later, later))
    before = snapshot(tmp_path)
    refused("cli", lambda: simulate("cli", old, overwrite=True), capsys, "metrics.json")
    assert snapshot(tmp_path) == before
