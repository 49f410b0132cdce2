"""DXF R2010 in millimetres (``$INSUNITS = 4``) for laser cutting.

Layers, each with its own ACI colour so that laser software which maps
operations by colour tells them apart (:data:`LAYERS`):

- ``MARK`` (blue, 5): part labels (TEXT) and hinge crosses, for engraving;
- ``LABEL`` (green, 3): a sheet's tile labels (TEXT), each inside its tile and
  2 mm clear of every cut; empty unless labels are asked for;
- ``HOLES`` (magenta, 6): pin holes as CIRCLEs;
- ``CUT`` (red, 1): closed LWPOLYLINE contours, every inner contour before
  any outer one.

``$EXTMIN``/``$EXTMAX`` hold the drawing's true extents (ezdxf writes the
model space's own extents into the header on save, so they are set there).

Entities are written in that order, which is the order most laser software
runs them in when "cut inner first" is off.  Every cut is drawn once: a
listed pin hole or bore is a HOLES circle and not also a CUT contour.

Snap-ring parts are two-layer prints whose deployed footprints overlap at the
stacked ring discs; their drawing lays each whole footprint flat as on the
print plates (plates side by side), so no two CUT outlines overlap, and says
so in a MARK note under the parts (:data:`~auxfab.fab.exporters.drawing.FLAT_NOTE`).
A bridged sheet is drawn deployed: one outer cut boundary with its holes.

ezdxf stamps the time and random GUIDs into every file, and orders its CLASS
section by a set of strings; this writer has it write its fixed metadata
instead (2000-01-01, zero GUIDs) and registers the classes in sorted order,
so the same drawing gives the same file byte for byte (issue 26).
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .drawing import MARK_SIZE, drawing
from .layout import Layout

__all__ = ["write", "LAYERS"]

#: layer -> ACI colour (distinct: laser software maps colours to operations)
LAYERS = {"MARK": 5, "LABEL": 3, "HOLES": 6, "CUT": 1}
#: ezdxf's option is process-wide: one drawing at a time switches it (threads of the server may write)
_FIXED_METADATA = threading.Lock()


@contextmanager
def _fixed_metadata() -> Iterator[None]:
    """ezdxf's fixed dates and GUIDs while a document is made and saved; the option as it was after."""
    import ezdxf

    with _FIXED_METADATA:
        before = ezdxf.options.write_fixed_meta_data_for_testing
        ezdxf.options.write_fixed_meta_data_for_testing = True
        try:
            yield
        finally:
            ezdxf.options.write_fixed_meta_data_for_testing = before


def write(lay: Layout, path: Path, *, kerf_mm: float = 0.0, labels: bool = True) -> None:
    """Write the cut drawing of ``lay`` (see :func:`auxfab.fab.exporters.drawing.drawing`)."""
    d = drawing(lay, kerf_mm=kerf_mm, labels=labels)
    with _fixed_metadata():
        _save(d, path)


def _save(d, path: Path) -> None:
    """The DXF document of the drawing ``d`` (:func:`~auxfab.fab.exporters.drawing.drawing`), saved to ``path``."""
    import ezdxf
    from ezdxf import bbox, units
    from ezdxf.enums import TextEntityAlignment

    doc = ezdxf.new("R2010", units=units.MM)
    doc.header["$MEASUREMENT"] = 1
    for name, color in LAYERS.items():
        doc.layers.add(name, color=color)
    msp = doc.modelspace()
    texts = [msp.add_text(text, height=h, dxfattribs={"layer": layer}).set_placement(
        (x, y), align=TextEntityAlignment.MIDDLE_CENTER)
        for layer, items in (("MARK", d.texts), ("LABEL", d.labels)) for x, y, h, text in items]
    for x, y in d.crosses:
        msp.add_line((x - MARK_SIZE, y), (x + MARK_SIZE, y), dxfattribs={"layer": "MARK"})
        msp.add_line((x, y - MARK_SIZE), (x, y + MARK_SIZE), dxfattribs={"layer": "MARK"})
    for x, y, r in d.holes:
        msp.add_circle((x, y), r, dxfattribs={"layer": "HOLES"})
    for ring in (*d.inner, *d.outer):
        msp.add_lwpolyline(ring.tolist(), format="xy", close=True, dxfattribs={"layer": "CUT"})
    # saving copies the model space's extents into $EXTMIN/$EXTMAX (1e20 placeholders unless set)
    lo, hi = _extents(d, [(t, item) for t, item in zip(texts, (*d.texts, *d.labels))], bbox)
    msp.dxf.extmin, msp.dxf.extmax = (lo[0], lo[1], 0.0), (hi[0], hi[1], 0.0)
    # saving registers a CLASS per entity type in use in the order of a set of strings, which changes
    # with the process's hash seed; registered first in sorted order, they keep it
    for dxftype in sorted(doc.entitydb.dxf_types_in_use()):
        doc.classes.add_class(dxftype)
    doc.saveas(path)


def _extents(d, texts, bbox) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)`` of everything drawn: what ``ezdxf.bbox.extents`` of the model space gives.

    Contours, circles and crosses bound themselves; ezdxf measures a text
    from its font, slowly, so only the texts whose generous box (a full em
    per character, 1.5 em high) reaches outside the rest are measured.
    """
    pts = [*d.inner, *d.outer]
    pts += [np.array([[x - r, y - r], [x + r, y + r]]) for x, y, r in d.holes]
    pts += [np.array([[x - MARK_SIZE, y - MARK_SIZE], [x + MARK_SIZE, y + MARK_SIZE]]) for x, y in d.crosses]
    xy = np.concatenate(pts) if pts else np.zeros((0, 2))
    lo, hi = (xy.min(axis=0), xy.max(axis=0)) if len(xy) else (np.full(2, np.inf), np.full(2, -np.inf))
    far = []
    for entity, (x, y, h, text) in texts:
        half = np.array([0.5 * len(text) * h + h, 0.75 * h])
        if np.any(np.array([x, y]) - half < lo) or np.any(np.array([x, y]) + half > hi):
            far.append(entity)
    if far:
        box = bbox.extents(far)
        lo, hi = np.minimum(lo, [box.extmin.x, box.extmin.y]), np.maximum(hi, [box.extmax.x, box.extmax.y])
    return lo, hi
