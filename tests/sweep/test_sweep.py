"""Sweeps: grid parsing, resumability after a kill, executors agree, identical geometry."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from auxfab.cli import main
from auxfab.core.errors import SweepError
from auxfab.sweep import (
    MAX_POINTS,
    MAX_VALUES,
    SweepExecution,
    SweepPoint,
    grid,
    parse_vary,
    point_id,
    run_point,
    sweep,
)

VARY = [("clearance_mm", [0.3, 0.4, 0.5]), ("ring_height_mm", [2.5, 3.0])]


def test_parse_list_and_range():
    assert parse_vary("clearance_mm=0.2,0.3") == ("clearance_mm", [0.2, 0.3])
    assert parse_vary("clearance_mm=0.2:0.4:0.1") == ("clearance_mm", [0.2, 0.3, 0.4])
    assert parse_vary("cell_mm=30:50:10") == ("cell_mm", [30, 40, 50])
    assert parse_vary("x=1:0:-0.5") == ("x", [1.0, 0.5, 0.0])
    # STOP off the grid is not exceeded
    assert parse_vary("x=0:1:0.4") == ("x", [0.0, 0.4, 0.8])


@pytest.mark.parametrize("text", ["clearance_mm", "clearance_mm=", "x=1:0:0.1", "x=0:1:0", "x=0:1", "x=a:b:c",
                                  "1x=2", "x=1,,2", "x=nan,1"])
def test_bad_vary_is_a_sweep_error(text):
    with pytest.raises(SweepError):
        parse_vary(text)


def test_grid_is_cartesian_and_capped():
    g = grid(VARY)
    assert len(g) == 6 and g[0] == {"clearance_mm": 0.3, "ring_height_mm": 2.5}
    assert g[1] == {"clearance_mm": 0.3, "ring_height_mm": 3.0}
    big = [("a", list(range(200))), ("b", list(range(51)))]
    with pytest.raises(SweepError, match="--yes"):
        grid(big)
    assert len(grid(big, yes=True)) == 200 * 51 > MAX_POINTS
    with pytest.raises(SweepError):
        grid([("a", [1]), ("a", [2])])


def test_point_ids_are_stable_and_distinct():
    ids = {point_id(p) for p in grid(VARY)}
    assert len(ids) == 6
    assert point_id({"clearance_mm": 0.3, "ring_height_mm": 2.5}) == "clearance_mm=0.3,ring_height_mm=2.5"


def manifest_versions(folder: Path) -> dict:
    return json.loads((folder / "manifest.json").read_text())["versions"]


def test_scheduler_without_distributed_says_what_to_install(tmp_path, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "distributed" else real(name, *a))
    with pytest.raises(SweepError, match=r"auxfab\[cluster\]"):
        sweep(["example:"], "snap-ring", [("clearance_mm", [0.3])], tmp_path / "s", grid_size=(2, 2),
              execution=SweepExecution(scheduler="tcp://127.0.0.1:1", progress=False))
    assert not (tmp_path / "s").exists()


def test_unknown_key_is_refused_before_running(tmp_path):
    with pytest.raises(SweepError, match="clearence_mm"):
        sweep(["example:"], "snap-ring", [("clearence_mm", [0.3])], tmp_path / "s", grid_size=(2, 2))
    assert not (tmp_path / "s").exists() or not any((tmp_path / "s").iterdir())


def test_failing_point_is_recorded_and_the_sweep_goes_on(tmp_path):
    # a ring taller than half the unit height is refused by the preset; the other point runs
    rows = sweep(["example:"], "snap-ring", [("ring_height_mm", [2.5, 3.5])], tmp_path, grid_size=(2, 2),
                 execution=SweepExecution(workers=1, progress=False))
    assert [r["status"] == "ok" for r in rows] == [True, False]
    assert "h/2" in rows[1]["status"] or "half" in rows[1]["status"]
    assert rows[0]["part_count"] == 4 and rows[0]["total_volume_mm3"] > 0
    assert 0 <= rows[0]["theta_min_deg"] < rows[0]["theta_max_deg"]
    table = (tmp_path / "results.csv").read_text().splitlines()
    assert len(table) == 3 and table[0].startswith("point,ring_height_mm,status")
    doc = json.loads((tmp_path / "results.json").read_text())
    assert [r["point"] for r in doc["rows"]] == [r["point"] for r in rows]
    assert doc["versions"]["manifold3d"] == manifest_versions(Path(rows[0]["folder"]))["manifold3d"] != ""
    assert (tmp_path / "plot_ring_height_mm.png").stat().st_size > 1000
    manifest = json.loads((Path(rows[0]["folder"]) / "manifest.json").read_text())
    assert manifest["joint"]["ring_height_mm"] == 2.5


def test_per_key_cap_says_how_to_fix_it():
    with pytest.raises(SweepError, match=f"at most {MAX_VALUES}.*even with --yes.*larger STEP"):
        parse_vary(f"clearance_mm=0:{MAX_VALUES}:0.5")
    assert len(parse_vary(f"x=1:{MAX_VALUES}:1")[1]) == MAX_VALUES  # the cap itself is allowed


@pytest.mark.parametrize("varies, words", [
    ([("clearance_mm", ["a", "b"])], ("clearance_mm=a", "must be a number")),
    ([("clearance_mm", [0.2, -1])], ("clearance_mm=-1", "out of range")),
    # a value that no combination allows: lip_mm (0.5 only) must exceed clearance_mm
    ([("clearance_mm", [0.2, 0.6]), ("lip_mm", [0.5])], ("clearance_mm=0.6", "must exceed")),
    ([("cell_mm", [40, -5])], ("--vary cell_mm -5", "positive")),
    ([("height_mm", [6, 0])], ("--vary height_mm 0", "positive")),
    ([("height_mm", [6, "x"])], ("--vary height_mm", "'x' is not a number")),
    ([("kerf_mm", [0.1, 5])], ("--vary kerf_mm 5", "[0, 5)")),
    ([("angle_deg", [10, 90])], ("--vary angle_deg 90", "[0, 90)")),
])
def test_bad_values_are_refused_before_any_point_runs(tmp_path, varies, words):
    out = tmp_path / "s"
    with pytest.raises(SweepError) as info:
        sweep(["example:"], "snap-ring", varies, out, grid_size=(2, 2),
              execution=SweepExecution(workers=1, progress=False))
    for w in words:
        assert w in str(info.value), str(info.value)
    assert not out.exists()


def test_values_invalid_only_together_are_left_to_their_points():
    from auxfab.core.errors import JointError
    from auxfab.fab.joints import load_preset
    from auxfab.sweep.grid import check_values as _check_values

    # clearance 0.6 runs with lip 0.7; only the (0.6, 0.5) point will fail, as its own row
    varies = [("clearance_mm", [0.2, 0.6]), ("lip_mm", [0.7, 0.5])]
    assert _check_values("snap-ring", varies, ("example:",), (2, 2), {}) is None
    preset = load_preset("snap-ring")
    assert preset.replace(clearance_mm=0.6, lip_mm=0.7).params["clearance_mm"] == 0.6
    with pytest.raises(JointError, match="lip_mm"):
        preset.replace(clearance_mm=0.6, lip_mm=0.5)
    # a value that no combination can run with is refused up front
    with pytest.raises(SweepError, match="clearance_mm"):
        _check_values("snap-ring", [("clearance_mm", [0.2, 0.8]), ("lip_mm", [0.7, 0.5])], ("example:",), (2, 2), {})


def test_cli_refuses_bad_values_in_one_line_and_writes_nothing(tmp_path, capsys):
    for vary in ("clearance_mm=a,b", "cell_mm=-5"):
        out = tmp_path / "o"
        assert main(["sweep", "--vary", vary, "--grid", "2x2", "-o", str(out)]) == 2
        captured = capsys.readouterr()
        err = captured.err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("auxfab: error: --vary"), err
        assert captured.out == "" and not out.exists()


def test_ring_taller_than_a_varied_height_fails_at_its_point_and_the_cli_exits_1(tmp_path, capsys):
    # ring_height_mm 2.5 fits h = 6 but not h = 4 (h/2 = 2): only fabricating that point can tell
    vary = [("height_mm", [6, 4]), ("ring_height_mm", [2.5])]
    seen = []

    def on_row(row):
        seen.append(json.loads((tmp_path / "results.json").read_text()))

    rows = sweep(["example:"], "snap-ring", vary, tmp_path, grid_size=(2, 2),
                 execution=SweepExecution(workers=1, progress=False, on_row=on_row))
    assert [r["status"] == "ok" for r in rows] == [True, False]
    assert "h/2 = 2" in rows[1]["status"]
    # the file written while a point was pending says so; the last one is complete
    assert [(d["complete"], d["points_total"], len(d["rows"])) for d in seen] == [(False, 2, 1), (True, 2, 2)]
    final = json.loads((tmp_path / "results.json").read_text())
    assert final["complete"] is True and final["points_total"] == 2 and len(final["rows"]) == 2
    # the CLI reruns nothing (both points are done) and exits 1 with the count of failed points
    code = main(["sweep", "--vary", "height_mm=6,4", "--vary", "ring_height_mm=2.5", "--grid", "2x2",
                 "-o", str(tmp_path)])
    captured = capsys.readouterr()
    assert code == 1
    assert "2 points, 1 ok, 1 failed" in captured.out
    assert "1 of 2 sweep points failed" in captured.err and "already done" in captured.err
    assert captured.err.count("sweep: [") == 0


def _rows_recorded(out) -> int:
    try:
        return len(json.loads((out / "results.json").read_text())["rows"])
    except (OSError, ValueError):  # not written yet
        return 0


@pytest.mark.slow
def test_killed_sweep_resumes_without_redoing_done_points(tmp_path):
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "auxfab", "sweep", "--joint", "snap-ring", "--grid", "2x2", "--workers", "1",
           "--vary", "clearance_mm=0.3:0.4:0.05", "--vary", "ring_height_mm=2.5,3", "-o", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 300
    # killed once results.json holds 3 rows: while the next point computes, not while a file is being
    # replaced (a SIGKILL then leaves that write's temporary behind, by design, until it is a day old)
    while time.time() < deadline and _rows_recorded(out) < 3:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = {p.parent.name: p.stat().st_mtime_ns for p in out.glob("*/row.json")}
    assert 3 <= len(done) < 6, "the sweep should be killed half way"
    # whatever results file the kill left holds complete rows only
    if (out / "results.json").exists():
        rows = json.loads((out / "results.json").read_text())["rows"]
        assert {r["point"] for r in rows} <= set(done)
    assert not list(out.glob(".*.part"))
    rerun = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stderr
    assert f"{len(done)} already done" in rerun.stderr
    rows = json.loads((out / "results.json").read_text())["rows"]
    assert len(rows) == 6 and all(r["status"] == "ok" for r in rows)
    for name, mtime in done.items():  # done points were not run again
        assert (out / name / "row.json").stat().st_mtime_ns == mtime
    assert rerun.stderr.count("sweep: [") == 6 - len(done)


@pytest.mark.slow
def test_dask_gives_the_same_rows_as_the_local_pool(tmp_path):
    distributed = pytest.importorskip("distributed")
    vary = [("clearance_mm", [0.3, 0.45])]
    local = sweep(["example:"], "snap-ring", vary, tmp_path / "local", grid_size=(2, 2),
                  execution=SweepExecution(workers=2, progress=False))
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = sweep(["example:"], "snap-ring", vary, tmp_path / "dask", grid_size=(2, 2),
                       execution=SweepExecution(scheduler=cluster.scheduler_address, progress=False))
    drop = ("wall_s", "folder", "cache")  # which of two racing points computes the cache entry varies
    assert [{k: v for k, v in r.items() if k not in drop} for r in local] == \
           [{k: v for k, v in r.items() if k not in drop} for r in remote]
    for rows, folder in ((local, "local"), (remote, "dask")):  # the entry is computed once, the other waits for it
        assert sorted(r["cache"] for r in rows) == ["hit", "miss"]
        assert len(list((tmp_path / folder / ".cache").iterdir())) == 1
    assert all(r["status"] == "ok" and len(r["geometry_sha1"]) == 40 for r in local)
    assert local[0]["geometry_sha1"] != local[1]["geometry_sha1"]  # the clearance changes the cuts


@pytest.mark.slow  # over 10 s: the slow lane (CI runs both)
def test_same_point_twice_gives_identical_geometry(tmp_path):
    with pytest.raises(SweepError):  # clearance is not a bridge key: refused up front by sweep()
        sweep(["example:"], "bridge-pla", [("clearance_mm", [0.3])], tmp_path / "c")
    point = SweepPoint(0, {"width_mm": 0.9}, ("example:",), "bridge-pla", (2, 2), {}, str(tmp_path / "a"))
    again = SweepPoint(0, {"width_mm": 0.9}, ("example:",), "bridge-pla", (2, 2), {}, str(tmp_path / "b"))
    r1, r2 = run_point(point), run_point(again)
    assert r1["status"] == "ok", r1["status"]
    assert r1["geometry_sha1"] == r2["geometry_sha1"]
    assert r1["total_volume_mm3"] == r2["total_volume_mm3"]


def test_cli_sweep_bad_ranges_exit_2(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["sweep", "--vary", "clearance_mm=1:0:0.1", "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("auxfab: error:") and "empty" in err[0]
    assert main(["sweep", "--vary", "clearance_mm=0:10000:0.5", "--vary", "ring_height_mm=1:3:0.1",
                 "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--yes" in err[0]
    assert not out.exists()


# -- issue 11: identity, ownership, signals, caps --------------------------------------------

def _tree(folder: Path) -> dict[str, bytes | None]:
    return {p.relative_to(folder).as_posix(): (None if p.is_dir() else p.read_bytes())
            for p in sorted(folder.rglob("*"))}


def _refused(code: int, err: str, *words: str) -> str:
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("auxfab: error: "), err
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def test_issue_11_total_points_are_capped_before_the_grid_is_built():
    from auxfab.sweep import MAX_TOTAL

    big = [("a", list(range(1000))), ("b", list(range(1000)))]
    for yes in (False, True):
        with pytest.raises(SweepError, match=f"at most {MAX_TOTAL} points in all, even with --yes"):
            grid(big, yes=yes)
    # 10^10 points from two capped keys: counted, never listed
    huge = [("a", range(MAX_VALUES)), ("b", range(MAX_VALUES))]
    with pytest.raises(SweepError, match="10000000000 points"):
        grid(huge, yes=True)
    assert len(grid([("a", list(range(MAX_TOTAL // 10))), ("b", list(range(10)))], yes=True)) == MAX_TOTAL


def test_issue_11_cli_refuses_two_keys_of_10_10_points_in_one_line(tmp_path, capsys):
    code = main(["sweep", "--vary", f"clearance_mm=0:{MAX_VALUES - 1}:1", "--vary",
                 f"ring_height_mm=0:{MAX_VALUES - 1}:1", "--yes", "-o", str(tmp_path / "s")])
    _refused(code, capsys.readouterr().err, "10000000000 points", "even with --yes")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("address, words", [
    ("foo", ("not a Dask scheduler address", "missing port")),
    ("http://host:8786", ("unknown scheme 'http'",)),
    ("tcp://127.0.0.1:99999", ("out of range",)),
    ("tcp://h:abc", ("not a Dask scheduler address",)),
    ("::::", ("not a Dask scheduler address",)),
    ("tcp://127.0.0.1:1", ("cannot reach", "refused")),
    ("tcp://no-such-host.invalid:8786", ("cannot reach",)),
], ids=["no-port", "http", "port-range", "port-text", "colons", "refused", "unknown-host"])
def test_issue_11_bad_scheduler_is_exit_2_one_line_and_leaves_no_folder(address, words, tmp_path, capsys):
    out = tmp_path / "s"
    code = main(["sweep", "--vary", "clearance_mm=0.3", "--grid", "2x2", "-o", str(out), "--scheduler", address])
    _refused(code, capsys.readouterr().err, *words)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", ["results.csv", "results.json", "plot_clearance_mm.png"])
def test_issue_11_sweep_never_overwrites_the_users_own_files(name, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / name).write_bytes(b"the user's own " + name.encode())
    (tmp_path / "notes.txt").write_text("mine")
    before = _tree(tmp_path)
    code = main(["sweep", "--vary", "clearance_mm=0.3,0.4", "--grid", "2x2", "-o", "."])
    _refused(code, capsys.readouterr().err, name, "did not write")
    assert _tree(tmp_path) == before


def test_issue_11_a_foreign_folder_at_a_point_name_is_refused(tmp_path, capsys):
    (tmp_path / "clearance_mm=0.3").mkdir()
    (tmp_path / "clearance_mm=0.3" / "row.json").write_text('{"point": "clearance_mm=0.3", "status": "ok"}')
    (tmp_path / "clearance_mm=0.4").write_text("a file where a point folder goes")
    before = _tree(tmp_path)
    code = main(["sweep", "--vary", "clearance_mm=0.3,0.4", "--grid", "2x2", "-o", str(tmp_path)])
    _refused(code, capsys.readouterr().err, "clearance_mm=0.3/", "clearance_mm=0.4")
    assert _tree(tmp_path) == before


def test_issue_11_a_resume_with_another_configuration_is_refused(tmp_path, capsys):
    from auxfab.io import read, write

    out = tmp_path / "s"
    preset = tmp_path / "mine.toml"
    preset.write_text((Path(__file__).parents[2] / "joints" / "snap-ring.toml").read_text())
    args = ["sweep", "--joint", str(preset), "--vary", "clearance_mm=0.3", "--grid", "1x2", "-o", str(out)]
    assert main(args) == 0
    capsys.readouterr()
    first = _tree(out)
    row = json.loads((out / "clearance_mm=0.3" / "row.json").read_text())
    assert len(row["config"]) == 16
    other = tmp_path / "other.json"
    tess = read("example:")
    write(tess.replace(t1=tess.t1.__class__(tess.t1.points * 1.01, tess.t1.anchors, tess.t1.name),
                       t2=tess.t2.__class__(tess.t2.points * 1.01, tess.t2.anchors, tess.t2.name)), other)
    for change, what in ((["--grid", "2x2"], "--grid differs"), ([str(other)], "input tessellation differs")):
        assert main(args + change) == 2
        _refused(2, capsys.readouterr().err, "another configuration", what, "never mixes")
    preset.write_text(preset.read_text() + "\n# a comment changes nothing\n")
    assert main(args) == 0  # the same preset values: the same sweep, resumed
    assert "1 already done" in capsys.readouterr().err
    text = preset.read_text().splitlines()
    edited = [ln.replace("\"auto\"", "2.7") if ln.startswith("ring_height_mm") else ln for ln in text]
    assert edited != text
    preset.write_text("\n".join(edited) + "\n")
    assert main(args) == 2
    _refused(2, capsys.readouterr().err, "joint preset differs")
    assert {k: v for k, v in _tree(out).items() if not k.startswith("results")} == \
        {k: v for k, v in first.items() if not k.startswith("results")}


def test_issue_11_an_interrupted_point_is_not_recorded(tmp_path):
    from auxfab.sweep import executors, results

    point = SweepPoint(0, {"clearance_mm": 0.3}, ("example:",), "snap-ring", (1, 2), {}, str(tmp_path), "c" * 16)
    executors._Interrupt.requested = True
    try:
        with pytest.raises(KeyboardInterrupt):
            run_point(point)
    finally:
        executors._Interrupt.requested = False
    assert list(tmp_path.iterdir()) == []
    # a row of another configuration (or none) is not done
    (tmp_path / point.id).mkdir()
    (tmp_path / point.id / "row.json").write_text(json.dumps({"point": point.id, "config": "d" * 16}))
    assert results.done_row(point) is None


def _interrupt(cmd, out: Path, group: bool) -> subprocess.CompletedProcess:
    """Start ``cmd``, wait until one point is done and another runs, then SIGINT it (or its process group)."""
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONWARNINGS="ignore")
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                            start_new_session=True)
    deadline = time.time() + 300
    while time.time() < deadline and not (list(out.glob("*/row.json")) and list(out.glob(".*.tmp-*"))):
        time.sleep(0.05)
    if group:
        os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal does
    else:
        os.kill(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=300)
    return subprocess.CompletedProcess(cmd, proc.returncode, stdout, stderr)


@pytest.mark.slow
@pytest.mark.parametrize("workers, group", [(2, False), (2, True), (1, True)],
                         ids=["pool-parent-signal", "pool-ctrl-c", "one-process-ctrl-c"])
def test_issue_11_ctrl_c_stops_the_workers_exits_130_and_the_rerun_retries(workers, group, tmp_path):
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "auxfab", "sweep", "--grid", "1x2", "--workers", str(workers),
           "--vary", "clearance_mm=0.3:0.4:0.05", "-o", str(out)]
    r = _interrupt(cmd, out, group)
    assert r.returncode == 130, r.stderr
    assert "Traceback" not in r.stderr and "interrupted" in r.stderr
    done = {p.parent.name: p.stat().st_mtime_ns for p in out.glob("*/row.json")}
    assert 1 <= len(done) < 3
    time.sleep(2)  # workers that were told to stop are gone: nothing appears later
    assert {p.parent.name for p in out.glob("*/row.json")} == set(done)
    rows = [json.loads((out / n / "row.json").read_text()) for n in done]
    assert all(r["status"] == "ok" for r in rows), [r["status"] for r in rows]  # no fake failure recorded
    # nothing half-written: no temporaries, complete result rows only
    assert not [p for p in out.rglob(".*") if p.name not in (".auxfab.json", ".cache")]
    partial = json.loads((out / "results.json").read_text())
    assert {r["point"] for r in partial["rows"]} == set(done) and partial["complete"] is False
    rerun = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stderr
    assert f"{len(done)} already done" in rerun.stderr
    assert rerun.stderr.count("sweep: [") == 3 - len(done)
    final = json.loads((out / "results.json").read_text())
    assert final["complete"] and [r["status"] for r in final["rows"]] == ["ok"] * 3
    for name, mtime in done.items():
        assert (out / name / "row.json").stat().st_mtime_ns == mtime


def test_issue_11_sweep_refuses_a_run_output_folder(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", "--grid", "1x2", "-o", str(out), "--quiet"]) == 0
    capsys.readouterr()
    before = _tree(tmp_path)
    code = main(["sweep", "--vary", "clearance_mm=0.3", "--grid", "1x2", "-o", str(out)])
    _refused(code, capsys.readouterr().err, "run output, not a sweep")
    assert _tree(tmp_path) == before
