"""From silhouettes to tessellations: anchor search (dihedral Escherization).

One shape ``S``: choose four anchors on its outline and a frame family.  T1
is ``S`` with its anchors moved onto the template frame, T2 is whatever the
edge swap implies (:func:`auxfab.core.tiling.swap_edges`).  Two shapes ``A`` and
``B``: choose four anchors on each, and the similarity (rotation, scale,
position) that puts ``B``'s anchor frame on ``A``'s, so that the merge of
``A`` with the swap of ``B`` stays close to both (the merge step's E_sim).

The search runs on arc-length anchor positions (a grid of :data:`GRID` per
outline) in three stages:

1. **coarse** - every anchor quadruple on a grid of ``GRID / COARSE_STEP``
   positions is ranked per shape with the batch DepDis
   (:func:`auxfab.design.metric.depdis_batch`) plus a *deformation cost*: how far
   the anchors move to the template, how far the edges are from being
   radially monotone about their hinges (what the exact CDD repair will
   change), and how well the outline's area fits the frame.  For two shapes,
   the best quadruples of each are paired (with the four cyclic labellings
   of ``B``) and ranked by the distance between ``A``'s edges and ``B``'s
   swapped edges once both frames sit on the common template.
2. **fine** - coordinate descent moves single anchors by a few grid steps.
3. **cheap similarity** - the best few are built at full resolution,
   merged, their edges made radially monotone (isotonic regression of the
   hinge distance), and scored by the IoU of each input with its tile.

The package holds the batch scores (:mod:`.batch`), the shape helpers
(:mod:`.shapes`), the candidates built and scored cheaply (:mod:`.candidates`)
and the search over them (:mod:`.search`).

The best ``candidates`` then go through the full :func:`auxfab.design.optimization.optimize`
(near twins dropped, the best candidate of each rotation of ``B`` first, within a
budget counted in full optimizes, so the same outlines give the same winner on any
machine and under any load) and the one whose tiles look most like the silhouettes wins
(the highest worst :func:`~auxfab.design.similarity.posed_iou`); its placement is then
refined the same way (one anchor moved a few grid steps, each neighbour through the
full optimize).  :func:`from_outlines` returns the winner as
an *input* tessellation (S1, S2 with anchors) that ``auxfab optimize``
accepts, with ``metadata["tessellate"]`` recording the choice, together with
its optimize result (:class:`Tessellated`).  This package takes outlines as
arrays and knows no file names: :mod:`auxfab.inputs` reads them (through
:func:`auxfab.io.read_outline`) and composes the stages.
"""

from __future__ import annotations

from .batch import GRID, FrameLimits
from .candidates import DEFAULT_POINTS, tessellate_one, tessellate_two
from .search import Tessellated, check_options, from_outlines
from .shapes import Outline, best_fit_iou, monotone_edges, silhouette_iou

__all__ = [
    "Outline",
    "from_outlines",
    "check_options",
    "Tessellated",
    "tessellate_one",
    "tessellate_two",
    "best_fit_iou",
    "silhouette_iou",
    "monotone_edges",
    "FrameLimits",
    "GRID",
    "DEFAULT_POINTS",
]
