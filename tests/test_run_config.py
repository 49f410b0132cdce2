"""RunConfig as one record per concern, built from the flat options (RunConfig.of) and read back (flat)."""

from __future__ import annotations

import dataclasses

import pytest

from auxfab.core.records import OptimizeOptions
from auxfab.run_config import FLAT, FLAT_FIELDS, GROUPS, RunConfig


def test_every_field_of_every_group_has_one_flat_name():
    fields = {(group, f.name) for group, record in GROUPS.items() for f in dataclasses.fields(record)}
    # the optimizer's own options are not a run's: a run never shifts S2's anchors or repairs inside optimize
    own = {("optimize", "s2_anchor_shift"), ("optimize", "target_angle")}
    assert set(FLAT.values()) == fields - own
    assert len(set(FLAT.values())) == len(FLAT) == len(FLAT_FIELDS)
    assert {f.name for f in dataclasses.fields(RunConfig)} == set(GROUPS)


def test_of_puts_each_option_in_its_record_and_flat_gives_it_back():
    config = RunConfig.of(inputs=("a.svg", "b.svg"), joint="bridge-pla", joint_overrides={"neck_mm": 2.0},
                          grid=(2, 3), cell_mm=30.0, output="out", progress=False, frame="square",
                          repair_target_deg=20.0)
    assert config.input.inputs == ("a.svg", "b.svg")
    assert (config.joint.preset, dict(config.joint.overrides)) == ("bridge-pla", {"neck_mm": 2.0})
    assert (config.fabrication.grid, config.spec.cell_mm) == ((2, 3), 30.0)
    assert (config.output.folder, config.output.progress) == ("out", False)
    assert config.optimize == OptimizeOptions(frame="square")
    assert config.deploy.repair_target_deg == 20.0
    assert RunConfig.of(**config.flat()) == config
    assert list(config.flat()) == list(FLAT_FIELDS)
    assert RunConfig.of() == RunConfig()


def test_an_unknown_option_is_refused_and_the_records_are_frozen():
    with pytest.raises(TypeError, match="'target_angle'"):
        RunConfig.of(target_angle=30.0)  # the optimizer's option, not a run's
    with pytest.raises(TypeError, match="'gird'"):
        RunConfig.of(gird=(2, 2))
    with pytest.raises(dataclasses.FrozenInstanceError):
        RunConfig().fabrication.grid = (1, 1)  # type: ignore[misc]
