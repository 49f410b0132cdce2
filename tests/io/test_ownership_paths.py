"""Issue 25: nothing outside its folder.

Every path auxfab removes or writes through a folder's ``.auxfab.json``
marker resolves inside that folder (``io.ownership.resolve_inside``); a
crafted marker is refused in one line and changes nothing outside.  A command
that writes fixed names into a folder follows ``run``'s ownership rule, and a
command's own input is never replaced without ``--force``.  A resumed sweep
runs again the points whose files changed, and a sweep over other keys clears
the plots and point folders auxfab wrote for the old ones, and nothing else.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from auxfab.core.errors import ExportError
from auxfab.io.ownership import (
    MARKER,
    check_marker,
    clean_stale,
    file_record,
    is_inside,
    read_marker,
    refused_names,
    remove_files,
    resolve_inside,
    unsafe_reason,
    write_files,
)
from conftest import run_main


def tree(folder: Path) -> dict[str, object]:
    """Every entry below ``folder``: bytes of files, link targets, None for folders."""
    out: dict[str, object] = {}
    for p in sorted(folder.rglob("*")):
        rel = p.relative_to(folder).as_posix()
        out[rel] = ("link", os.readlink(p)) if p.is_symlink() else None if p.is_dir() else p.read_bytes()
    return out


def one_line_error(code: int, err: str, *words: str) -> str:
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("auxfab: error: ") and "Traceback" not in err, err
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def write_marker_doc(folder: Path, kind: str, files: dict[str, list], **extra) -> None:
    """A marker written by hand, as one that arrives with a downloaded folder."""
    doc = {"format": "auxfab.owned/1", "kind": kind, **extra, "files": files}
    (folder / MARKER).write_text(json.dumps(doc), encoding="utf-8")


@pytest.fixture
def no_long_stages(monkeypatch):
    """Fail the test if a command gets as far as the stages or a sweep point (a refusal must come first)."""
    import auxfab.pipeline
    import auxfab.sweep.executors

    def boom(*a, **k):
        raise AssertionError("the command ran its stages instead of refusing up front")

    monkeypatch.setattr(auxfab.pipeline, "_prepare", boom)
    monkeypatch.setattr(auxfab.sweep.executors, "run_point", boom)


# -- the one helper ------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["..", "../x", "a/../../x", ".cache/../../v/data.csv", "/etc/passwd", "C:/x",
                                  "c:x", "a\\..\\b", "a\0b", "", ".", "./a", "a//b", "a/", "\ud800"])
def test_unsafe_names_are_named_with_a_reason(name, tmp_path):
    assert unsafe_reason(name)
    with pytest.raises(ExportError, match="auxfab refuses it"):
        resolve_inside(tmp_path, name)


@pytest.mark.parametrize("name", ["results.csv", ".cache/0123.json", "p=1/parts/t1.stl", "a..b", "...x", "ab:c"])
def test_plain_names_resolve_inside(name, tmp_path):
    assert unsafe_reason(name) is None
    assert resolve_inside(tmp_path, name) == tmp_path / name


def test_symlinks_on_the_way_or_at_the_end_that_lead_out_are_refused(tmp_path):
    box, outside = tmp_path / "box", tmp_path / "outside"
    box.mkdir()
    outside.mkdir()
    (outside / "data.csv").write_text("mine")
    (box / ".cache").symlink_to(outside)
    (box / "inner").mkdir()
    (box / "inner" / "f").write_text("x")
    (box / "up").symlink_to(outside / "data.csv")
    (box / "side").symlink_to(box / "inner")  # inside, but auxfab never writes through a linked folder
    assert not is_inside(box, ".cache/data.csv")
    assert not is_inside(box, "up")
    assert not is_inside(box, "side/f")
    assert is_inside(box, "inner/f")


def test_read_marker_drops_unsafe_records_and_check_marker_names_them(tmp_path):
    write_marker_doc(tmp_path, "sweep", {"results.csv": [[1, "0" * 64]], "../x": [[1, "0" * 64]],
                                         "/etc/passwd": [[1, "0" * 64]]})
    assert set(read_marker(tmp_path)["files"]) == {"results.csv"}
    assert refused_names(tmp_path) == ["../x", "/etc/passwd"]
    with pytest.raises(ExportError, match=r"lists '\.\./x' \(and 1 more\), which has a '\.\.' component"):
        check_marker(tmp_path)


def test_write_files_refuses_a_name_outside_and_writes_nothing(tmp_path):
    box = tmp_path / "box"
    box.mkdir()
    with pytest.raises(ExportError, match="auxfab refuses it"):
        write_files(box, {"ok.txt": b"1", "../escape.txt": b"2"}, kind="sweep")
    assert not (tmp_path / "escape.txt").exists() and not (box / "ok.txt").exists()


# -- finding 1: a crafted marker makes sweep delete a file outside its folder --------------------

def crafted_sweep_folder(tmp_path: Path) -> tuple[Path, Path]:
    victim = tmp_path / "v" / "data.csv"
    victim.parent.mkdir()
    victim.write_bytes(b"id,value\n1,precious\n")
    folder = tmp_path / "downloaded"
    (folder / ".cache").mkdir(parents=True)
    write_marker_doc(folder, "sweep", {".cache/../../v/data.csv": [file_record(victim)]})
    return folder, victim


def test_finding_1_crafted_marker_cannot_make_sweep_delete_outside(tmp_path, capsys, no_long_stages):
    folder, victim = crafted_sweep_folder(tmp_path)
    before = victim.read_bytes()
    code, _, err = run_main(capsys, "sweep", "--vary", "clearance_mm=0.3", "--grid", "1x2", "-o", folder)
    one_line_error(code, err, "'.cache/../../v/data.csv'", "has a '..' component", "refuses")
    assert victim.read_bytes() == before


def test_finding_1_prune_and_remove_files_keep_the_outside_file(tmp_path):
    from auxfab.sweep.cache import prune

    folder, victim = crafted_sweep_folder(tmp_path)
    before = victim.read_bytes()
    assert prune(folder) == []
    assert remove_files(folder, [".cache/../../v/data.csv"]) == []
    assert victim.read_bytes() == before


@pytest.mark.parametrize("command", [["run", "--grid", "1x2"], ["coupon", "--vary", "clearance_mm=0.3,0.4"]])
def test_run_and_coupon_refuse_a_crafted_marker_in_one_line(command, tmp_path, capsys, no_long_stages):
    victim = tmp_path / "victim.txt"
    victim.write_text("mine")
    folder = tmp_path / "out"
    folder.mkdir()
    write_marker_doc(folder, "run", {"../victim.txt": [file_record(victim)]})
    code, _, err = run_main(capsys, *command, "-o", folder)
    one_line_error(code, err, "'../victim.txt'", "refuses")
    assert victim.read_text() == "mine"


# -- property: no clean-up changes anything outside, whatever the marker says --------------------

PARTS = st.sampled_from(["..", ".", "", ".cache", "outside", "data.csv", "sub", "x.bin", "link", "C:", "a\\..",
                         "\0", "p=1", "results.csv"])
NAMES = st.one_of(
    st.lists(PARTS, min_size=1, max_size=6).map("/".join),
    st.lists(PARTS, min_size=1, max_size=4).map(lambda p: "/" + "/".join(p)),
    st.sampled_from([".cache/../../outside/data.csv", "link/data.csv", ".cache/data.csv", "p=1/../../outside/x.bin"]),
)


def plant(base: Path, links: tuple[bool, bool]) -> tuple[Path, Path]:
    """``base/outside`` (the user's files) and ``base/box`` (the folder), with links from box to outside."""
    outside, box = base / "outside", base / "box"
    (outside / "sub").mkdir(parents=True)
    (outside / "data.csv").write_bytes(b"a,b\n1,2\n")
    (outside / "x.bin").write_bytes(bytes(range(256)))
    (outside / "sub" / "x.bin").write_bytes(b"deep")
    box.mkdir()
    if links[0]:
        (box / ".cache").symlink_to(outside, target_is_directory=True)
    else:
        (box / ".cache").mkdir()
    if links[1]:
        (box / "link").symlink_to(outside, target_is_directory=True)
        (box / "results.csv").symlink_to(outside / "data.csv")
    return outside, box


def record_for(box: Path, outside: Path, name: str) -> list:
    """The record that makes ``name`` look like auxfab's: that of the file it reaches, when it reaches one."""
    try:
        target = Path(os.path.abspath(os.path.join(box, name)))
        if target.is_file():
            return file_record(target)
    except (ValueError, OSError):
        pass
    return file_record(outside / "data.csv")


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(names=st.lists(NAMES, min_size=1, max_size=6), kind=st.sampled_from(["sweep", "run"]),
       links=st.tuples(st.booleans(), st.booleans()))
def test_no_clean_up_changes_anything_outside_its_folder(names, kind, links):
    from auxfab.io.outfolder import install as _install
    from auxfab.sweep import _clear_stale
    from auxfab.sweep.cache import prune

    with tempfile.TemporaryDirectory() as d:
        base = Path(d)
        outside, box = plant(base, links)
        write_marker_doc(box, kind, {n: [record_for(box, outside, n)] for n in names},
                         points=[n.split("/")[0] for n in names] + ["p=1"])
        (box / "p=1").mkdir()  # a stale point folder whose own marker is crafted too
        write_marker_doc(box / "p=1", "run", {n: [record_for(box / "p=1", outside, n)] for n in names})
        before = tree(outside)
        prune(box)
        remove_files(box, names)
        clean_stale(box, older_than=-1)
        _clear_stale(box, set(), [])
        if kind == "run":
            staged = base / ".box.tmp-00000000"
            staged.mkdir()
            (staged / "manifest.json").write_text("{}")
            try:
                _install(staged, box)
            except ExportError:
                pass  # a refusal is fine; a change outside is not
            shutil.rmtree(staged, ignore_errors=True)
        assert tree(outside) == before


# -- finding 2: commands overwrite user files silently ---------------------------------------------

@pytest.fixture
def square(tmp_path) -> Path:
    from auxfab.io import write
    from conftest import exact

    return write(exact((1.0, 0.0), (0.0, 1.0)), tmp_path / "s.json")


@pytest.fixture
def no_deploy_check(monkeypatch):
    """Fail the test if deploy gets as far as its collision search."""
    import auxfab.mechanism.kinematics

    def boom(*a, **k):
        raise AssertionError("deploy ran instead of refusing its --out folder up front")

    monkeypatch.setattr(auxfab.mechanism.kinematics, "max_free_angle", boom)


def test_finding_2_deploy_out_into_a_user_folder_keeps_their_patch_png(square, tmp_path, capsys, no_deploy_check):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "patch.png").write_bytes(b"my own drawing")
    (mine / "notes.txt").write_text("notes")
    before = tree(mine)
    code, out, err = run_main(capsys, "deploy", square, "--max-angle", "5", "--out", mine)
    one_line_error(code, err, str(mine), "patch.png", "not written by auxfab", "--out")
    assert out == "" and tree(mine) == before


def test_finding_2_a_second_deploy_into_its_own_folder_replaces_its_pictures(square, tmp_path, capsys):
    pics = tmp_path / "pics"
    code, _, err = run_main(capsys, "deploy", square, "--max-angle", "5", "--grid", "2x2", "--out", pics)
    assert code == 0, err
    assert read_marker(pics)["kind"] == "deploy"
    assert set(read_marker(pics)["files"]) == {"patch.png", "poisson.png", "deploy.gif"}
    (pics / "notes.txt").write_text("mine")  # a user's file beside them is kept, not in the way
    first = (pics / "patch.png").read_bytes()
    code, _, err = run_main(capsys, "deploy", square, "--max-angle", "8", "--grid", "2x2", "--out", pics)
    assert code == 0, err
    assert (pics / "patch.png").read_bytes() != first  # drawn to 8 degrees now
    assert (pics / "notes.txt").read_text() == "mine"
    assert sorted(p.name for p in pics.iterdir()) == [MARKER, "deploy.gif", "notes.txt", "patch.png",
                                                      "poisson.png"]


@pytest.mark.parametrize("case", ["changed", "run-folder"])
def test_finding_2_deploy_refuses_a_changed_picture_or_another_commands_folder(case, square, tmp_path, capsys,
                                                                              no_deploy_check):
    pics = tmp_path / "pics"
    pics.mkdir()
    if case == "changed":  # deploy wrote it, then the user edited it: theirs now
        (pics / "patch.png").write_bytes(b"deploy's")
        write_marker_doc(pics, "deploy", {"patch.png": [file_record(pics / "patch.png")]})
        (pics / "patch.png").write_bytes(b"edited by the user")
        words = ("patch.png", "did not write (or which changed since)")
    else:
        write_marker_doc(pics, "run", {})
        words = ("auxfab run output, not a deploy one",)
    before = tree(pics)
    code, _, err = run_main(capsys, "deploy", square, "--out", pics)
    one_line_error(code, err, *words, "--out")
    assert tree(pics) == before


def test_finding_2_optimize_does_not_replace_its_own_input_without_force(tmp_path, capsys):
    from auxfab.io import read, write

    x = write(read("example:"), tmp_path / "x.json")
    os.link(x, tmp_path / "hard.json")
    before = x.read_bytes()
    for target in (x, tmp_path / "." / "x.json", tmp_path / "hard.json"):
        code, out, err = run_main(capsys, "optimize", x, "-o", target, "--points", "40")
        one_line_error(code, err, "is the input", "--force")
        assert x.read_bytes() == before and out == ""
    code, out, err = run_main(capsys, "optimize", x, "-o", x, "--points", "40", "--force")
    assert code == 0, err
    assert x.read_bytes() != before and "report" in json.loads(x.read_text())


def test_tessellate_does_not_replace_its_own_one_shape_input_without_force(tmp_path, capsys):
    from auxfab.io import read, write

    shape = write(read("example:").t1, tmp_path / "shape.json")
    before = shape.read_bytes()
    code, out, err = run_main(capsys, "tessellate", shape, "-o", shape, "--candidates", "1", "--partner", "none")
    one_line_error(code, err, "is the input", "--force")
    assert shape.read_bytes() == before and out == ""


def test_a_file_the_user_names_may_be_replaced(tmp_path, capsys):
    mine = tmp_path / "mine.json"
    mine.write_text("{}")
    code, _, err = run_main(capsys, "optimize", "example:", "-o", mine, "--points", "40")
    assert code == 0, err
    assert "report" in json.loads(mine.read_text())


# -- finding 3: a resume trusts row.json; another key's points and plots stay ---------------------

CLEARANCE = [("clearance_mm", [0.3, 0.4])]


def run_sweep(out: Path, varies=CLEARANCE) -> tuple[list[dict], list[str]]:
    """Sweep the example on a 1x2 patch in this process: ``(rows, ids of the points that ran)``."""
    from auxfab.sweep import SweepExecution, sweep

    ran: list[str] = []
    rows = sweep(["example:"], "snap-ring", varies, out, grid_size=(1, 2),
                 execution=SweepExecution(workers=1, progress=False, on_row=lambda row: ran.append(row["point"])))
    return rows, ran


@pytest.fixture(scope="module")
def swept(tmp_path_factory) -> Path:
    """A finished two-point sweep, written once; tests copy it."""
    out = tmp_path_factory.mktemp("swept") / "s"
    rows, ran = run_sweep(out)
    assert [r["status"] for r in rows] == ["ok", "ok"] and len(ran) == 2
    return out


@pytest.fixture
def sweep_copy(swept, tmp_path) -> Path:
    return Path(shutil.copytree(swept, tmp_path / "s", symlinks=True))


def test_finding_3_an_untouched_resume_runs_nothing(sweep_copy):
    rows, ran = run_sweep(sweep_copy)
    assert ran == [] and [r["status"] for r in rows] == ["ok", "ok"]


def test_finding_3_resume_reruns_a_point_whose_file_was_deleted(sweep_copy):
    gone = sweep_copy / "clearance_mm=0.3" / "plate1.stl"
    data = gone.read_bytes()
    gone.unlink()
    rows, ran = run_sweep(sweep_copy)
    assert ran == ["clearance_mm=0.3"] and [r["status"] for r in rows] == ["ok", "ok"]
    assert gone.read_bytes() == data  # the same point, built again


def test_finding_3_resume_reruns_a_point_whose_file_changed_and_keeps_the_change(sweep_copy):
    edited = sweep_copy / "clearance_mm=0.4" / "layout.svg"
    edited.write_text("<svg>my annotations</svg>")
    rows, ran = run_sweep(sweep_copy)
    assert ran == ["clearance_mm=0.4"]
    # the changed file is the user's now: the run refuses to overwrite it, and the point's status says so
    assert rows[0]["status"] == "ok" and "layout.svg" in rows[1]["status"]
    assert edited.read_text() == "<svg>my annotations</svg>"


def test_finding_3_an_edited_row_json_is_the_users_and_the_resume_is_refused(sweep_copy, capsys, no_long_stages):
    row = sweep_copy / "clearance_mm=0.3" / "row.json"
    row.write_text(row.read_text().replace('"ok"', '"ok, checked by hand"'))
    before = tree(sweep_copy)
    code, _, err = run_main(capsys, "sweep", "--vary", "clearance_mm=0.3,0.4", "--grid", "1x2", "-o", sweep_copy)
    one_line_error(code, err, "clearance_mm=0.3/", "did not write")
    assert tree(sweep_copy) == before


def test_finding_3_a_sweep_over_another_key_clears_what_auxfab_wrote_for_the_old_one(sweep_copy):
    (sweep_copy / "clearance_mm=0.3" / "notes.txt").write_text("my print notes")
    (sweep_copy / "plot_mine.png").write_bytes(b"my plot")
    (sweep_copy / "clearance_mm=0.3" / "parts" / "mine.stl").write_bytes(b"my part")
    rows, ran = run_sweep(sweep_copy, [("ring_height_mm", [2.5])])
    assert ran == ["ring_height_mm=2.5"] and [r["status"] for r in rows] == ["ok"]
    assert not (sweep_copy / "clearance_mm=0.4").exists()
    assert not (sweep_copy / "plot_clearance_mm.png").exists()
    # the user's files stay, and only they (and the folders that hold them)
    kept = sweep_copy / "clearance_mm=0.3"
    assert sorted(p.relative_to(kept).as_posix() for p in kept.rglob("*")) == [
        MARKER, "notes.txt", "parts", "parts/mine.stl"]
    assert (kept / "notes.txt").read_text() == "my print notes" and (kept / "parts" / "mine.stl").read_bytes() \
        == b"my part"
    assert (sweep_copy / "plot_mine.png").read_bytes() == b"my plot"
    assert read_marker(sweep_copy)["points"] == ["ring_height_mm=2.5"]
    listed = (sweep_copy / "results.csv").read_text()
    assert "ring_height_mm=2.5" in listed and "clearance_mm" not in listed
