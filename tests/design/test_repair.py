"""The repair stage: moved edge points, an exact dual pair kept, the target angle reached."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auxfab.core.errors import NotDeployable
from auxfab.core.geometry import is_simple
from auxfab.core.records import RepairReport
from auxfab.core.tiling import dual_error
from auxfab.design.metric import cdd
from auxfab.design.repair import RepairOptions, repair
from auxfab.mechanism.kinematics import max_free_angle
from designs import hooked_design, naive_collides, non_adjacent_design, opposite_design


@pytest.mark.parametrize("make", [non_adjacent_design, opposite_design, hooked_design])
def test_repair_reaches_the_target_and_keeps_the_pair_exact(make):
    tess = make()
    before = max_free_angle(tess, 4, 4, 45.0).angle_deg
    assert before < 30.0
    out, rep = repair(tess, 30.0)
    assert rep.status == "reached" and rep.reached
    assert rep.free_angle_before_deg == pytest.approx(before, abs=1e-3)
    after = max_free_angle(out, 4, 4, 30.0)
    assert after.free and rep.free_angle_after_deg >= 30.0
    assert not any(naive_collides(out, 4, 4, math.radians(d)) for d in (5.0, 15.0, 25.0, 30.0))
    assert dual_error(out.t1, out.t2) <= 1e-9
    assert cdd(out.t1, out.rotation) == 0.0 and cdd(out.t2, "cw") == 0.0
    assert is_simple(out.t1.points) and is_simple(out.t2.points)
    # the anchor frame and the point counts are kept; the change is small
    assert np.allclose(out.t1.anchor_points, tess.t1.anchor_points, atol=1e-12)
    assert out.t1.anchors == tess.t1.anchors
    assert 0.9 < rep.iou["T1"] < 1.0 and 0.9 < rep.iou["T2"] < 1.0
    assert rep.cdd == {"T1": 0.0, "T2": 0.0} and rep.dual_error <= 1e-9
    assert rep.max_move_rel < 0.1
    assert out.metadata["repair"]["status"] == "reached"
    # a frozen record; its document (the manifest's) round-trips, and the tessellation keeps it less the limits
    with pytest.raises(AttributeError):
        rep.status = "stalled"  # type: ignore[misc]
    doc = rep.to_dict()
    assert RepairReport.from_dict(doc) == rep and list(doc)[:3] == ["target_angle_deg", "free_angle_before_deg",
                                                                    "limit_before"]
    assert out.metadata["repair"] == {k: v for k, v in doc.items() if k not in ("limit_before", "limit_after")}


def test_repair_leaves_a_free_tessellation_alone(square_tessellation):
    out, rep = repair(square_tessellation, 30.0)
    assert rep.status == "already-free"
    assert out.isclose(square_tessellation, atol=0.0)
    assert rep.iou == {"T1": 1.0, "T2": 1.0}


def test_repair_never_loses_ground_when_stopped_early():
    tess = non_adjacent_design()
    out, rep = repair(tess, 30.0, RepairOptions(max_iter=1))
    assert rep.iterations == 1
    assert rep.status in ("max-iterations", "reached")
    assert rep.free_angle_after_deg >= rep.free_angle_before_deg
    assert dual_error(out.t1, out.t2) <= 1e-9


def test_repair_rejects_inexact_input(example_tessellation):
    with pytest.raises(NotDeployable, match="auxfab optimize"):
        repair(example_tessellation, 30.0)
