"""The editor in a real browser: Debian's chromium driven by Playwright against ``auxfab serve``.

One live server (``python -m auxfab serve --port 0``, the command a user
runs) and one page go through the whole flow; each step asserts the page's
state.  The live metric's latency per edit (N = 100 points per shape, the
server's round trip included) is printed, not asserted.  With
``AUXFAB_SCREENSHOT=1`` the test also rewrites ``docs/editor.png``, the
picture of docs/editor.md.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

CHROMIUM = "/usr/bin/chromium"
SCREENSHOT = Path(__file__).resolve().parents[2] / "docs" / "editor.png"

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def server():
    proc = subprocess.Popen([sys.executable, "-m", "auxfab", "serve", "--port", "0"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert "the editor is at http://127.0.0.1:" in line, line + proc.stderr.read()
        yield line.split(" is at ", 1)[1].split()[0]
    finally:
        proc.terminate()
        proc.wait(30)


@pytest.fixture(scope="module")
def page(server):
    if not os.path.exists(CHROMIUM):
        if os.environ.get("CI"):
            pytest.fail(f"{CHROMIUM} is missing; .ci/run installs Debian's chromium")
        pytest.skip(f"{CHROMIUM} is not installed (apt-get install chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True,
                                     args=["--no-sandbox", "--disable-dev-shm-usage", "--enable-unsafe-swiftshader"])
        pg = browser.new_page(viewport={"width": 1500, "height": 950}, accept_downloads=True)
        errors: list[str] = []
        pg.on("pageerror", lambda exc: errors.append(str(exc)))
        pg.goto(server)
        pg.wait_for_selector("body[data-ready='1']")
        yield pg
        browser.close()
        assert not errors, errors


def _depdis(pg) -> float:
    return float(pg.get_attribute("#depdis", "data-value"))


def _drag(pg, selector: str, dx: float, dy: float, steps: int = 30) -> None:
    box = pg.locator(selector).first.bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    pg.mouse.move(x, y)
    pg.mouse.down()
    for k in range(1, steps + 1):
        pg.mouse.move(x + dx * k / steps, y + dy * k / steps)
        pg.wait_for_timeout(25)
    pg.mouse.up()


def test_open_the_example_and_edit_it_live(page):
    pg = page
    pg.click("#open-example")
    pg.wait_for_function("() => document.querySelector('#depdis').dataset.value !== undefined")
    assert pg.locator("#shape0 circle.anchor").count() == 4
    assert pg.locator("#shape1 path.edge").count() == 4
    assert "template" in pg.text_content("#shape0 text")
    before = _depdis(pg)
    assert pg.get_attribute("#shape0 circle.anchor", "data-index") is not None

    _drag(pg, "#shape0 circle.anchor", 40, -25)
    pg.wait_for_function(f"() => Number(document.querySelector('#depdis').dataset.value) !== {before!r}")
    pg.wait_for_function("() => window.auxfab.settled()")
    after = _depdis(pg)
    assert after != pytest.approx(before, abs=1e-9)
    times = pg.evaluate("window.auxfab.metricTimes")
    n = len(pg.evaluate("window.auxfab.doc.shapes[0].points"))
    print(f"\nlive metric in the browser, N = {n}: median {statistics.median(times):.1f} ms, "
          f"max {max(times):.1f} ms over {len(times)} edits")
    assert n == 100

    pg.click("#undo")
    pg.wait_for_function(f"() => Number(document.querySelector('#depdis').dataset.value) === {before!r}")
    pg.click("#redo")
    pg.wait_for_function(f"() => Number(document.querySelector('#depdis').dataset.value) === {after!r}")
    pg.click("#undo")
    pg.wait_for_function(f"() => Number(document.querySelector('#depdis').dataset.value) === {before!r}")
    assert "optimize" in pg.text_content("#deploy-note")  # the imperfect example does not deploy yet


def test_optimize_then_move_the_slider(page):
    pg = page
    pg.click("#optimize")
    pg.wait_for_selector("#stages:not([hidden])", timeout=120_000)
    assert pg.locator("#stage-panels figure").count() == 4
    assert _depdis(pg) < 1e-6
    pg.wait_for_selector("#angle:not([disabled])")
    pg.wait_for_function("() => document.querySelector('#pose').dataset.angle === '0'")
    closed = pg.get_attribute("#pose path[data-tile='0']", "d")
    assert pg.locator("#pose path").count() == 16
    pg.locator("#angle").fill("20")
    pg.wait_for_function("() => document.querySelector('#pose').dataset.angle === '20'")
    opened = pg.get_attribute("#pose path[data-tile='0']", "d")
    assert opened != closed
    assert pg.text_content("#angle-value") == "20.0°"
    width = pg.evaluate("() => parseFloat(document.querySelector('#free-range').style.width)")
    assert width > 0
    assert "auxetic" in pg.text_content("#range-text")
    assert pg.locator("#poisson path.nu").count() == 2


def test_joint_form_says_what_the_cli_says(page):
    pg = page
    pg.fill("#joint-form input[name=cell]", "abc")
    pg.dispatch_event("#joint-form input[name=cell]", "change")
    pg.wait_for_function("() => document.querySelector('#form-error').textContent !== ''")
    said = "argument --cell: 'abc' is not a number; write it in the digits 0-9, e.g. 2.5 (see auxfab run --help)"
    assert pg.text_content("#form-error") == said
    pg.fill("#joint-form input[name=cell]", "")
    pg.dispatch_event("#joint-form input[name=cell]", "change")
    pg.wait_for_function("() => document.querySelector('#form-error').textContent === ''")


def test_run_with_progress_preview_and_download(page, tmp_path):
    pg = page
    pg.fill("#joint-form input[name=grid]", "2x2")
    pg.click("#run")
    pg.wait_for_selector("#run-progress:not([hidden])")
    pg.wait_for_selector("#download:not([hidden])", timeout=300_000)
    progress = pg.evaluate("window.auxfab.progress")
    assert any(0 < f < 1 for f in progress) and progress[-1] == 1.0
    assert pg.get_attribute("#run-progress", "value") == "1"

    pg.locator("#files button.preview").first.click()
    pg.wait_for_function("() => Number(document.querySelector('#viewer').dataset.triangles) > 0")
    assert pg.get_attribute("#viewer", "data-name").endswith(".stl")
    if os.environ.get("AUXFAB_SCREENSHOT"):
        pg.locator("#angle").fill("20")
        pg.wait_for_function("() => document.querySelector('#pose').dataset.angle === '20'")
        pg.wait_for_timeout(500)
        pg.screenshot(path=str(SCREENSHOT))

    with pg.expect_download() as info:
        pg.click("#download")
    path = tmp_path / "run.zip"
    info.value.save_as(path)
    names = zipfile.ZipFile(path).namelist()
    assert "manifest.json" in names and "layout.dxf" in names and "assembly.3mf" in names
    assert any(n.startswith("parts/") and n.endswith(".stl") for n in names)
    # the job's folder is gone after the download: its files are no longer served
    href = pg.get_attribute("#download", "href")
    for _ in range(50):  # the folder is removed just after the last byte is sent
        status = pg.request.get(pg.url.rstrip("/") + href).status
        if status == 404:
            break
        pg.wait_for_timeout(100)
    assert status == 404


def test_uploads_from_the_page(page):
    pg = page
    hostile = (b'<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
               b'<svg xmlns="http://www.w3.org/2000/svg"><text>&x;</text></svg>')
    pg.set_input_files("#upload", files=[{"name": "xxe.svg", "mimeType": "image/svg+xml", "buffer": hostile}])
    pg.wait_for_function("() => document.querySelector('#status').textContent.includes('xxe.svg')")
    assert "not a readable SVG" in pg.text_content("#status")
    golden = (Path(__file__).parents[1] / "data" / "golden_tessellation.txt").read_bytes()
    pg.set_input_files("#upload", files=[{"name": "golden.txt", "mimeType": "text/plain", "buffer": golden}])
    pg.wait_for_function("() => document.querySelector('#status').textContent === 'golden.txt loaded'")
    assert pg.evaluate("window.auxfab.doc.shapes[0].points.length") == 24
    assert pg.locator("#shape0 circle.anchor").count() == 4
