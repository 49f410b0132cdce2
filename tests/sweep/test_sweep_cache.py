"""The sweep's stage cache: the same rows as without it, hits after the first point, entries trusted only as written."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from auxfab.cli import main
from auxfab.inputs import load
from auxfab.io import write
from auxfab.io.jsonfmt import json_safe
from auxfab.io.ownership import read_marker, write_files
from auxfab.pipeline import PREPARE_FIELDS, RunConfig, prepare
from auxfab.run_config import FLAT_FIELDS
from auxfab.sweep import RUN_KEYS, SweepExecution, SweepPoint, run_point, sweep
from auxfab.sweep.cache import FOLDER, FORMAT, entry_name, input_hash, read_entry, stage_key, write_entry
from designs import non_adjacent_design

#: RunConfig fields that optimize, repair and the deploy check never see: a new field must be put here or
#: in PREPARE_FIELDS (and so in the cache key), which is what this list makes someone decide.
NOT_PREPARE = {"joint", "cell_mm", "cell_search", "height_mm", "angle_deg", "kerf_mm", "bed_mm", "sheet_mm",
               "labels", "step", "output", "progress", "joint_overrides", "clean_stale", "jobs"}

#: A value other than the default for each flat RunConfig option (RunConfig.of).
OTHER = {"inputs": ("other.json",), "joint": "bridge-pla", "grid": (2, 3), "cell_mm": 30.0, "cell_search": False,
         "height_mm": 5.0,
         "angle_deg": 10.0, "kerf_mm": 0.1, "bed_mm": (200.0, 200.0), "sheet_mm": (300.0, 300.0),
         "labels": "off", "step": True, "output": "elsewhere", "frame": "square", "rotation": "cw", "points": 80,
         "prefer": "auxetic", "merge": "edge", "fit": "none", "repair_target_deg": 20.0, "max_angle_deg": 40.0,
         "progress": False, "joint_overrides": {"clearance_mm": 0.4}, "clean_stale": False, "jobs": 2,
         "pick": (1, 2), "min_anchor_angle": 30.0, "min_hinge_radius": 0.0,
         "fit_keep_range": 0.5}


def _without(row: dict, *keys: str) -> dict:
    return {k: v for k, v in row.items() if k not in keys}


def test_the_key_follows_exactly_the_fields_prepare_reads():
    fields = set(FLAT_FIELDS)
    assert fields == set(PREPARE_FIELDS) | NOT_PREPARE and not set(PREPARE_FIELDS) & NOT_PREPARE
    assert set(OTHER) == fields
    assert not set(RUN_KEYS) & set(PREPARE_FIELDS)  # today no sweep key changes the prepared tessellation
    sha = "1" * 64
    base = stage_key(sha, RunConfig.of())
    for name in sorted(fields - {"inputs"}):  # the input counts by content: its hash
        changed = stage_key(sha, RunConfig.of(**{name: OTHER[name]}))
        assert (changed != base) == (name in PREPARE_FIELDS), name
    assert stage_key(sha, RunConfig.of(inputs=("other.json",))) == base
    assert stage_key("2" * 64, RunConfig.of()) != base


def test_prepare_sees_only_its_fields():
    plain = prepare(RunConfig.of(grid=(2, 2), progress=False))
    others = {k: OTHER[k] for k in NOT_PREPARE if k not in ("progress", "output")}
    other = prepare(RunConfig.of(grid=(2, 2), progress=False, **others))
    assert other.tessellation.isclose(plain.tessellation, atol=0.0)
    assert other.deploy == plain.deploy


def test_an_entry_round_trips_exactly_with_the_repair(tmp_path):
    write(non_adjacent_design(), tmp_path / "design.json")
    # the designed collision is at a sharp corner, which the corner constraint would open
    config = RunConfig.of(inputs=(str(tmp_path / "design.json"),), grid=(2, 2), progress=False,
                          min_anchor_angle=0.0, min_hinge_radius=0.0)
    fresh = prepare(config)
    assert fresh.deploy.repair is not None and fresh.deploy.repair.status == "reached"  # it ran
    assert "repair" in fresh.tessellation.metadata
    out = tmp_path / "sweep"
    out.mkdir()
    write_entry(out, "k" * 32, fresh)
    back = read_entry(out, "k" * 32)
    assert back is not None and back.cache is None and back.timings == {}
    for a, b in zip(back.tessellation.shapes, fresh.tessellation.shapes):
        assert np.array_equal(a.points, b.points) and a.anchors == b.anchors and a.name == b.name
    assert np.array_equal(back.tessellation.u, fresh.tessellation.u)
    assert np.array_equal(back.tessellation.v, fresh.tessellation.v)
    assert back.tessellation.frame.family == fresh.tessellation.frame.family
    assert back.tessellation.rotation == fresh.tessellation.rotation
    assert dict(back.tessellation.metadata) == json_safe(dict(fresh.tessellation.metadata))
    assert back.optimize.to_dict() == json_safe(fresh.optimize.to_dict())
    assert back.deploy.to_dict() == json_safe(fresh.deploy.to_dict())  # what manifest.json shows
    assert read_marker(out)["files"][entry_name("k" * 32)]  # auxfab's own file, listed in the sweep's marker


def test_an_entry_is_trusted_only_as_auxfab_wrote_it(tmp_path):
    key = "a" * 32
    out = tmp_path / "sweep"
    out.mkdir()
    assert read_entry(out, key) is None  # absent
    write_entry(out, key, prepare(RunConfig.of(grid=(1, 2), progress=False)))
    good = (out / entry_name(key)).read_bytes()
    assert FORMAT.encode() in good  # the "another format" entry below differs from it
    assert read_entry(out, key) is not None

    # the same bytes that auxfab did not write there (a copy, or listed under another name): foreign
    (out / entry_name("b" * 32)).write_bytes(good)
    assert read_entry(out, "b" * 32) is None
    # changed since it was written, though still a well-formed entry (another geometry)
    doc = json.loads(good)
    doc["tessellation"]["shapes"][0]["points"][0][0] += 0.125
    (out / entry_name(key)).write_text(json.dumps(doc))
    assert read_entry(out, key) is None
    # a link at the entry's name, even to the good bytes
    (tmp_path / "elsewhere.json").write_bytes(good)
    os.remove(out / entry_name(key))
    os.symlink(tmp_path / "elsewhere.json", out / entry_name(key))
    assert read_entry(out, key) is None
    os.remove(out / entry_name(key))

    # listed in the marker as auxfab's, but not an entry of that key: ignored, never an error
    points = json.loads(good)
    points["tessellation"]["shapes"][0]["points"] = "many"
    bad = {"not JSON": b"{\"format\": ", "a list": b"[]", "another format": good.replace(FORMAT.encode(), b"x/1"),
           "another key": good.replace(key.encode(), b"c" * 32), "no deploy": _drop(good, "deploy"),
           "points not numbers": json.dumps(points).encode(), "no tessellation": _drop(good, "tessellation")}
    for what, data in bad.items():
        write_files(out, {entry_name(key): data}, kind="sweep")
        assert read_entry(out, key) is None, what


def _drop(data: bytes, name: str) -> bytes:
    doc = json.loads(data)
    del doc[name]
    return json.dumps(doc).encode()


def test_a_cached_sweep_gives_the_rows_of_an_uncached_one_and_a_resume_reuses_it(tmp_path):
    vary = [("clearance_mm", [0.3, 0.4])]
    out = tmp_path / "cached"
    rows = sweep(["example:"], "snap-ring", vary, out, grid_size=(1, 2),
                 execution=SweepExecution(workers=1, progress=False))
    assert [r["status"] for r in rows] == ["ok", "ok"] and [r["cache"] for r in rows] == ["miss", "hit"]
    entries = sorted((out / FOLDER).iterdir())
    assert len(entries) == 1 and entry_name(entries[0].stem) in read_marker(out)["files"]
    plain = [run_point(SweepPoint(1, {"clearance_mm": 0.4}, ("example:",), "snap-ring", (1, 2), {},
                                  str(tmp_path / "plain"), rows[1]["config"], cache=False))]
    assert plain[0]["cache"] == "off" and not (tmp_path / "plain" / FOLDER).exists()
    assert plain[0]["geometry_sha1"] == rows[1]["geometry_sha1"]  # the same solids, to the bit
    assert _without(plain[0], "wall_s", "folder", "cache") == _without(rows[1], "wall_s", "folder", "cache")
    hit, computed = (json.loads((Path(r["folder"]) / "manifest.json").read_text()) for r in (rows[1], plain[0]))
    assert hit["cache"] == {"status": "hit", "key": entries[0].stem} and "cache" not in computed
    assert "optimize" not in hit["seconds"] and "optimize" in computed["seconds"]  # the saving, visible
    assert hit["deploy"] == computed["deploy"]
    assert _without(hit["report"], "seconds") == _without(computed["report"], "seconds")
    table = (out / "results.csv").read_text().splitlines()
    assert table[0].endswith(",cache,folder") and table[2].split(",")[-2] == "hit"

    # resumed with one more value: the done points stay, the new one reads the same entry
    stamp = entries[0].stat().st_mtime_ns
    more = sweep(["example:"], "snap-ring", [("clearance_mm", [0.3, 0.4, 0.45])], out, grid_size=(1, 2),
                 execution=SweepExecution(workers=1, progress=False))
    assert [r["cache"] for r in more] == ["miss", "hit", "hit"] and more[2]["status"] == "ok"
    assert sorted((out / FOLDER).iterdir()) == entries and entries[0].stat().st_mtime_ns == stamp


def test_a_corrupted_entry_is_recomputed_and_kept(tmp_path, capsys):
    out = tmp_path / "sweep"
    point = SweepPoint(0, {"clearance_mm": 0.3}, ("example:",), "snap-ring", (1, 2), {}, str(out), "c" * 16,
                       input_hash(load(["example:"])))
    first = run_point(point)
    assert first["cache"] == "miss"
    (entry,) = (out / FOLDER).iterdir()
    doc = json.loads(entry.read_text())
    doc["tessellation"]["shapes"][0]["points"][0][0] += 0.125  # a well-formed entry of another geometry
    entry.write_text(json.dumps(doc))
    damaged = entry.read_bytes()
    capsys.readouterr()
    again = run_point(point)
    err = capsys.readouterr().err
    assert again["status"] == "ok" and again["cache"] == "miss"
    assert again["geometry_sha1"] == first["geometry_sha1"]  # computed afresh, not from the damaged entry
    assert entry.read_bytes() == damaged  # changed since auxfab wrote it: not auxfab's to overwrite
    assert "warning: sweep cache:" in err and "ignored and kept" in err and "delete the file" in err


def test_a_file_where_the_cache_folder_goes_is_refused(tmp_path, capsys):
    (tmp_path / FOLDER).write_text("the user's own")
    code = main(["sweep", "--vary", "clearance_mm=0.3", "--grid", "1x2", "-o", str(tmp_path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and FOLDER in err[0] and "did not write" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == [FOLDER]


@pytest.mark.slow
def test_points_that_prepare_differently_get_entries_of_their_own(tmp_path):
    sha = input_hash(load(["example:"]))
    out = tmp_path / "sweep"

    def point(i: int, clearance: float, points: int) -> dict:
        p = SweepPoint(i, {"clearance_mm": clearance}, ("example:",), "snap-ring", (1, 2), {"points": points},
                       str(out), "c" * 16, sha)
        return run_point(p)

    rows = [point(0, 0.3, 100), point(1, 0.35, 80), point(2, 0.4, 80)]
    assert [r["status"] for r in rows] == ["ok"] * 3
    assert [r["cache"] for r in rows] == ["miss", "miss", "hit"]
    assert len(list((out / FOLDER).iterdir())) == 2
    assert rows[0]["geometry_sha1"] != rows[1]["geometry_sha1"]  # 80 points per tile: another tessellation
    keys = [json.loads((Path(r["folder"]) / "manifest.json").read_text())["cache"]["key"] for r in rows]
    assert keys[0] != keys[1] == keys[2]


def test_entries_of_other_releases_are_pruned_and_nothing_else(tmp_path):
    out = tmp_path / "sweep"
    rows = sweep(["example:"], "snap-ring", [("clearance_mm", [0.3])], out, grid_size=(1, 2),
                 execution=SweepExecution(workers=1, progress=False))
    assert rows[0]["cache"] == "miss"
    (current,) = (out / FOLDER).iterdir()
    doc = json.loads(current.read_text())
    old = {**doc, "versions": {**doc["versions"], "manifold3d": "0.0.1"}, "key": "0" * 32}  # an older release
    old_bytes = json.dumps(old).encode()
    write_files(out, {entry_name("0" * 32): old_bytes, entry_name("1" * 32): b"{not json"}, kind="sweep")
    write_files(out, {entry_name("2" * 32): old_bytes}, kind="sweep")
    (out / entry_name("2" * 32)).write_bytes(old_bytes + b" ")  # changed since auxfab wrote it: the user's now
    (out / entry_name("3" * 32)).write_bytes(old_bytes)  # never auxfab's
    write_files(out, {entry_name("4" * 32): old_bytes}, kind="sweep")
    os.remove(out / entry_name("4" * 32))  # listed, but gone

    again = sweep(["example:"], "snap-ring", [("clearance_mm", [0.3])], out, grid_size=(1, 2),
                  execution=SweepExecution(workers=1, progress=False))  # the point is done: the rerun only tidies
    assert again == rows
    left = sorted(p.name for p in (out / FOLDER).iterdir())
    assert left == sorted([current.name, f"{'2' * 32}.json", f"{'3' * 32}.json"])
    listed = read_marker(out)["files"]
    assert entry_name(current.stem) in listed and entry_name("2" * 32) in listed  # the changed file stays listed
    assert not {entry_name(k * 32) for k in "014"} & set(listed)
    assert read_entry(out, current.stem) is not None  # this release's entry is still read
