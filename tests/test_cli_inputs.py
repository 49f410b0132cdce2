"""Issue 25, the small findings on the command line: each is reproduced and shown refused in one line.

- a UTF-8 byte-order mark on a TXT or JSON input is read, not refused;
- full-width digits (``２x２``) and ``_`` separators (``1_000``) are refused instead of accepted silently;
- ``--cell 1e-300`` / ``1e300`` are refused before any work, naming ``--cell``;
- a control character in what the user gave is shown escaped, never sent raw to the terminal;
- a ``"report"`` of the wrong type or nested hundreds deep is an input error (exit 2), not an internal one.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from auxfab import io
from auxfab.core.examples import example
from conftest import run_main, run_process
from test_hardening import check_refused, snapshot

DATA = Path(__file__).parent / "data"


def _exact_document() -> dict:
    from auxfab.design.optimization import optimize

    return json.loads(io.jsonfmt.dumps(optimize(example())))


@pytest.fixture(scope="module")
def exact_doc() -> dict:
    return _exact_document()


def test_a_byte_order_mark_on_json_is_read(tmp_path, capsys, exact_doc):
    plain = tmp_path / "plain.json"
    plain.write_text(json.dumps(exact_doc), encoding="utf-8")
    bom = tmp_path / "bom.json"
    bom.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes())
    code, out_bom, err = run_main(capsys, "metric", str(bom), "--json")
    assert code == 0, err
    code, out_plain, _ = run_main(capsys, "metric", str(plain), "--json")
    # the same numbers as without the mark (the input's name differs)
    assert json.loads(out_bom)["results"][0]["depdis"] == json.loads(out_plain)["results"][0]["depdis"]


def test_a_byte_order_mark_on_txt_is_read(tmp_path, capsys):
    bom = tmp_path / "bom.txt"
    bom.write_bytes(b"\xef\xbb\xbf" + (DATA / "golden_tessellation.txt").read_bytes())
    assert io.read(str(bom)).t1.points.shape == io.read(str(DATA / "golden_tessellation.txt")).t1.points.shape
    code, _, err = run_main(capsys, "metric", str(bom))
    assert code == 0, err


@pytest.mark.parametrize("argv, flag", [
    (["run", "--grid", "\uff12x\uff12"], "--grid"),
    (["run", "--grid", "1_0x2"], "--grid"),
    (["run", "--cell", "4_0"], "--cell"),
    (["run", "--height", "\uff16"], "--height"),
    (["run", "--bed", "2_50x210"], "--bed"),
    (["run", "--jobs", "\uff12"], "--jobs"),
    (["optimize", "example:", "--points", "1_00"], "--points"),
    (["deploy", "example:", "--grid", "\u0663x3"], "--grid"),  # Arabic-Indic three
    (["serve", "--port", "8_080"], "--port"),
])
def test_numbers_in_other_digits_or_with_separators_are_refused(tmp_path, capsys, argv, flag):
    before = snapshot(tmp_path)
    code, _, err = run_main(capsys, *argv, *(["-o", str(tmp_path / "out")] if argv[0] == "run" else []))
    check_refused(code, err, (flag,))
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("cell", ["1e-300", "1e300", "0.01", "1e5"])
def test_an_absurd_cell_is_refused_before_the_input_is_read(tmp_path, capsys, cell):
    # the input does not exist: the refusal must name --cell, so it came first
    code, _, err = run_main(capsys, "run", str(tmp_path / "missing.json"), "--cell", cell, "-o",
                            str(tmp_path / "out"))
    check_refused(code, err, ("--cell", "out of range", "mm"))
    assert not (tmp_path / "out").exists()


def test_control_characters_are_escaped_in_messages():
    spec = "glyph:\x1b[2J\x07@Font"
    proc = run_process("metric", spec, timeout=120)
    assert proc.returncode == 2
    assert "\x1b" not in proc.stderr and "\x07" not in proc.stderr
    assert "\\x1b" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("report", [5, "abc", [1], True])
def test_a_report_of_the_wrong_type_is_an_input_error(tmp_path, capsys, exact_doc, report):
    doc = dict(exact_doc, report=report)
    path = tmp_path / "t.json"
    path.write_text(json.dumps(doc))
    for command in (["metric"], ["deploy"], ["optimize"]):
        code, _, err = run_main(capsys, *command, str(path))
        check_refused(code, err, ("'report'", "object"))


def test_a_report_nested_hundreds_deep_is_an_input_error(tmp_path, capsys, exact_doc):
    deep: dict = {}
    for _ in range(500):
        deep = {"x": deep}
    path = tmp_path / "t.json"
    path.write_text(json.dumps(dict(exact_doc, report=deep)))
    code, _, err = run_main(capsys, "metric", str(path))
    check_refused(code, err, ("'report'", "nests"))


def test_the_readers_still_take_a_report_as_optimize_writes_it(tmp_path, exact_doc):
    path = tmp_path / "t.json"
    path.write_text(json.dumps(exact_doc))
    tess = io.read(str(path))
    assert tess.metadata["report"] == exact_doc["report"]
