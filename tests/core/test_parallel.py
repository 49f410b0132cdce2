"""auxfab.core.parallel: the job count, the map over worker processes, and builds that are the same for any number."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from auxfab.core.errors import FabricationError
from auxfab.core.parallel import cpus, map_jobs, resolve_jobs


def _square(x: int) -> tuple[int, int]:
    import os

    return x * x, os.getpid()


def test_map_jobs_runs_the_tasks_in_worker_processes_in_order():
    import os

    got = map_jobs(_square, list(range(7)), jobs=2)
    assert [v for v, _ in got] == [x * x for x in range(7)]
    assert os.getpid() not in {pid for _, pid in got}  # in the workers, not here
    assert {pid for _, pid in map_jobs(_square, [3], jobs=4)} == {os.getpid()}  # one task: here


def _fail(x):
    raise FabricationError(f"task {x} cannot be built", fields=("cell_mm",))


def test_a_task_error_is_raised_here_with_its_fields():
    with pytest.raises(FabricationError, match="task 1 cannot be built") as err:
        map_jobs(_fail, [1, 2], jobs=2)
    assert err.value.fields == ("cell_mm",)


@pytest.mark.parametrize("bad", [0, -1, 1.5, "two", True])
def test_resolve_jobs_refuses_what_is_not_a_count(bad):
    with pytest.raises(FabricationError, match="at least 1"):
        resolve_jobs(bad)


def test_resolve_jobs_auto_is_the_cpus_this_process_may_use_where_a_pool_pays(monkeypatch):
    import auxfab.core.parallel as parallel

    for n, want in ((1, 1), (2, 1), (3, 1), (4, 4), (16, 16)):
        monkeypatch.setattr(parallel, "cpus", lambda n=n: n)
        assert resolve_jobs("auto") == want, n
    assert resolve_jobs(3) == 3 and cpus() >= 1


def test_a_tessellation_pickles_with_its_metadata():
    from auxfab.core.examples import example

    tess = example()
    back = pickle.loads(pickle.dumps(tess))
    assert dict(back.metadata) == dict(tess.metadata) and type(back.metadata) is type(tess.metadata)
    assert np.array_equal(back.t1.points, tess.t1.points) and back.rotation == tess.rotation


@pytest.mark.slow
def test_parts_built_in_two_processes_are_the_serial_parts():
    from auxfab.fab.fabrication import fabricate
    from auxfab.fab.solids import bounds, surface_area, volume
    from auxfab.pipeline import RunConfig, prepare

    tess = prepare(RunConfig.of(progress=False)).tessellation
    serial = fabricate(tess, grid=(4, 4), auxetic=True, jobs=1)
    pooled = fabricate(tess, grid=(4, 4), auxetic=True, jobs=2)
    assert [p.name for p in serial.parts] == [p.name for p in pooled.parts]
    for a, b in zip(serial.parts, pooled.parts):
        assert volume(b.mesh) == pytest.approx(volume(a.mesh), rel=1e-9), a.name
        assert surface_area(b.mesh) == pytest.approx(surface_area(a.mesh), rel=1e-9), a.name
        np.testing.assert_allclose(bounds(b.mesh), bounds(a.mesh), rtol=1e-9, atol=1e-9)
        assert a.variant == b.variant and np.array_equal(a.placement, b.placement)
        assert b.mesh.genus() == a.mesh.genus()
    assert serial.report.checks == pooled.report.checks
    assert serial.report.angle_range_deg == pooled.report.angle_range_deg


def test_run_refuses_a_job_count_below_one(capsys, tmp_path):
    from conftest import run_main

    code, out, err = run_main(capsys, "run", "--jobs", "0", "-o", str(tmp_path / "out"))
    assert code == 2 and "--jobs" in err and "at least 1" in err
    assert not (tmp_path / "out").exists()
