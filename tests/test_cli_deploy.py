"""``auxfab deploy``: the JSON document, pictures, and bad input."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from PIL import Image

from auxfab.core.model import Shape
from auxfab.io import write
from auxfab.mechanism.kinematics import max_free_angle
from conftest import exact, run_main
from designs import non_adjacent_design


def _deploy(capsys, *argv):
    return run_main(capsys, "deploy", *argv)


def test_json_document_of_a_non_adjacent_collision(tmp_path, capsys):
    tess = non_adjacent_design()
    path = write(tess, tmp_path / "t.json")
    code, out, err = _deploy(capsys, path, "--json", "--grid", "4x4")
    assert code == 0, err
    doc = json.loads(out)
    assert set(doc) == {"grid", "rotation", "max_free_angle_deg", "auxetic_range_deg", "limit", "poisson", "area_ratio"}
    assert doc["grid"] == [4, 4] and doc["rotation"] == "ccw"
    ref = max_free_angle(tess, 4, 4, 45.0)
    assert doc["max_free_angle_deg"] == pytest.approx(ref.angle_deg, abs=1e-3)
    lim = doc["limit"]
    assert lim["kind"] == "non-adjacent"
    assert sorted(map(tuple, lim["cells"])) == [(0, 0), (1, 0)]
    # poisson every degree from 1 up to the free angle; a square frame gives -1 throughout
    angles = [p["angle_deg"] for p in doc["poisson"]]
    assert angles == [float(d) for d in range(1, int(doc["max_free_angle_deg"]) + 1)]
    assert all(abs(p["nu_xy"] + 1) < 1e-6 and abs(p["nu_yx"] + 1) < 1e-6 for p in doc["poisson"])
    ratios = [a["ratio"] for a in doc["area_ratio"]]
    assert [a["angle_deg"] for a in doc["area_ratio"]] == angles
    assert all(np.diff(ratios) > 0)  # opening up to 45 degrees
    assert ratios[0] == pytest.approx((math.cos(math.radians(1)) + math.sin(math.radians(1))) ** 2)


def test_free_patch_has_null_limit_and_custom_range(tmp_path, capsys):
    path = write(exact((1.6, 0.0), (0.0, 1.0), amplitude=0.0), tmp_path / "r.json")
    code, out, _ = _deploy(capsys, path, "--json", "--grid", "3x5", "--max-angle", "30")
    assert code == 0
    doc = json.loads(out)
    assert doc["limit"] is None and doc["grid"] == [3, 5]
    assert doc["max_free_angle_deg"] == pytest.approx(30.0)
    assert len(doc["poisson"]) == 30
    # rotating 1.6 x 1 rectangles widen in every direction up to atan(1 / 1.6) = 32.0 deg: the whole range
    assert doc["auxetic_range_deg"] == {"start_deg": 0.0, "end_deg": 30.0}
    code, out, _ = _deploy(capsys, path, "--grid", "3x5")
    assert code == 0 and "auxetic (widens in every direction) from 0.00 to 32.01 deg" in out


def test_rotation_override(tmp_path, capsys):
    path = write(exact((1.0, 0.0), (0.0, 1.0)), tmp_path / "s.json")
    code, out, _ = _deploy(capsys, path, "--json", "--rotation", "cw", "--max-angle", "5")
    assert code == 0 and json.loads(out)["rotation"] == "cw"


def test_text_report_and_pictures(tmp_path, capsys):
    path = write(non_adjacent_design(), tmp_path / "t.json")
    out_dir = tmp_path / "pics"
    code, out, err = _deploy(capsys, path, "--out", out_dir)
    assert code == 0, err
    assert "non-adjacent" in out and "max collision-free angle" in out
    names = sorted(p.name for p in out_dir.iterdir())
    # nothing half-written left behind; the marker lists the three (issue 25)
    assert names == [".auxfab.json", "deploy.gif", "patch.png", "poisson.png"]
    for name in ("patch.png", "poisson.png"):
        with Image.open(out_dir / name) as im:
            assert im.format == "PNG" and im.size[0] > 300
    with Image.open(out_dir / "deploy.gif") as gif:
        assert gif.format == "GIF" and gif.n_frames > 10
        first = np.asarray(gif.convert("RGB"), float)
        gif.seek(gif.n_frames // 2)
        middle = np.asarray(gif.convert("RGB"), float)
    assert np.abs(first - middle).mean() > 1.0  # the patch moves


def test_inexact_pair_tells_the_user_to_optimize(tmp_path, capsys):
    code, out, err = _deploy(capsys, "example:")
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("auxfab: error:") and "auxfab optimize" in err
    tess = exact((1.0, 0.0), (0.0, 1.0))
    pts = tess.t2.points.copy()
    pts[5] += (0.0, 0.01)
    path = write(tess.replace(t2=Shape(pts, tess.t2.anchors, "T2")), tmp_path / "bad.json")
    code, out, err = _deploy(capsys, path, "--json")
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "not an exact dual pair" in err and "auxfab optimize" in err


@pytest.mark.parametrize("args", [["--grid", "4by4"], ["--max-angle", "0"], ["--max-angle", "nan"]])
def test_bad_arguments_exit_2(tmp_path, capsys, args):
    path = write(exact((1.0, 0.0), (0.0, 1.0)), tmp_path / "s.json")
    code, _, err = _deploy(capsys, path, *args)
    assert code == 2 and err.startswith("auxfab: error:") and err.count("\n") == 1


@pytest.mark.parametrize("where", ["file", "under-file"])
def test_output_folder_message_names_the_out_flag(tmp_path, capsys, where):
    """deploy's folder flag is --out: the message said "give a folder path with -o"."""
    path = write(exact((1.0, 0.0), (0.0, 1.0)), tmp_path / "s.json")
    blocker = tmp_path / "afile"
    blocker.write_text("not a folder\n")
    target = blocker if where == "file" else blocker / "pics"
    code, out, err = _deploy(capsys, path, "--max-angle", "5", "--out", target)
    assert code == 2 and out == "" and err.count("\n") == 1, err
    assert str(blocker) in err and "with --out" in err and " -o" not in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "s.json"]
    assert blocker.read_text() == "not a folder\n"
