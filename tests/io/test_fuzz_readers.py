"""Fuzzing the readers: SVG, raster image, TXT, JSON and TOML presets (issue 11).

Whatever bytes come in, a reader gives a valid result or raises an
:class:`~auxfab.core.errors.AuxfabError` whose message is one line; never another
exception.  The inputs are generated to be *nearly* valid (a valid document
with extreme numbers, wrong types, truncations and byte flips), so that the
fuzz reaches past the first syntax check.

Each reader is fuzzed in-process (no subprocess), derandomized: 2,000
examples in the slow lane (``@pytest.mark.slow``, run in CI), 40 in the fast
lane.  Bugs found here have a regression test in ``tests/test_hardening.py``.
"""

from __future__ import annotations

import io as _bytes
import json
import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from auxfab import io
from auxfab.core.errors import AuxfabError
from auxfab.core.model import Shape, Tessellation
from auxfab.fab.joints import SCHEMAS, JointPreset, load_preset
from auxfab.io.image import read_image
from auxfab.io.svg import read_svg

FULL, FAST = 2000, 40
FEW = st.sampled_from([0, 0, 0, 0, 1, 2, 3])  # how many parts of a valid input to spoil
BASE = dict(deadline=None, derandomize=True, database=None,
            suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much])


def run(prop, examples: int) -> None:
    """Run a ``@given`` property with ``examples`` derandomized examples (FAST or FULL)."""
    settings(max_examples=examples, **BASE)(prop)()


def refused_or_valid(call, check=None):
    """Run a reader: an AuxfabError must be one non-empty line; a result must pass ``check``.

    Runtime and user warnings count as failures: the CLI would print them as more lines.
    """
    try:
        with warnings.catch_warnings():  # a warning would be a second line on the user's stderr
            warnings.simplefilter("error", RuntimeWarning)
            warnings.simplefilter("error", UserWarning)
            out = call()
    except AuxfabError as exc:
        msg = str(exc)
        assert msg.strip() and "\n" not in msg.strip(), msg
        assert len(msg) < 600, msg  # an error line, not a dump of the input
        event(f"refused: {type(exc).__name__}")
        return None
    event("valid")
    if check is not None:
        check(out)
    return out


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


# -- numbers as text ----------------------------------------------------------------

EXTREME = ["1e999", "-1e999", "1e-999", "1e308", "1.7976931348623157e308", "2e308", "5e-324", "-0", "0",
           "1" * 401, "9" * 5000, "0." + "1" * 1000, "1e" + "9" * 20, "123456789012345678901234567890"]
num_text = st.one_of(
    st.integers(-10**4, 10**4).map(str),
    st.floats(-1e4, 1e4, allow_nan=False).map(repr),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(EXTREME),
)


def mutate(draw, text: str) -> str:
    """Up to 3 random edits: cut a slice, insert a token or junk, truncate."""
    for _ in range(draw(st.integers(0, 3))):
        if not text:
            break
        i = draw(st.integers(0, len(text)))
        op = draw(st.sampled_from(["cut", "insert", "truncate", "number"]))
        if op == "cut":
            text = text[:i] + text[i + draw(st.integers(1, 50)):]
        elif op == "insert":
            text = text[:i] + draw(st.sampled_from(["[", "]", "{", "}", ",", '"', "\x00", "\n", "#", "<", ">", "&",
                                                    "\ufeff", "é", "nan", "-"])) + text[i:]
        elif op == "truncate":
            text = text[:i]
        else:
            text = text[:i] + draw(num_text) + text[i:]
    return text


def _shape_check(obj):
    shapes = [obj] if isinstance(obj, Shape) else [obj.t1, obj.t2]
    assert isinstance(obj, (Shape, Tessellation))
    for s in shapes:
        assert s.n >= 8 and len(s.anchors) == 4 and np.isfinite(s.points).all() and s.area > 0
        assert s.n <= io.limits.MAX_POINTS


# -- JSON ------------------------------------------------------------------------------

@st.composite
def json_texts(draw):
    kind = draw(st.sampled_from(["doc"] * 5 + ["mutated", "nested", "value"]))
    if kind == "nested":
        k = draw(st.sampled_from([10, 100, 1000, 5000, 100_000]))
        return "[" * k + "]" * k if draw(st.booleans()) else '{"a":' * k + "1" + "}" * k
    if kind == "value":
        value = draw(st.recursive(st.none() | st.booleans() | st.floats() | st.integers() | st.text(max_size=5),
                                  lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=5), c,
                                                                                       max_size=4), max_leaves=20))
        return json.dumps(value)
    n = draw(st.one_of(st.integers(8, 40), st.integers(0, 8)))
    t = np.linspace(0.0, 2 * np.pi, max(n, 1), endpoint=False)
    r = 1.0 + 0.3 * np.cos(3 * t)
    tokens = [[repr(float(x)), repr(float(y))] for x, y in zip(r * np.cos(t), r * np.sin(t))][:n]
    for _ in range(draw(FEW)):  # some coordinates extreme
        if tokens:
            tokens[draw(st.integers(0, len(tokens) - 1))][draw(st.integers(0, 1))] = draw(num_text)
    points = "[" + ",".join(f"[{a},{b}]" for a, b in tokens) + "]"
    anchors = draw(st.one_of(st.just([0, n // 4, n // 2, 3 * n // 4]), st.just([0, n // 4, n // 2, 3 * n // 4]),
                             st.lists(st.sampled_from(["0", "1", "2.5", "true", "null", '"a"', "1e999", "9" * 400,
                                                       str(n), "-1"]), max_size=5)))
    anchors = "[" + ",".join(map(str, anchors)) + "]"
    fmt = draw(st.sampled_from(['"auxfab.tessellation/1"'] * 8 + ['"x"', "1", "null"]))
    name = draw(st.sampled_from(['"S"'] * 4 + ["1", "[]", "null"]))
    shape = '{"name": ' + str(name) + ', "points": ' + str(points) + ', "anchors": ' + str(anchors) + "}"
    shapes = "[" + ",".join([shape] * draw(st.sampled_from([1, 1, 2, 2, 0, 3]))) + "]"
    extra = draw(st.sampled_from(["", "", "", ', "rotation": "cw"', ', "rotation": []',
                                  ', "frame": {"family": "square", "u": [1, 0], "v": [0, 1]}', ', "frame": [1]',
                                  ', "units": 1e999',
                                  ', "frame": {"family": "square", "u": [1e999, 0], "v": [0, 1]}']))
    text = '{"format": ' + str(fmt) + ', "shapes": ' + str(shapes) + str(extra) + "}"
    return mutate(draw, text) if kind == "mutated" else text


def _json_reader(scratch):
    @given(json_texts(), st.sampled_from([None, None, 8, 40]))
    def prop(text, points):
        path = scratch / "fuzz.json"
        path.write_bytes(text.encode("utf-8", "surrogatepass"))
        refused_or_valid(lambda: io.read(path, points), _shape_check)
    return prop


def test_json_reader_fast(scratch):
    run(_json_reader(scratch), FAST)


@pytest.mark.slow
def test_json_reader_full(scratch):
    run(_json_reader(scratch), FULL)


# -- TXT -------------------------------------------------------------------------------

@st.composite
def txt_texts(draw):
    blocks = []
    for _ in range(draw(st.sampled_from([1, 1, 2, 2, 3]))):
        n = draw(st.one_of(st.integers(8, 30), st.integers(0, 8)))
        t = np.linspace(0.0, 2 * np.pi, max(n, 1), endpoint=False)
        lines = [f"{float(np.cos(a))!r} {float(np.sin(a))!r}" for a in t][:n]
        for _ in range(draw(FEW)):
            if lines:
                lines[draw(st.integers(0, len(lines) - 1))] = " ".join(draw(st.lists(num_text, max_size=3)))
        head = draw(st.sampled_from(["count"] * 4 + ["none", "bad"]))
        anchor = draw(st.sampled_from(["quarter"] * 3 + ["none", "none", "junk"]))
        out = []
        if head == "count":
            out.append(str(n))
        elif head == "bad":
            out.append(draw(num_text))
        if anchor == "quarter":
            out.append(f"0 {n // 4} {n // 2} {3 * n // 4}")
        elif anchor == "junk":
            out.append(" ".join(draw(st.lists(num_text, max_size=5))))
        blocks.append("\n".join(out + lines))
    text = "\n".join(blocks) + "\n"
    return mutate(draw, text) if draw(st.integers(0, 3)) == 0 else text


def _txt_reader(scratch):
    @given(txt_texts(), st.sampled_from([None, None, 16]))
    def prop(text, points):
        path = scratch / "fuzz.txt"
        path.write_bytes(text.encode("utf-8", "surrogatepass"))
        refused_or_valid(lambda: io.read(path, points), _shape_check)
    return prop


def test_txt_reader_fast(scratch):
    run(_txt_reader(scratch), FAST)


@pytest.mark.slow
def test_txt_reader_full(scratch):
    run(_txt_reader(scratch), FULL)


# -- SVG -------------------------------------------------------------------------------

_svg_plain = st.one_of(st.integers(-300, 300).map(str), st.floats(-300, 300).map(lambda x: f"{x:.4g}"))
svg_num = st.one_of(_svg_plain, _svg_plain, _svg_plain,  # mostly ordinary, so that drawings get read
                    st.sampled_from(["1e308", "-1e308", "1e999", "1e-320", "0", "nan", "inf", "9" * 401, "1e200",
                                     "", "-", "1e"]))


@st.composite
def svg_transform(draw):
    name, k = draw(st.sampled_from([("translate", 2), ("scale", 1), ("scale", 2), ("rotate", 1), ("rotate", 3),
                                    ("skewX", 1), ("skewY", 1), ("matrix", 6), ("matrix", 2)]))
    return f'{name}({" ".join(draw(st.lists(svg_num, min_size=k, max_size=k)))})'


@st.composite
def svg_path_d(draw):
    parts = []
    for _ in range(draw(st.integers(1, 8))):
        cmd, k = draw(st.sampled_from([("M", 2), ("L", 2), ("H", 1), ("V", 1), ("C", 6), ("S", 4), ("Q", 4),
                                       ("T", 2), ("A", 7), ("Z", 0), ("A", 5)]))
        if draw(st.booleans()):
            cmd = cmd.lower()
        parts.append(cmd + " " + " ".join(draw(st.lists(svg_num, min_size=k, max_size=k))))
    return " ".join(parts)


@st.composite
def svg_element(draw, depth=0, ids=5):
    kind = draw(st.sampled_from(["rect", "circle", "ellipse", "line", "polyline", "polygon", "path", "path", "g",
                                 "use"] if depth < 3 else ["rect", "circle", "line", "path", "use"]))
    attrs = ""
    if draw(st.integers(0, 3)) == 0:
        attrs += f' transform="{draw(svg_transform())}"'
    if draw(st.booleans()):
        attrs += f' id="e{draw(st.integers(0, ids))}"'
    n = lambda: draw(svg_num)  # noqa: E731
    if kind == "rect":
        return f'<rect x="{n()}" y="{n()}" width="{n()}" height="{n()}"{attrs}/>'
    if kind == "circle":
        return f'<circle cx="{n()}" cy="{n()}" r="{n()}"{attrs}/>'
    if kind == "ellipse":
        return f'<ellipse cx="{n()}" cy="{n()}" rx="{n()}" ry="{n()}"{attrs}/>'
    if kind == "line":
        return f'<line x1="{n()}" y1="{n()}" x2="{n()}" y2="{n()}"{attrs}/>'
    if kind in ("polyline", "polygon"):
        pts = " ".join(draw(st.lists(svg_num, max_size=12)))
        return f'<{kind} points="{pts}"{attrs}/>'
    if kind == "path":
        return f'<path d="{draw(svg_path_d())}"{attrs}/>'
    if kind == "use":
        return f'<use href="#e{draw(st.integers(0, ids))}"{attrs}/>'
    children = "".join(draw(st.lists(svg_element(depth + 1, ids), max_size=4)))
    return f"<g{attrs}>{children}</g>"


@st.composite
def svg_texts(draw):
    body = "".join(draw(st.lists(svg_element(), max_size=8)))
    if draw(st.booleans()):  # a plausible outline among the hostile elements: selection is exercised too
        body = '<polygon points="0,0 200,0 220,150 0,180"/>' + body
    box = draw(st.sampled_from(["", ' viewBox="0 0 100 100"', ' viewBox="0 0 1e999 1"', ' width="1e308"',
                                ' viewBox="0 0 0 0"']))
    text = f'<svg xmlns="http://www.w3.org/2000/svg"{box}>{body}</svg>'
    return mutate(draw, text) if draw(st.integers(0, 3)) == 0 else text


def _contour_check(c):
    assert c.ndim == 2 and c.shape[1] == 2 and len(c) >= 3 and np.isfinite(c).all()


def _svg_reader(scratch):
    @given(svg_texts())
    def prop(text):
        path = scratch / "fuzz.svg"
        path.write_bytes(text.encode("utf-8", "surrogatepass"))
        refused_or_valid(lambda: read_svg(path), _contour_check)
    return prop


def test_svg_reader_fast(scratch):
    run(_svg_reader(scratch), FAST)


@pytest.mark.slow
def test_svg_reader_full(scratch):
    run(_svg_reader(scratch), FULL)


# -- raster images -------------------------------------------------------------------

@st.composite
def image_files(draw):
    from PIL import Image

    w, h = draw(st.integers(1, 40)), draw(st.integers(1, 40))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    content = draw(st.sampled_from(["square", "noise", "blank", "dot"]))
    a = np.full((h, w, 4), 255, np.uint8)
    if content == "square":
        a[h // 4: 3 * h // 4 + 1, w // 4: 3 * w // 4 + 1, :3] = 0
    elif content == "noise":
        a = rng.integers(0, 256, (h, w, 4), dtype=np.uint8)
    elif content == "dot":
        a[h // 2, w // 2, :3] = 0
    fmt, suffix = draw(st.sampled_from([("PNG", ".png"), ("GIF", ".gif"), ("BMP", ".bmp"), ("JPEG", ".jpg"),
                                        ("TIFF", ".tif")]))
    mode = draw(st.sampled_from(["L", "RGB", "RGBA", "P", "1", "LA"]))
    if fmt == "JPEG" and mode not in ("L", "RGB"):
        mode = "RGB"
    if fmt == "BMP" and mode == "LA":
        mode = "L"
    im = Image.fromarray(a, "RGBA").convert(mode)
    buf = _bytes.BytesIO()
    im.save(buf, fmt)
    data = bytearray(buf.getvalue())
    op = draw(st.sampled_from(["none", "none", "truncate", "flip", "size"]))
    if op == "truncate":
        data = data[: draw(st.integers(0, len(data)))]
    elif op == "flip":
        for _ in range(draw(st.integers(1, 8))):
            data[draw(st.integers(0, len(data) - 1))] = draw(st.integers(0, 255))
    elif op == "size" and fmt == "PNG":  # the header claims another size (the CRC is left stale)
        data[16:24] = draw(st.sampled_from([b"\x00\x00\xea\x60\x00\x00\xea\x60", b"\x00\x00\x00\x00\x00\x00\x00\x01",
                                            b"\x7f\xff\xff\xff\x7f\xff\xff\xff"]))
    return bytes(data), draw(st.sampled_from([suffix, suffix, ".png"]))


def _image_reader(scratch):
    @given(image_files())
    def prop(case):
        data, suffix = case
        path = scratch / f"fuzz{suffix}"
        path.write_bytes(data)
        refused_or_valid(lambda: read_image(path), _contour_check)
    return prop


def test_image_reader_fast(scratch):
    run(_image_reader(scratch), FAST)


@pytest.mark.slow
def test_image_reader_full(scratch):
    run(_image_reader(scratch), FULL)


# -- TOML presets ---------------------------------------------------------------------

def _toml_float(x: float) -> str:
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)


toml_scalar = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(_toml_float),
    st.floats(0.0, 3.0).map(repr),
    st.integers(-10**30, 10**30).map(str),
    st.integers(0, 600).map(str),
    st.sampled_from(['"auto"', '"mid"', '"print"', '"cut"', '"PLA"', "true", "1979-05-27", "1e999", "9" * 500,
                     "1." + "1" * 500, '"x"', "0x10", "1_000"]),
)
toml_value = st.one_of(toml_scalar, st.lists(toml_scalar, max_size=3).map(lambda v: "[" + ", ".join(v) + "]"),
                       toml_scalar.map(lambda v: "{a = " + v + "}"))
toml_keys = st.sampled_from(sorted({k for s in SCHEMAS.values() for k in s}) + ["kind", "x", "segments"])


@st.composite
def toml_texts(draw):
    kind = draw(st.sampled_from(['"snap-ring"'] * 3 + ['"bridge"'] * 3 + ['"hinge"', "[1]", "{a = 1}", "3", None]))
    lines = [] if kind is None else [f"kind = {kind}"]
    schema = SCHEMAS.get(kind.strip('"') if kind else "", {})
    for _ in range(draw(st.integers(0, 5))):
        if schema and draw(st.integers(0, 2)) > 0:  # a valid key with a value near its default
            key = draw(st.sampled_from(sorted(schema)))
            default = schema[key].default
            if isinstance(default, dict):  # a table (the materials): written by the fuzzed keys below
                continue
            if isinstance(default, str):
                value = draw(st.sampled_from([json.dumps(default), *map(json.dumps, schema[key].choices)]))
            else:
                value = repr(type(default)(default * draw(st.sampled_from([1, 1, 0.5, 2, 1.2]))))
            lines.append(f"{key} = {value}")
        else:
            lines.append(f"{draw(toml_keys)} = {draw(toml_value)}")
    lines = list(dict((ln.split("=")[0], ln) for ln in lines).values())  # a key twice is a TOML error
    text = "\n".join(lines) + "\n"
    return mutate(draw, text) if draw(st.integers(0, 3)) == 0 else text


def _toml_reader(scratch):
    @given(toml_texts())
    def prop(text):
        path = scratch / "fuzz.toml"
        path.write_bytes(text.encode("utf-8", "surrogatepass"))

        def check(p):
            assert isinstance(p, JointPreset) and p.kind in SCHEMAS
            for key, value in p.params.items():
                assert not isinstance(value, float) or math.isfinite(value), (key, value)
        refused_or_valid(lambda: load_preset(path), check)
    return prop


def test_toml_reader_fast(scratch):
    run(_toml_reader(scratch), FAST)


@pytest.mark.slow
def test_toml_reader_full(scratch):
    run(_toml_reader(scratch), FULL)
