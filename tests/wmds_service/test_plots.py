"""The plots drawn in a child process (``PlotProcess`` of wmds_service/plot_process.py, what
``wmds run`` uses) against the same plots drawn in this process, and the child's failures."""

from __future__ import annotations

import dataclasses
import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from wmds_service.plot_process import PlotError, PlotProcess
from wmds_service.plots import plot_data, write_plots
from wmds_service.runner import write_artifacts
from wmds_service.simulation import SimulationResult

NAMES = ["error_cdf.png", "perception.png", "timeseries.png", "workspace.png"]


@pytest.fixture(scope="module")
def result(accel_arc_result: SimulationResult) -> SimulationResult:
    return accel_arc_result  # conftest: 1 s accelerating on an arc, tilt coordination on


def test_the_child_draws_the_same_pngs_as_this_process(result: SimulationResult,
                                                       tmp_path: Path) -> None:
    here, there = tmp_path / "here", tmp_path / "there"
    here.mkdir()
    there.mkdir()
    write_plots(result, here)
    plotter = PlotProcess()
    plotter.submit(plot_data(result), there)
    paths = plotter.result()
    assert sorted(p.name for p in paths) == NAMES
    for name in NAMES:  # Agg is deterministic: byte for byte the same file
        assert (there / name).read_bytes() == (here / name).read_bytes(), name


def test_write_artifacts_with_a_plotter(result: SimulationResult, tmp_path: Path) -> None:
    write_artifacts(result, {"finite": True}, tmp_path, mcap=True, plotter=PlotProcess())
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [*NAMES, "metrics.json", "run.mcap"]), "every artifact, no temporary file"


def test_a_plotter_not_needed_is_closed(result: SimulationResult, tmp_path: Path) -> None:
    plotter = PlotProcess()
    write_artifacts(result, {"finite": True}, tmp_path, mcap=False, plots=False,
                    plotter=plotter)
    assert not plotter._proc.is_alive()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["metrics.json"]


def test_a_drawing_error_is_raised_with_the_childs_traceback(result: SimulationResult,
                                                             tmp_path: Path) -> None:
    bad = dataclasses.replace(plot_data(result), path_x=np.empty(0))  # x and y differ
    plotter = PlotProcess()
    plotter.submit(bad, tmp_path)
    with pytest.raises(PlotError, match="ValueError: x and y must have same first"):
        plotter.result()
    assert not list(tmp_path.glob("workspace.png")), "no plot of the bad data"


def test_a_killed_child_is_an_error_naming_its_exit(result: SimulationResult,
                                                    tmp_path: Path) -> None:
    plotter = PlotProcess()
    assert plotter._proc.pid is not None
    os.kill(plotter._proc.pid, signal.SIGKILL)
    plotter._proc.join()
    with pytest.raises(PlotError, match=f"exit code {-signal.SIGKILL}"):
        plotter.submit(plot_data(result), tmp_path)
        plotter.result()


def test_an_error_in_the_forked_plot_names_it_with_its_traceback(
        result: SimulationResult, tmp_path: Path) -> None:
    """perception.png is drawn in a process the plot process forks (FORKED_PLOTS): its
    failure reaches the parent with that process's traceback; the other plots are drawn."""
    data = plot_data(result)
    bad = dataclasses.replace(data.perception[0], simulator=data.perception[0].simulator[:-1])
    plotter = PlotProcess()
    plotter.submit(dataclasses.replace(data, perception=(bad, *data.perception[1:])), tmp_path)
    with pytest.raises(PlotError,
                       match=r"(?s)drawing workspace.png, perception.png failed.*ValueError"):
        plotter.result()
    assert sorted(p.name for p in tmp_path.glob("*.png")) == [
        "error_cdf.png", "timeseries.png", "workspace.png"]


def test_frames_built_before_the_data_draw_the_same_pngs(result: SimulationResult,
                                                         tmp_path: Path) -> None:
    """The child builds the plots' frames while it waits for the data (plots.prepare):
    submitted late, so that it has, the PNGs are the bytes drawn in this process at once."""
    here, there = tmp_path / "here", tmp_path / "there"
    here.mkdir()
    there.mkdir()
    write_plots(result, here)
    plotter = PlotProcess()
    time.sleep(3.0)  # the child imports matplotlib (~1 s) and builds the frames meanwhile
    plotter.submit(plot_data(result), there)
    plotter.result()
    for name in NAMES:
        assert (there / name).read_bytes() == (here / name).read_bytes(), name


def test_envelope_keeps_each_blocks_extremes_in_order() -> None:
    from wmds_service.plots import envelope

    rng = np.random.default_rng(7)
    n, bins = 60_001, 500
    x = np.arange(n) * 1e-3
    y = np.cumsum(rng.normal(size=n))
    xe, ye = envelope(x, y, bins)
    k = n // bins
    assert np.all(np.diff(xe) > 0)  # the samples' own order, none twice
    assert xe[0] == x[0] and xe[-1] == x[-1]
    assert xe.shape[0] <= 4 * (n // k) + k
    kept = set(np.round(xe / 1e-3).astype(int).tolist())
    for b in range(n // k):  # every block's lowest and highest sample is drawn
        block = y[b * k:(b + 1) * k]
        assert b * k + int(block.argmin()) in kept and b * k + int(block.argmax()) in kept
    assert set(ye.tolist()) <= set(y.tolist())
    short = np.arange(10.0)
    assert envelope(short, short, bins)[1] is short  # fewer than 8 samples a block: whole


def test_an_envelope_draws_as_the_whole_line() -> None:
    """A 60 000-sample noisy line at the time plot's size: drawn whole and as its envelope
    (CURVE_BINS blocks), the two rasters agree but for anti-aliasing."""
    import io

    from PIL import Image

    from wmds_service.plots import CURVE_BINS, DPI, agg_subplots, envelope

    rng = np.random.default_rng(3)
    t = np.arange(60_000) * 1e-3
    y = np.sin(t) + 0.3 * rng.normal(size=t.shape[0]) * (t > 30)
    rasters = []
    for line in ((t, y), envelope(t, y, CURVE_BINS)):
        fig, a = agg_subplots()(figsize=(10, 7 / 3))
        a.plot(*line)
        a.set_xlim(0, 60)
        a.set_ylim(-2.5, 2.5)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=DPI)
        rasters.append(np.asarray(Image.open(buf).convert("L"), dtype=float))
    diff = np.abs(rasters[0] - rasters[1])
    assert float((diff > 64).mean()) < 0.002
    assert float(diff.mean()) < 1.0
