"""The editor's HTTP API (``auxfab.server``) through Starlette's TestClient: every endpoint, the bad uploads.

The jobs run in the real worker pool (spawned processes), one at a time.
"""

from __future__ import annotations

import io
import struct
import time
import zipfile
import zlib
from pathlib import Path

import pytest

from auxfab.design.metric import evaluate
from auxfab.io import jsonfmt
from auxfab.server import editor, limits
from auxfab.server.jobs import JobManager

DATA = Path(__file__).parents[1] / "data"


@pytest.fixture(scope="module")
def manager():
    m = JobManager(max_jobs=1)
    yield m
    m.shutdown()
    assert not m.root.exists()


@pytest.fixture(scope="module")
def client(manager):
    from starlette.testclient import TestClient

    from auxfab.server import create_app

    app = create_app(manager=manager)
    # the editor's own page: its origin and its token (tests/server/test_server_security.py sends the others)
    with TestClient(app, headers={"origin": "http://testserver", "x-auxfab-token": app.state.token}) as c:
        yield c


@pytest.fixture(scope="module")
def example_doc(client):
    return client.get("/api/example").json()["tessellation"]


def _wait(client, job_id: str, timeout: float = 240.0) -> dict:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        doc = client.get(f"/api/jobs/{job_id}").json()
        if doc["state"] != "running":
            return doc
        time.sleep(0.1)
    raise AssertionError(f"job {job_id} still running after {timeout} s")


def _png(width: int, height: int) -> bytes:
    """A PNG whose header claims ``width x height`` grey pixels (its data is a few bytes)."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 64)) + chunk(b"IEND", b"")


# -- the page and the synchronous endpoints --------------------------------------

def test_page_and_assets_come_from_the_package(client):
    page = client.get("/")
    assert page.status_code == 200 and '<script type="module" src="/static/app.js">' in page.text
    assert "https://" not in page.text  # no CDN
    js = client.get("/static/app.js")
    assert js.status_code == 200 and "/api/metric" in js.text
    three = client.get("/static/vendor/three.module.min.js")
    assert three.status_code == 200 and len(three.content) > 100_000
    assert "MIT License" in client.get("/static/vendor/LICENSE-three.txt").text
    assert client.get("/static/../server/app.py").status_code == 404


def test_example_and_metric_match_the_python_metric(client, example_doc):
    view = client.get("/api/example").json()
    tess = jsonfmt.from_document(example_doc)
    assert view["metric"]["depdis"] == pytest.approx(evaluate(tess).depdis, abs=1e-12)
    edited = {**example_doc, "shapes": [dict(s) for s in example_doc["shapes"]]}
    pts = [list(p) for p in edited["shapes"][0]["points"]]
    pts[edited["shapes"][0]["anchors"][1]][0] += 5.0  # drag an anchor by 5 px
    edited["shapes"][0]["points"] = pts
    r = client.post("/api/metric", json={"tessellation": edited})
    assert r.status_code == 200
    got = r.json()
    want = evaluate(jsonfmt.from_document(edited))
    assert got["depdis"] == pytest.approx(want.depdis, abs=1e-12)
    assert got["depdis"] != pytest.approx(view["metric"]["depdis"], abs=1e-6)
    assert got["shapes"][0]["cdd_edges"] == pytest.approx(list(want.shapes[0].cdd_edges), abs=1e-12)
    assert len(got["shapes"][0]["template"]) == 4


def test_metric_refuses_bad_requests(client, example_doc, monkeypatch):
    bad_json = client.post("/api/metric", content=b"{not json", headers={"content-type": "application/json"})
    assert bad_json.status_code == 400 and "not JSON" in bad_json.json()["error"]
    assert client.post("/api/metric", json=[1, 2]).status_code == 400
    one = client.post("/api/metric", json={"tessellation": {**example_doc, "shapes": example_doc["shapes"][:1]}})
    assert one.status_code == 422 and "needs a tessellation" in one.json()["error"]
    monkeypatch.setattr(limits, "MAX_POINTS", 50)
    many = client.post("/api/metric", json={"tessellation": example_doc})
    assert many.status_code == 422 and "at most 50 per shape" in many.json()["error"]
    monkeypatch.setattr(limits, "MAX_BODY_BYTES", 1000)
    big = client.post("/api/metric", json={"tessellation": example_doc})
    assert big.status_code == 413 and "at most 1000 bytes" in big.json()["error"]


def test_deploy_and_pose(client, example_doc, square_tessellation):
    refused = client.post("/api/deploy", json={"tessellation": example_doc})
    assert refused.status_code == 422 and "auxfab optimize" in refused.json()["error"]
    doc = jsonfmt.to_document(square_tessellation)
    d = client.post("/api/deploy", json={"tessellation": doc, "grid": [3, 3]}).json()
    assert d["free_range_deg"] == [0.0, d["max_free_angle_deg"]] and d["max_free_angle_deg"] > 0
    # rotating squares: both Poisson's ratios are -1, auxetic over the whole free range
    assert d["auxetic_range_deg"] == [0.0, d["max_free_angle_deg"]]
    assert all(p["nu_xy"] == pytest.approx(-1, abs=0.05) for p in d["poisson"])
    closed = client.post("/api/pose", json={"tessellation": doc, "grid": [3, 3], "angle_deg": 0}).json()
    opened = client.post("/api/pose", json={"tessellation": doc, "grid": [3, 3], "angle_deg": 20}).json()
    assert len(opened["polygons"]) == 9 and opened["kinds"][:2] == [0, 1]
    assert opened["polygons"][0] != closed["polygons"][0]
    assert client.post("/api/pose", json={"tessellation": doc, "angle_deg": 400}).status_code == 422
    assert client.post("/api/pose", json={"tessellation": doc, "angle_deg": 10, "grid": [99, 2]}).status_code == 422


def test_deploy_marks_the_limiting_collision(parallelogram_tessellation):
    d = editor.deploy_view(parallelogram_tessellation, (4, 4), max_angle_deg=90.0)
    assert d["limit"] is not None and 0 < d["max_free_angle_deg"] < 90.0  # two tiles meet before 90 degrees
    assert d["limit"]["tiles"] == [r * 4 + c for r, c in d["limit"]["cells"]]
    assert d["limit"]["angle_deg"] >= d["max_free_angle_deg"]
    assert d["free_range_deg"] == [0.0, d["max_free_angle_deg"]]


def test_preset_form_gives_the_cli_text(client, capsys):
    from conftest import run_main

    presets = client.get("/api/presets").json()["presets"]
    assert {"snap-ring", "bridge-pla", "bridge-leather"} <= {p["name"] for p in presets}
    snap = next(p for p in presets if p["name"] == "snap-ring")
    assert any(k["key"] == "clearance_mm" and k["value"] == 0.3 for k in snap["keys"])
    ok = client.post("/api/presets/check", json={"joint": "snap-ring", "grid": "2x3", "keys": {"clearance_mm": "0.35"}})
    assert ok.status_code == 200 and ok.json()["options"]["grid"] == [2, 3]
    for flags, form in ((["--cell", "abc"], {"cell": "abc"}), (["--height", "0"], {"height": "0"}),
                        (["--grid", "0x3"], {"grid": "0x3"})):
        code, _, err = run_main(capsys, "run", *flags, "-o", "never-written")
        assert code == 2
        r = client.post("/api/presets/check", json={"joint": "snap-ring", **form})
        assert r.status_code == 422 and "auxfab: error: " + r.json()["error"] == err.strip()
    key = client.post("/api/presets/check", json={"joint": "snap-ring", "keys": {"clearance_mm": "9"}})
    assert key.status_code == 422
    assert key.json()["error"].startswith("joint preset 'snap-ring': clearance_mm = 9 is out")
    path = client.post("/api/presets/check", json={"joint": "/etc/passwd"})
    assert path.status_code == 422 and "is not a preset" in path.json()["error"]


# -- uploads ------------------------------------------------------------------------

def test_upload_of_a_tessellation_file(client):
    text = (DATA / "golden_tessellation.txt").read_bytes()
    r = client.post("/api/upload", files={"file": ("my design.txt", text, "text/plain")})
    assert r.status_code == 200
    assert [len(s["points"]) for s in r.json()["tessellation"]["shapes"]] == [24, 24]


_XXE = (b'<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
        b'<svg xmlns="http://www.w3.org/2000/svg"><text>&x;</text><rect width="9" height="9"/></svg>')
_LAUGHS = ('<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY a "aaaaaaaaaaaaaaaaaaaa">'
           + "".join(f'<!ENTITY {b} "{("&" + a + ";") * 30}">' for a, b in zip("abcdefg", "bcdefgh"))
           + ']><svg xmlns="http://www.w3.org/2000/svg"><text>&h;</text></svg>').encode()


@pytest.mark.parametrize("name, data, status, says", [
    ("xxe.svg", _XXE, 422, "xxe.svg: not a readable SVG"),
    ("laughs.svg", _LAUGHS, 422, "laughs.svg: not a readable SVG"),
    ("bomb.png", _png(60000, 60000), 422, "bomb.png: the image header claims over"),
    ("big.png", _png(7000, 7000), 422, "auxfab reads images of at most 36 megapixels"),
    ("junk.json", b"{\"format\": 1", 422, "junk.json"),
    ("ps.png", b"%!PS-Adobe-3.0 EPSF-3.0\n", 422, "ps.png: not a readable image"),
    ("shape.exe", b"MZ", 415, "unknown file type '.exe'"),
])
def test_bad_uploads_get_a_4xx_and_the_server_keeps_serving(client, name, data, status, says):
    r = client.post("/api/upload", files={"file": (name, data, "application/octet-stream")})
    assert r.status_code == status, r.text
    message = r.json()["error"]
    assert says in message
    assert "root:" not in message and "auxfab-serve-" not in message  # no file content, no server folder
    assert client.get("/api/example").status_code == 200


def test_upload_caps(client, monkeypatch, manager):
    three = [("file", (f"s{k}.svg", b"<svg/>", "image/svg+xml")) for k in range(3)]
    r = client.post("/api/upload", files=three)
    assert r.status_code == 400
    monkeypatch.setattr(limits, "MAX_UPLOAD_BYTES", 2000)
    r = client.post("/api/upload", files={"file": ("t.json", b" " * 5000, "application/json")})
    assert r.status_code == 413 and "at most 2000 bytes" in r.json()["error"]
    monkeypatch.setattr(limits, "MAX_POINTS", 10)
    golden = (DATA / "golden_tessellation.txt").read_bytes()
    r = client.post("/api/upload", files={"file": ("t.txt", golden, "text/plain")})
    assert r.status_code == 422 and "t.txt: a shape has 24 points" in r.json()["error"]
    assert list(manager.root.iterdir()) == []  # refused uploads leave nothing behind
    assert client.post("/api/glyph", json={"char": "A@/etc/passwd"}).status_code == 400


# -- jobs ----------------------------------------------------------------------------

def test_optimize_job_streams_progress_and_gives_the_stages(client, example_doc):
    r = client.post("/api/jobs", json={"kind": "optimize", "tessellation": example_doc})
    assert r.status_code == 202
    job = r.json()["id"]
    with client.stream("GET", f"/api/jobs/{job}/events") as events:
        states = [line for line in events.iter_lines() if line.startswith("data: ")]
    assert '"state": "done"' in states[-1]
    doc = client.get(f"/api/jobs/{job}").json()
    assert doc["state"] == "done" and doc["result"]["metric"]["depdis"] < 1e-9
    assert [p["title"].split()[0] for p in doc["result"]["stages"]] == ["input", "after", "merged", "final"]
    deployed = client.post("/api/deploy", json={"tessellation": doc["result"]["tessellation"]})
    assert deployed.status_code == 200
    assert client.get(f"/api/jobs/{job}/download").status_code == 409  # only a run has files
    assert client.post("/api/jobs", json={"kind": "shell", "tessellation": example_doc}).status_code == 400


def test_busy_and_cancel(client, example_doc, manager):
    form = {"joint": "snap-ring", "grid": "3x3"}
    first = client.post("/api/jobs", json={"kind": "run", "tessellation": example_doc, "form": form})
    assert first.status_code == 202
    busy = client.post("/api/jobs", json={"kind": "optimize", "tessellation": example_doc})
    assert busy.status_code == 503 and busy.headers["retry-after"] and "busy" in busy.json()["error"]
    job = first.json()["id"]
    end = time.monotonic() + 60
    while client.get(f"/api/jobs/{job}").json()["fraction"] == 0 and time.monotonic() < end:
        time.sleep(0.05)  # the worker has started the run
    assert client.delete(f"/api/jobs/{job}").status_code == 200
    doc = _wait(client, job)
    assert doc["state"] == "cancelled" and doc["error"] == "the job was cancelled"
    folder = manager.get(job).folder
    assert not (folder / "out").exists() and not list(folder.glob(".out.tmp-*"))  # the pipeline cleaned up
    assert client.delete("/api/jobs/nonexistent").status_code == 404


def test_run_job_files_preview_and_download(client, example_doc, manager):
    bad = client.post("/api/jobs", json={"kind": "run", "tessellation": example_doc, "form": {"kerf": "-1"}})
    assert bad.status_code == 422
    r = client.post("/api/jobs", json={"kind": "run", "tessellation": example_doc,
                                       "form": {"joint": "bridge-pla", "grid": "2x2"}})
    job = r.json()["id"]
    doc = _wait(client, job)  # the worker survived the cancelled job
    assert doc["state"] == "done", doc
    files = doc["result"]["files"]
    k = next(i for i, f in enumerate(files) if f.endswith(".stl"))
    stl = client.get(f"/api/jobs/{job}/files/{k}")
    assert stl.status_code == 200 and stl.headers["content-type"] == "model/stl"
    n = struct.unpack("<I", stl.content[80:84])[0]
    assert len(stl.content) == 84 + 50 * n and n > 0
    assert client.get(f"/api/jobs/{job}/files/{len(files)}").status_code == 404
    folder = manager.get(job).folder
    z = client.get(f"/api/jobs/{job}/download")
    assert z.status_code == 200
    names = zipfile.ZipFile(io.BytesIO(z.content)).namelist()
    assert {"manifest.json", "layout.dxf", "assembly.3mf"} <= set(names) and any(n.endswith(".stl") for n in names)
    assert not folder.exists() and client.get(f"/api/jobs/{job}").status_code == 404


def test_finished_jobs_expire(manager, example_doc):
    job = manager.submit("optimize", {"tessellation": example_doc})
    end = time.monotonic() + 120
    while job.outcome is None and time.monotonic() < end:
        time.sleep(0.05)
    assert job.state == "done" and job.folder.exists()
    manager.expire()
    assert job.folder.exists()  # within the time to live
    ttl, manager.ttl_s = manager.ttl_s, 0.0
    try:
        manager.expire()
    finally:
        manager.ttl_s = ttl
    assert not job.folder.exists() and manager.get(job.id) is None


# -- the command ---------------------------------------------------------------------

def test_serve_refuses_a_bad_port_and_a_taken_address(capsys):
    import socket

    from conftest import run_main

    code, _, err = run_main(capsys, "serve", "--port", "70000")
    assert code == 2 and "argument --port: '70000' is out of range" in err
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        code, _, err = run_main(capsys, "serve", "--port", str(port))
    assert code == 2 and err.startswith(f"auxfab: error: cannot listen on 127.0.0.1:{port} (")


def test_serve_on_all_interfaces_warns():
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-m", "auxfab", "serve", "--host", "0.0.0.0", "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        warning = proc.stderr.readline()
        url = proc.stdout.readline()
    finally:
        proc.terminate()
        proc.wait(30)
    assert warning.startswith("auxfab: warning: listening on 0.0.0.0: anyone who can reach this machine")
    assert url.startswith("auxfab serve: the editor is at http://0.0.0.0:")


_STAR = (b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 100"><path d="M 10 10 L 90 12 L 88 90 '
         b'L 50 70 L 12 88 Z"/></svg>')


@pytest.mark.slow
def test_silhouette_upload_and_glyph_go_through_the_anchor_search(client):
    r = client.post("/api/upload", files={"file": ("kite.svg", _STAR, "image/svg+xml")})
    assert r.status_code == 202 and r.json()["kind"] == "tessellate"
    doc = _wait(client, r.json()["id"], timeout=600)
    assert doc["state"] == "done", doc
    shapes = doc["result"]["tessellation"]["shapes"]
    assert len(shapes) == 2 and all(len(s["anchors"]) == 4 for s in shapes)
    g = client.post("/api/glyph", json={"char": "H"})
    assert g.status_code == 202
    doc = _wait(client, g.json()["id"], timeout=600)
    assert doc["state"] == "done", doc
    assert doc["result"]["tessellation"]["report"]["tessellate"]["inputs"] == ["glyph:H"]


_PAIR = (b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 200 100">'
         b'<path d="M 10 10 L 90 10 L 90 90 L 10 90 Z"/><path d="M 110 90 L 150 10 L 190 90 Z"/></svg>')
_THREE = _PAIR.replace(b"</svg>", b'<path d="M 10 95 L 190 95 L 190 99 L 10 99 Z" transform="scale(1 1)"/>'
                                  b'<circle cx="100" cy="50" r="30"/></svg>')


def test_an_svg_of_two_figures_uploads_as_the_pair_and_three_are_refused(client, manager):
    """Issue 26: one drawing of two figures is the pair S1/S2 (as the CLI reads it), not its larger figure."""
    bad = client.post("/api/upload", files={"file": ("three.svg", _THREE, "image/svg+xml")})
    assert bad.status_code == 422 and "3 figures" in bad.json()["error"], bad.text
    assert "three.svg" in bad.json()["error"] and "/tmp" not in bad.json()["error"]  # never the server's folder
    r = client.post("/api/upload", files={"file": ("pair.svg", _PAIR, "image/svg+xml")})
    assert r.status_code == 202 and r.json()["kind"] == "tessellate", r.text
    client.delete(f"/api/jobs/{r.json()['id']}")  # the search itself is the CLI's (tests/test_issue_26_svg_pairs)
