"""Issue 11: never lose a user's file.

A folder is auxfab's to update only as far as its ``.auxfab.json`` marker
says: a rerun replaces the files the earlier run wrote and keeps every other
file (the input included); a non-empty folder without the marker is refused;
auxfab's own stale temporaries are removed, and nothing else.  Every case
uses real user files and checks that they survive byte for byte.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from auxfab import cli, io
from auxfab.io.ownership import MARKER, STALE_SECONDS, clean_stale, read_marker, survey
from conftest import run_main

ENV = dict(os.environ, MPLBACKEND="Agg", PYTHONWARNINGS="ignore")


def tree(folder: Path) -> dict[str, bytes | None]:
    """Every entry below ``folder`` with its bytes (None for a folder)."""
    return {p.relative_to(folder).as_posix(): (None if p.is_dir() else p.read_bytes())
            for p in sorted(folder.rglob("*"))}


def one_line_error(code: int, err: str, *words: str) -> str:
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("auxfab: error: ") and "Traceback" not in err, err
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


@pytest.fixture(scope="module")
def earlier(tmp_path_factory) -> Path:
    """A 1x2 output folder, written once; tests copy it."""
    out = tmp_path_factory.mktemp("earlier") / "out"
    assert cli.main(["run", "--grid", "1x2", "-o", str(out), "--quiet"]) == 0
    return out


def _copy(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst, symlinks=True)
    return dst


# -- folders that auxfab did not write ---------------------------------------------------------

def test_issue_11_a_foreign_manifest_does_not_make_a_folder_auxfabs(tmp_path, capsys):
    app = tmp_path / "app"
    app.mkdir()
    (app / "manifest.json").write_text('{"name": "pwa"}')
    (app / "index.html").write_text("<html>x</html>")
    before = tree(tmp_path)
    code, out, err = run_main(capsys, "run", "--grid", "2x2", "-o", app)
    line = one_line_error(code, err, "index.html", "manifest.json", "not written by auxfab")
    assert "optimize" not in err and out == ""  # refused before the pipeline ran
    assert "choose another folder" in line
    assert tree(tmp_path) == before


def test_issue_11_a_home_like_folder_is_refused_and_untouched(tmp_path, capsys):
    home = tmp_path / "home"
    (home / "Documents").mkdir(parents=True)
    (home / ".bashrc").write_text("export PS1='$ '\n")
    (home / "Documents" / "thesis.tex").write_text("\\documentclass{article}")
    (home / "manifest.json").write_text("{}")
    before = tree(tmp_path)
    code, _, err = run_main(capsys, "run", "--grid", "2x2", "-o", home, "--quiet")
    one_line_error(code, err, ".bashrc", "Documents")
    assert tree(tmp_path) == before


def test_issue_11_an_output_of_an_older_auxfab_without_marker_is_refused(earlier, tmp_path, capsys):
    old = _copy(earlier, tmp_path / "old")
    (old / MARKER).unlink()
    before = tree(tmp_path)
    code, _, err = run_main(capsys, "run", "--grid", "2x2", "-o", old, "--quiet")
    one_line_error(code, err, "no .auxfab.json marker")
    assert tree(tmp_path) == before


# -- a rerun keeps what the user added ------------------------------------------------------------

def test_issue_11_rerun_keeps_user_files_and_the_input(earlier, tmp_path, capsys):
    out = _copy(earlier, tmp_path / "out")
    design = out / "my_design.json"
    io.write(io.read("example:"), design)
    user = {
        "notes.txt": b"print at 0.2 mm\n",
        "sliced.3mf": b"PK\x03\x04 a slicer project",
        "photos/front.jpg": b"\xff\xd8\xff\xe0 jpeg",
        "parts/README": b"glue T1 first",
        "my_design.json": design.read_bytes(),
    }
    for rel, data in user.items():
        (out / rel).parent.mkdir(parents=True, exist_ok=True)
        (out / rel).write_bytes(data)
    code, _, err = run_main(capsys, "run", design, "--grid", "2x2", "-o", out, "--quiet")
    assert code == 0, err
    for rel, data in user.items():
        assert (out / rel).read_bytes() == data, rel
    m = json.loads((out / "manifest.json").read_text())
    assert m["grid"] == [2, 2] and m["input"] == str(design)
    # the marker lists exactly what auxfab wrote; the user's files are foreign, and the old 1x2 plate is gone
    owned, foreign = survey(out, read_marker(out))
    assert sorted(foreign) == sorted(user)
    listed = {n for names in m["files"].values() for n in names} | {"manifest.json"}
    assert set(owned) == listed == set(read_marker(out)["files"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no temporaries beside it


def test_issue_11_run_dot_from_inside_an_earlier_output_folder(earlier, tmp_path):
    out = _copy(earlier, tmp_path / "out")
    (out / "notes.txt").write_text("mine")
    io.write(io.read("example:"), out / "my_design.json")
    design = (out / "my_design.json").read_bytes()
    inode = out.stat().st_ino
    r = subprocess.run([sys.executable, "-m", "auxfab", "run", "my_design.json", "--grid", "2x2", "-o", ".",
                        "--quiet"], cwd=out, capture_output=True, text=True, env=ENV, timeout=300)
    assert r.returncode == 0, r.stderr
    assert out.stat().st_ino == inode  # updated in place: the shell's current folder still exists
    assert (out / "notes.txt").read_text() == "mine" and (out / "my_design.json").read_bytes() == design
    assert json.loads((out / "manifest.json").read_text())["grid"] == [2, 2]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


@pytest.mark.parametrize("change, words", [
    (lambda out: (out / "layout.svg").write_text("<svg>edited by hand</svg>"), ("layout.svg", "changed since")),
    (lambda out: (out / "plate7.stl").write_text("solid mine"), ("plate7.stl",)),
    (lambda out: (out / "parts" / "T9_r9c9.stl").write_text("solid mine"), ("parts/T9_r9c9.stl",)),
    (lambda out: ((out / "deployed.png").unlink(), (out / "deployed.png").mkdir()), ("deployed.png/",)),
], ids=["edited-layout", "foreign-plate", "foreign-part", "folder-at-a-file-name"])
def test_issue_11_a_foreign_file_where_the_run_writes_is_refused_before_the_pipeline(change, words, earlier,
                                                                                      tmp_path, capsys):
    out = _copy(earlier, tmp_path / "out")
    change(out)
    before = tree(tmp_path)
    code, _, err = run_main(capsys, "run", "--grid", "2x2", "-o", out)
    one_line_error(code, err, *words, "auxfab would overwrite")
    assert "optimize" not in err  # progress was on: nothing ran
    assert tree(tmp_path) == before


def test_issue_11_a_symlinked_parts_folder_is_not_written_through(earlier, tmp_path, capsys):
    out = _copy(earlier, tmp_path / "out")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "keep.txt").write_text("mine")
    import shutil

    shutil.rmtree(out / "parts")
    (out / "parts").symlink_to(elsewhere, target_is_directory=True)
    before = tree(tmp_path)
    code, _, err = run_main(capsys, "run", "--grid", "2x2", "-o", out, "--quiet")
    one_line_error(code, err, "parts")
    assert tree(tmp_path) == before


def test_issue_11_run_refuses_a_sweep_folder(tmp_path, capsys):
    from auxfab.io.ownership import write_marker

    folder = tmp_path / "sw"
    folder.mkdir()
    write_marker(folder, "sweep", {})
    (folder / "results.csv").write_text("point,status\n")
    before = tree(tmp_path)
    code, _, err = run_main(capsys, "run", "--grid", "2x2", "-o", folder, "--quiet")
    one_line_error(code, err, "sweep", "not a run output")
    assert tree(tmp_path) == before


# -- temporaries ------------------------------------------------------------------------------

def _age(path: Path, seconds: float) -> None:
    """Set the mtime of ``path`` and of everything below it ``seconds`` into the past."""
    t = time.time() - seconds
    for p in [*path.rglob("*"), path]:
        os.utime(p, (t, t), follow_symlinks=False)


def _killed_run_temporary(parent: Path) -> Path:
    """Start a real run and SIGKILL it while it writes its temporary folder."""
    proc = subprocess.Popen([sys.executable, "-m", "auxfab", "run", "--grid", "2x2", "-o", str(parent / "out"),
                             "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV)
    deadline = time.time() + 300
    try:
        while time.time() < deadline:
            found = [p for p in parent.glob(".out.tmp-*") if (p / MARKER).exists()]
            if found and any(found[0].rglob("*.stl")):
                proc.send_signal(signal.SIGKILL)
                proc.wait()
                return found[0]
            if proc.poll() is not None:
                pytest.fail("the run ended before it could be killed")
            time.sleep(0.005)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    pytest.fail("no temporary folder appeared")


def _killed_atomic_write(parent: Path) -> Path:
    """A process killed (SIGKILL) inside atomic_path leaves its marked .part folder."""
    code = ("import os, signal, sys\nfrom auxfab.io.atomic import atomic_path\n"
            "cm = atomic_path(sys.argv[1]); tmp = cm.__enter__(); tmp.write_text('half')\n"
            "os.kill(os.getpid(), signal.SIGKILL)\n")
    r = subprocess.run([sys.executable, "-c", code, str(parent / "results.json")], env=ENV, timeout=120)
    assert r.returncode == -signal.SIGKILL
    (part,) = parent.glob(".results.json.*.part")
    return part


@pytest.mark.slow
def test_issue_11_stale_temporaries_of_killed_runs_are_removed_and_nothing_else(tmp_path):
    parent = tmp_path / "work"
    parent.mkdir()
    stale_run = _killed_run_temporary(parent)
    stale_part = _killed_atomic_write(parent)
    (parent / "sub").mkdir()
    deeper = _killed_atomic_write(parent / "sub")
    _age(deeper, STALE_SECONDS + 3600)
    # look-alikes without auxfab's marker, and a user's .part file, all old
    lookalike = parent / ".thesis.tmp-abcdefgh"
    lookalike.mkdir()
    (lookalike / "chapter1.tex").write_text("mine")
    (parent / ".video.abcdefgh.part").mkdir()
    (parent / ".video.abcdefgh.part" / "video.mp4").write_bytes(b"\x00" * 10)
    (parent / "download.part").write_text("half a download")
    recent = parent / ".plan.tmp-zzzzzzzz"  # marked but fresh: a run in progress
    recent.mkdir()
    (recent / MARKER).write_text(stale_run.joinpath(MARKER).read_text())
    for p in (stale_run, stale_part, lookalike, parent / ".video.abcdefgh.part", parent / "download.part"):
        _age(p, STALE_SECONDS + 3600)
    kept = {p: tree(p) if p.is_dir() else p.read_bytes()
            for p in (lookalike, parent / ".video.abcdefgh.part", recent)}
    r = subprocess.run([sys.executable, "-m", "auxfab", "run", "--grid", "1x2", "-o", str(parent / "out"),
                        "--quiet"], capture_output=True, text=True, env=ENV, timeout=300)
    assert r.returncode == 0, r.stderr
    assert not stale_run.exists() and not stale_part.exists()
    for p, content in kept.items():
        assert tree(p) == content, p
    assert (parent / "download.part").read_text() == "half a download"
    assert deeper.exists()  # not in the run's parent folder: not looked at
    assert (parent / "out" / "manifest.json").is_file()


def test_issue_11_clean_stale_needs_the_name_and_the_marker(tmp_path):
    from auxfab.io.ownership import mark_temporary

    marked_named = tmp_path / ".out.tmp-abc_1234"
    marked_other_name = tmp_path / ".out.tmp-longer-name"
    named_unmarked = tmp_path / ".out.tmp-abcd1234"
    fake_marker = tmp_path / ".x.abcd1234.part"
    for p in (marked_named, marked_other_name, named_unmarked, fake_marker):
        p.mkdir()
    mark_temporary(marked_named)
    mark_temporary(marked_other_name)
    (named_unmarked / "data").write_text("mine")
    (fake_marker / MARKER).write_text('{"format": "something else"}')
    for p in tmp_path.iterdir():
        _age(p, STALE_SECONDS + 60)
    assert clean_stale(tmp_path) == [marked_named]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [".out.tmp-longer-name", ".out.tmp-abcd1234", ".x.abcd1234.part"])
    mark_temporary(named_unmarked)  # now marked, but touched just now
    assert clean_stale(tmp_path) == []


def test_issue_11_atomic_path_leaves_nothing_on_success_or_error(tmp_path):
    from auxfab.io.atomic import atomic_path

    with atomic_path(tmp_path / "a.txt") as tmp:
        assert tmp.name == "a.txt" and tmp.parent.name.endswith(".part") and (tmp.parent / MARKER).exists()
        tmp.write_text("ok")
    with pytest.raises(RuntimeError):
        with atomic_path(tmp_path / "b.txt") as tmp:
            tmp.write_text("half")
            raise RuntimeError("disk full")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]
    assert (tmp_path / "a.txt").read_text() == "ok"


# -- the command line ---------------------------------------------------------------------

NOT_UTF8 = os.fsdecode(b"out\xff")  # what Python makes of a non-UTF-8 byte in argv


@pytest.mark.parametrize("argv, flag", [
    (["run", "--grid", "2x2", "-o", "{x}", "--quiet"], "-o/--output"),
    (["sweep", "--vary", "clearance_mm=0.3", "-o", "{x}"], "-o/--out"),
    (["optimize", "example:", "-o", "{x}.json"], "-o/--output"),
    (["optimize", "example:", "--plot", "{x}.png"], "--plot"),
    (["deploy", "T.json", "--out", "{x}"], "--out"),
    (["tessellate", "S.png", "-o", "{x}.json"], "-o/--output"),
    (["run", "--grid", "2x2", "-o", "", "--quiet"], "-o/--output"),
], ids=["run", "sweep", "optimize", "plot", "deploy", "tessellate", "empty"])
def test_issue_11_output_paths_that_are_not_utf8_or_empty(argv, flag, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    bad = "" if "" in argv else NOT_UTF8
    argv = [a.replace("{x}", bad) for a in argv]
    code, out, err = run_main(capsys, *argv)
    line = one_line_error(code, err, f"argument {flag}")
    assert ("not valid UTF-8" in line and "out\\xff" in line) or "empty" in line
    assert list(tmp_path.iterdir()) == [] and out == ""


@pytest.mark.parametrize("argv", [["run", "--grid", "2x2", "-o"], ["sweep", "--vary", "clearance_mm=0.3", "-o"]])
def test_issue_11_real_non_utf8_bytes_in_argv(argv, tmp_path):
    r = subprocess.run([sys.executable, "-m", "auxfab", *argv, b"out\xff"], cwd=tmp_path, capture_output=True,
                       env=ENV, timeout=120)
    err = r.stderr.decode("utf-8", "replace")
    assert r.returncode == 2 and len(err.strip().splitlines()) == 1 and "not valid UTF-8" in err, err
    assert r.stdout == b"" and list(tmp_path.iterdir()) == []


def test_issue_11_internal_errors_are_one_line_and_the_traceback_needs_debug(tmp_path, capsys, monkeypatch):
    from auxfab.commands import metric

    def broken(args):
        return {}["a bug"]

    monkeypatch.setattr(metric, "run", broken)
    code, _, err = run_main(capsys, "metric", "example:")
    assert code == 1 and err.strip().splitlines() == [
        "auxfab: internal error: KeyError: 'a bug' (a bug in auxfab; rerun with --debug for the traceback and "
        "report it)"]
    for argv in (["--debug", "metric", "example:"], ["metric", "example:", "--debug"]):
        code, _, err = run_main(capsys, *argv)
        assert code == 1
        assert err.startswith("Traceback") and "in broken" in err and err.strip().endswith("report it)")


def test_issue_11_bad_input_is_still_exit_2_with_debug(capsys):
    code, _, err = run_main(capsys, "--debug", "metric", "no/such/file.json")
    one_line_error(code, err, "no such file")


def test_issue_11_a_broken_symlink_as_output_is_refused_and_kept(tmp_path, capsys):
    link = tmp_path / "out"
    link.symlink_to(tmp_path / "gone")
    code, _, err = run_main(capsys, "run", "--grid", "2x2", "-o", link, "--quiet")
    one_line_error(code, err, "broken symbolic link")
    assert link.is_symlink() and os.readlink(link) == str(tmp_path / "gone")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


@pytest.mark.slow
def test_issue_11_concurrent_reruns_into_one_folder_do_not_mix(earlier, tmp_path):
    """Two runs installing into one earlier output folder at once: the folder ends as one of them, whole."""
    out = _copy(earlier, tmp_path / "out")
    (out / "notes.txt").write_text("mine")
    procs = [subprocess.Popen([sys.executable, "-m", "auxfab", "run", "--grid", grid, "-o", str(out), "--quiet"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=ENV)
             for grid in ("2x2", "1x3")]
    for p in procs:
        assert p.wait(timeout=600) == 0, p.stderr.read()
    m = json.loads((out / "manifest.json").read_text())
    listed = {n for names in m["files"].values() for n in names} | {"manifest.json"}
    owned, foreign = survey(out, read_marker(out))
    assert set(owned) == listed and foreign == ["notes.txt"]
    assert len(m["files"]["stl"]) - 1 == m["grid"][0] * m["grid"][1]  # the parts of that run, plus its plate
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
