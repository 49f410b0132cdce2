"""Benchmark: tessellate + optimize on figure pairs and single figures drawn from font pictographs.

Prints per case the wall time and the CPU time (the same on an idle core), E_sim (against the input
silhouettes), the exactness checks (CDD, FDD, dual error) and the similarity-aligned, area-equalized
IoU of each input silhouette with its tile (:func:`auxfab.design.tessellate.silhouette_iou`, or
:func:`auxfab.design.similarity.posed_iou` where its search finds the better pose), then the
medians and the worst.  Run it on one core:

    .venv/bin/python benchmarks/bench_tessellate.py [--pairs-only | --singles-only | --partner-auto-only]
        [--merge edge|scalar]

``optimizes`` is the work the search's budget counts: the finalists and neighbours that went through the
full optimize (the winner's fit not counted); it is the same on any machine, the seconds are not.

``angle``, ``r`` and ``split`` are the fabricability minima over both tiles
(:mod:`auxfab.design.fabricable`, ``docs/fabricable.md``): the least interior angle at an anchor
(degrees), the least hinge neighbourhood and the least erosion that splits a tile (times sqrt(A));
``boundary`` the Hausdorff distance of each figure's outline from its tile's (times sqrt(A), after the
fit), ``range`` the closed patch's collision-free range before and after the fit (degrees per tile).

``lambda`` is the merge's λ of each edge of T1 (edges 0 to 3; all four equal with ``--merge scalar``,
the paper's single λ).

Singles run twice: ``--partner none`` (T2 what the edge swap leaves; the IoU of T1) and the default
``--partner auto`` (paired with a library figure; the IoU of T1 and of T2 with that figure).
"""

from __future__ import annotations

import statistics
import sys
import time

from auxfab.core.records import SearchOptions
from auxfab.design.metric import cdd, opposite
from auxfab.design.similarity import posed_iou
from auxfab.design.tessellate import silhouette_iou
from auxfab.inputs import tessellate
from auxfab.io import read_outline
from auxfab.mechanism.kinematics import require_exact_dual

SYM2, SYM, DJ = "Noto Sans Symbols2", "Noto Sans Symbols", "DejaVu Sans"
#: (label, glyph specs): the paper's kind of pairings, from fonts under the SIL OFL / DejaVu licence
PAIRS = [
    ("fish+boat", [f"glyph:🐟@{SYM2}", f"glyph:⛵@{SYM}"]),
    ("eagle+bird", [f"glyph:𐇮@{SYM2}", f"glyph:🐦@{SYM2}"]),
    ("bird+dove", [f"glyph:🐦@{SYM2}", f"glyph:🕊@{SYM2}"]),
    ("cat+dog", [f"glyph:🐈@{SYM2}", f"glyph:🐕@{SYM2}"]),
    ("knight+plane", [f"glyph:♞@{DJ}", f"glyph:✈@{DJ}"]),
    ("fish+dove", [f"glyph:🐟@{SYM2}", f"glyph:🕊@{SYM2}"]),
    ("flower+bird", [f"glyph:⚘@{DJ}", f"glyph:🐦@{SYM2}"]),
    ("dove+ship", [f"glyph:𐇯@{SYM2}", f"glyph:𐇨@{SYM2}"]),
]
SINGLES = [(label, [spec]) for label, spec in [
    ("fish", f"glyph:🐟@{SYM2}"), ("bird", f"glyph:🐦@{SYM2}"), ("dove", f"glyph:🕊@{SYM2}"),
    ("cat", f"glyph:🐈@{SYM2}"), ("dog", f"glyph:🐕@{SYM2}"), ("knight", f"glyph:♞@{DJ}"),
    ("plane", f"glyph:✈@{DJ}"), ("boat", f"glyph:⛵@{SYM}")]]


def case(label: str, specs: list[str], partner: str = "auto", merge: str = "scalar") -> list[float]:
    t0, c0 = time.perf_counter(), time.process_time()
    found = tessellate(specs, SearchOptions(partner=partner, merge=merge))
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    out = found.optimized.tessellation
    require_exact_dual(out)  # tiling exact: T2 is T1's edge swap on a parallelogram frame
    rep = out.metadata["report"]
    c = max(cdd(out.t1, out.rotation), cdd(out.t2, opposite(out.rotation)))
    sil = [read_outline(s)[1] for s in specs]
    partner_name = found.tessellation.metadata["tessellate"].get("partner")
    if partner_name:  # a single shape paired with a library figure: T2 is compared with that figure
        from auxfab.design.tessellate.partners import library

        sil.append(next(p.points for p in library() if p.label == partner_name))
    tiles = [out.t1.points, out.t2.points][: len(sil)]
    # the same similarity-aligned IoU found by two searches (4 starts; the best of 16 coarse turns), the
    # better kept: a fitted tile may face away from its silhouette, where 4 starts can miss the best pose
    ious = [max(silhouette_iou(s, t), posed_iou(s, t)) for s, t in zip(sil, tiles)]
    optimizes = sum(c["e_sim"] is not None for c in found.tessellation.metadata["tessellate"]["candidates"])
    lams = "/".join(f"{x:.2f}" for x in rep.get("lambda_edges", [rep["lambda"]]))  # T1 edges 0-3
    # fabricability (auxfab.design.fabricable): the least anchor angle, hinge neighbourhood and splitting
    # erosion over both tiles (the last two times sqrt(A))
    m = rep["minima"].values()
    fab = (min(min(t["corner_angle_deg"]) for t in m), min(min(t["hinge_radius"]) for t in m),
           min(t["split_erosion"] for t in m))
    print(f"{label:<13} {seconds:6.2f} s (cpu {cpu:5.2f} s, {optimizes:2d} optimizes)  E_sim {rep['e_sim']:.3f}  "
          f"CDD {c:.0e}  FDD {max(rep['fdd_after']):.1e}  lambda {lams}  IoU " + " ".join(f"{x:.3f}" for x in ious)
          + f"  angle {fab[0]:5.1f}  r {fab[1]:.3f}  split {fab[2]:.3f}"
          + ("  boundary " + "/".join(f"{x:.3f}" for x in rep["boundary"]) if rep.get("boundary") else "")
          + (f"  range {rep['range']['unfitted_deg']:.1f}->{rep['range']['fitted_deg']:.1f}"
             if rep.get("range") else "")
          + (f"  partner {partner_name}" if partner_name else ""), flush=True)
    FABRICABLE.append(fab)
    return ious


#: The fabricability figures of every case run, for the summary lines.
FABRICABLE: list[tuple[float, float, float]] = []


def main(argv: list[str]) -> None:
    groups = [("pairs", PAIRS, "auto"), ("singles --partner none (T1)", SINGLES, "none"),
              ("singles --partner auto (T1 and the partner's T2)", SINGLES, "auto")]
    if "--pairs-only" in argv:
        groups = groups[:1]
    if "--singles-only" in argv:
        groups = groups[1:]
    merge = argv[argv.index("--merge") + 1] if "--merge" in argv else "scalar"
    if "--partner-auto-only" in argv:
        groups = groups[2:]
    for name, cases, partner in groups:
        ious: list[float] = []
        firsts: list[float] = []  # the user's own figure (T1) of each case
        for label, specs in cases:
            found = case(label, specs, partner, merge)
            ious += found
            firsts.append(found[0])
        if cases is SINGLES and partner == "auto":
            print(f"{name}: the single figure's own IoU (T1) median {statistics.median(firsts):.3f} "
                  f"worst {min(firsts):.3f}", flush=True)
        print(f"{name}: IoU median {statistics.median(ious):.3f} worst {min(ious):.3f}; least anchor angle "
              f"{min(f[0] for f in FABRICABLE):.1f} deg, hinge neighbourhood {min(f[1] for f in FABRICABLE):.3f}, "
              f"splitting erosion {min(f[2] for f in FABRICABLE):.3f} (times sqrt(A))", flush=True)
        FABRICABLE.clear()


if __name__ == "__main__":
    main(sys.argv[1:])
