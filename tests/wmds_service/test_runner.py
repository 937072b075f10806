"""The runner's scenario side: library names and trajectory files through the registry."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wmds_service.errors import InputError
from wmds_service.reference import SIGNAL_UNITS
from wmds_service.runner import job_reference, prepare_job, prepare_trajectory_job
from wmds_service.scenarios.trajectory_file import load_trajectory_file


def _csv(path: Path, seconds: float = 4.0) -> Path:
    t = np.arange(0.0, seconds + 0.05, 0.1)
    cols = (t, 0.5 * np.sin(t), np.sin(0.7 * t), 0.1 * np.sin(0.7 * t))
    path.write_text("t_s,ax_m_s2,ay_m_s2,yaw_rate_rad_s\n" + "".join(
        ",".join(repr(float(v)) for v in row) + "\n" for row in zip(*cols, strict=True)))
    return path


def _same(a, b) -> bool:  # noqa: ANN001
    return all(getattr(a, s).tobytes() == getattr(b, s).tobytes() for s in SIGNAL_UNITS)


def test_a_trajectory_job_is_the_file_source_with_cueing_on(tmp_path: Path) -> None:
    path = _csv(tmp_path / "drive.csv")
    params = {"tire.cornering_stiffness_scale": 0.8}
    job, ref = prepare_trajectory_job(path, "dynCLC", params=params)
    info = job.scenario
    assert (info.name, info.source, info.cueing_on_by_default) == ("file:drive.csv", "file",
                                                                   True)
    assert info.duration_s == pytest.approx(4.0) and info.description == ref.description
    assert (ref.name, ref.source) == ("file:drive.csv", "file")
    assert job.spec == f"file:{path}" and job.overrides == params
    assert (job.control.tilt.enabled, job.control.washout.enabled) == (1, 1)
    # resolved like a traffic scenario (cueing on, the tire sweep coupled into the MC)
    traffic = prepare_job("sumo-right-turn", "dynCLC", params=params)
    assert job.plant == traffic.plant and job.control == traffic.control
    assert job.control.mc.cornering_stiffness_scale == 0.8
    assert _same(job_reference(job), ref)
    assert _same(load_trajectory_file(path, dt_s=job.plant.solver.dt_s), ref)


def test_a_trajectory_job_honours_duration_and_overrides(tmp_path: Path) -> None:
    path = _csv(tmp_path / "drive.csv")
    job, ref = prepare_trajectory_job(path, "kinOLC", 2.0, {"tilt.enabled": 0})
    assert ref.duration_s == pytest.approx(2.0) and job.duration_s == 2.0
    assert (job.control.tilt.enabled, job.control.washout.enabled) == (0, 1)
    assert _same(job_reference(job), ref)
    with pytest.raises(InputError) as err:
        prepare_trajectory_job(path, "dynCLC", 0.0)
    assert err.value.field == "duration_s"
    with pytest.raises(InputError) as err:
        prepare_trajectory_job(path, "fastCLC")
    assert err.value.field == "setup"


def test_a_job_request_cannot_name_a_file(tmp_path: Path) -> None:
    path = _csv(tmp_path / "drive.csv")
    for spec in (str(path), f"file:{path}"):
        with pytest.raises(InputError) as err:
            prepare_job(spec, "dynCLC")
        assert err.value.field == "scenario" and "horizontal8" in err.value.choices


def test_library_jobs_take_the_cueing_default_of_their_source() -> None:
    paper = prepare_job("standstill", "dynCLC", 1.0)
    assert (paper.control.tilt.enabled, paper.control.washout.enabled) == (0, 0)
    assert paper.spec == "standstill" and paper.scenario.source == "paper"
    ref = job_reference(paper)
    assert (ref.name, ref.source) == ("standstill", "paper")
    assert ref.duration_s == pytest.approx(1.0)
