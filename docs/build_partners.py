"""Build the partner library, ``src/auxfab/data/partners.json``, from free font pictographs (run once).

The figures are the outlines of glyphs of two fonts under the SIL Open Font License 1.1 that Debian
ships in ``fonts-noto-core``: the Egyptian hieroglyphs of Gardiner's groups of
animals and plants (E mammals, G birds, I reptiles, K fish, L insects, M plants), boats (P), vessels
(W) and a few tools and objects, and the animal pictographs of Noto Sans Symbols2.  Each glyph's
largest outer contour is resampled to :data:`POINTS` points, centred and scaled to unit area; glyphs
that cross themselves or fill less than :data:`MIN_SOLIDITY` of their convex hull (too thin to tile)
are left out.

    .venv/bin/python docs/build_partners.py      # rewrites src/auxfab/data/partners.json
"""

from __future__ import annotations

import json
import unicodedata
from pathlib import Path

import numpy as np
import shapely

from auxfab.core.geometry import is_simple, signed_area
from auxfab.design.similarity import closed_resample
from auxfab.io.glyph import read_glyph, resolve_font

POINTS = 160
MIN_SOLIDITY = 0.55
OUT = Path(__file__).resolve().parents[1] / "src" / "auxfab" / "data" / "partners.json"
HIERO = "Noto Sans Egyptian Hieroglyphs"
SYMBOLS = "Noto Sans Symbols2"
GROUPS = {"E": "animal", "G": "animal", "I": "animal", "K": "animal", "L": "animal", "M": "plant",
          "P": "object", "W": "object", "Q": "object", "T": "object", "U": "object"}
#: Common names of well-known Gardiner signs (the others are named by their group and number).
NAMES = {
    "E001": "bull", "E006": "horse", "E007": "donkey", "E008": "kid", "E009": "calf", "E013": "cat",
    "E014": "dog", "E015": "jackal", "E017": "fox", "E020": "seth animal", "E022": "lion", "E023": "lying lion",
    "E024": "panther", "E026": "elephant", "E027": "giraffe", "E031": "goat", "E032": "baboon", "E034": "hare",
    "G001": "vulture", "G004": "buzzard", "G005": "falcon", "G014": "vulture", "G017": "owl", "G021": "guinea fowl",
    "G022": "hoopoe", "G025": "ibis", "G026": "ibis", "G027": "flamingo", "G029": "jabiru", "G031": "heron",
    "G036": "swallow", "G037": "sparrow", "G038": "goose", "G039": "pintail", "G040": "flying pintail",
    "G041": "alighting pintail", "G043": "quail chick", "G047": "duckling", "G053": "ba bird", "G054": "plucked bird",
    "I001": "lizard", "I003": "crocodile", "I005": "crocodile", "I007": "frog", "I008": "tadpole",
    "I009": "horned viper", "I010": "cobra", "I012": "rearing cobra", "I014": "snake",
    "K001": "tilapia", "K002": "barbel", "K003": "mullet", "K004": "oxyrhynchus", "K005": "petrocephalus",
    "K006": "fish scale", "L001": "dung beetle", "L002": "bee", "L004": "locust", "L006": "shell", "L007": "scorpion",
    "M001": "tree", "M002": "plant", "M009": "lotus flower", "M010": "lotus bud", "M012": "lotus leaf",
    "M015": "papyrus", "M017": "reed", "M023": "sedge", "M026": "flowering sedge", "M029": "pod",
    "M040": "bundle of reeds", "M043": "vine", "P001": "boat", "P003": "sacred barque", "P005": "sail",
    "P006": "mast", "P008": "oar", "W001": "oil jar", "W003": "basin", "W010": "cup", "W019": "milk jug",
    "W022": "beer jug", "W024": "bowl",
}
SYMBOL_CHARS = ("🐟🐦🕊🐈🐕🐀🐁🐂🐃🐄🐅🐆🐇🐉🐊🐋🐌🐍🐎🐏🐐🐑🐒🐓🐔🐖🐗🐘🐙🐚🐛"
                "🐜🐝🐞🐠🐡🐢🐣🐤🐥🐧🐨🐩🐪🐫🐬🦀🦁🦂🦃🦄🦅🦆🦇🦈🦉🦊🦋🦌🦍🦎🦏")


def _entry(char: str, font: str, name: str, kind: str) -> dict | None:
    try:
        contour = read_glyph(f"glyph:{char}@{font}")
    except Exception:  # noqa: BLE001 - a character the font lacks is skipped
        return None
    p = closed_resample(contour, 0, POINTS)
    if not is_simple(p) or signed_area(p) <= 0:
        return None
    poly = shapely.Polygon(p)
    if poly.area / poly.convex_hull.area < MIN_SOLIDITY:
        return None
    p = (p - np.asarray(poly.centroid.coords[0])) / np.sqrt(poly.area)
    return {"name": name, "kind": kind, "char": char, "codepoint": f"U+{ord(char):04X}", "font": font,
            "points": np.round(p, 4).tolist()}


def main() -> None:
    from fontTools.ttLib import TTFont

    entries = []
    path, _ = resolve_font(HIERO)
    for cp in sorted(TTFont(path).getBestCmap()):
        label = unicodedata.name(chr(cp), "").rsplit(" ", 1)[-1]
        group = label[:2] if label.startswith("AA") else label[:1]
        if group not in GROUPS or not label[len(group):].isdigit():
            continue
        name = NAMES.get(label, f"{GROUPS[group]} {label}")
        e = _entry(chr(cp), HIERO, name, GROUPS[group])
        if e is not None:
            entries.append(e)
    for ch in SYMBOL_CHARS:
        e = _entry(ch, SYMBOLS, unicodedata.name(ch).lower(), "animal")
        if e is not None:
            entries.append(e)
    doc = {"format": "auxfab.partners/1",
           "licence": "SIL Open Font License 1.1: the outlines are derived from the fonts named per shape, "
                      "Noto Sans Egyptian Hieroglyphs and Noto Sans Symbols2, Copyright 2017 Google Inc. "
                      "(Debian package fonts-noto-core); see https://openfontlicense.org",
           "points": POINTS, "shapes": entries}
    OUT.write_text(json.dumps(doc, separators=(",", ":")) + "\n", encoding="utf-8")
    kinds = {k: sum(e["kind"] == k for e in entries) for k in ("animal", "plant", "object")}
    print(f"wrote {OUT} with {len(entries)} shapes {kinds}")


if __name__ == "__main__":
    main()
