"""The PNG plots of a run: error CDFs (paper Fig. 11/12), reference vs simulated (Fig. 9/10),
the hall-floor path, perceived vehicle vs perceived simulator (``perception.png``).

Two steps, so the drawing can run in another process: :func:`plot_data` takes what the
plots show out of a :class:`~wmds_service.simulation.SimulationResult` (numpy only, a few
MB), :func:`draw_plots` draws it with matplotlib (in ``wmds run``: in the processes of
:mod:`wmds_service.plot_process`).
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from wmds_service.simulation import SimulationResult

# Importing this module is light (numpy only; matplotlib when drawing).

PLOT_POINTS = 5000  # samples per line of perception.png
DPI = 90
PNG_LEVEL = 1  # zlib level of the PNGs (below, _save)
CURVE_BINS = 2000  # blocks per line of many samples (envelope): 2x the widest plot's pixels

FloatArray = NDArray[np.floating]


@dataclass(frozen=True, slots=True)
class PerceptionTrace:
    """One channel of ``perception.png``, every k-th sample."""

    name: str
    unit: str
    vehicle: FloatArray
    simulator: FloatArray
    threshold: float
    false_cue: NDArray[np.bool_]  # per plotted sample: any false cue in its block


@dataclass(frozen=True, slots=True)
class PlotData:
    """What the plots show, as plain arrays (picklable: it goes to :class:`PlotProcess`)."""

    title: str  # "<scenario> / <setup>"
    t_s: FloatArray
    reference: tuple[FloatArray, FloatArray, FloatArray]  # ax, ay, yaw acceleration
    simulated: tuple[FloatArray, FloatArray, FloatArray]  # what the driver gets
    path_x: FloatArray
    path_y: FloatArray
    perception_t_s: FloatArray
    perception: tuple[PerceptionTrace, ...]


def _plotted(values: FloatArray) -> FloatArray:
    """An array as the plots take it: float32 (7 significant digits, far finer than a pixel;
    half the bytes that go to the plot process)."""
    return np.asarray(values, dtype=np.float32)


def envelope(x: FloatArray, y: FloatArray, bins: int) -> tuple[FloatArray, FloatArray]:
    """A line of many samples as the points that draw the same at ``bins`` columns: per
    block of consecutive samples its first, lowest, highest and last one, in their order
    (at most 4 per block, none twice). Lines narrower than that come back whole."""
    n = y.shape[0]
    k = n // bins
    if k < 8:
        return x, y
    m = (n // k) * k
    blocks = y[:m].reshape(-1, k)
    base = np.arange(0, m, k)
    pick = np.stack([base, base + blocks.argmin(axis=1), base + blocks.argmax(axis=1),
                     base + k - 1], axis=1)
    idx = np.unique(np.concatenate([pick.reshape(-1), np.arange(m, n)]))  # sorted, once
    return x[idx], y[idx]


def plot_data(result: SimulationResult) -> PlotData:
    """The arrays of every plot of ``result`` (the perceived signals computed here)."""
    from plant.layout import X
    from wmds_service.perception import (
        CHANNEL_UNITS,
        CHANNELS,
        false_cue_mask,
        load_perception_params,
        perceived_signals,
    )

    ref = result.reference
    n = result.n_steps
    params = load_perception_params()
    sig = perceived_signals(result, params)
    # every k-th sample (the perceived signals are low-passed: 5000 points show them), and a
    # false cue marked where any sample of a block has one (short ones stay visible)
    k = max(1, n // PLOT_POINTS)
    starts = np.arange(0, n, k)
    traces = []
    for ch in CHANNELS:
        veh, sim = sig[ch]
        th = params.threshold.of(ch)
        traces.append(PerceptionTrace(
            name=ch, unit=CHANNEL_UNITS[ch].replace("^2", "²"), vehicle=veh[::k],
            simulator=sim[::k], threshold=th,
            false_cue=np.maximum.reduceat(false_cue_mask(veh, sim, th), starts)))
    return PlotData(
        title=f"{ref.name} / {result.setup.name}",
        t_s=_plotted(result.t_s),
        reference=(_plotted(ref.ax_m_s2[:n]), _plotted(ref.ay_m_s2[:n]),
                   _plotted(ref.yaw_acc_rad_s2[:n])),
        simulated=tuple(_plotted(a) for a in result.perceived()),  # type: ignore[arg-type]
        path_x=result.states[:, X.POS_X],
        path_y=result.states[:, X.POS_Y],
        perception_t_s=result.t_s[::k],
        perception=tuple(traces),
    )


def write_plots(result: SimulationResult, out_dir: Path) -> list[Path]:
    """Draw every plot of ``result`` into ``out_dir`` (in this process)."""
    return draw_plots(plot_data(result), out_dir)


Subplots = Callable[..., tuple[Any, Any]]


def agg_subplots() -> Subplots:
    """``subplots(*grid, figsize=..., **kw) -> (figure, axes)`` on matplotlib's object API
    with the Agg canvas. Not pyplot: its import and figure manager cost ~0.07 s, and no
    figure is shown."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    def subplots(*grid: int, figsize: tuple[float, float], **kw: Any) -> tuple[Any, Any]:
        fig = Figure(figsize=figsize)
        FigureCanvasAgg(fig)
        return fig, fig.subplots(*grid, **kw)

    return subplots


_LABELS = (("ax", "m/s²"), ("ay", "m/s²"), ("yaw acc", "rad/s²"))


# A plot is a generator: the first ``next`` builds the figure's frame (axes, labels, grid,
# margins: what needs no data), ``send((data, path))`` draws the data and saves the PNG (its
# return value is the path). The plot process builds the frames while the run still
# simulates (:func:`prepare`), so only the data is drawn once it comes.
PlotSteps = Generator[None, tuple[PlotData, Path], Path]


def _error_cdf_plot(subplots: Subplots) -> PlotSteps:
    """The CDF of |reference - simulated| per axis (paper Fig. 11/12)."""
    fig, axes = subplots(1, 3, figsize=(12, 3.6))
    for a, (name, unit) in zip(axes, _LABELS, strict=True):
        a.set_xlabel(f"|Δ{name}| [{unit}]")
        a.set_ylabel("CDF [%]")
        a.grid(True)
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.16, top=0.86, wspace=0.28)
    data, path = yield
    for a, r, s in zip(axes, data.reference, data.simulated, strict=True):
        e = np.sort(np.abs(r - s))
        a.plot(*envelope(np.linspace(0, 100, e.shape[0]), e, CURVE_BINS)[::-1])
    fig.suptitle(f"{data.title}: error CDF (eq. 9-11)")
    return _save(fig, path)


def _timeseries_plot(subplots: Subplots) -> PlotSteps:
    """Reference vs simulated per axis over time (paper Fig. 9/10)."""
    fig, axes = subplots(3, 1, figsize=(10, 7), sharex=True)
    for a, (name, unit) in zip(axes, _LABELS, strict=True):
        a.set_ylabel(f"{name} [{unit}]")
        a.grid(True)
    axes[-1].set_xlabel("t [s]")
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.08, top=0.93, hspace=0.12)
    data, path = yield
    for a, r, s in zip(axes, data.reference, data.simulated, strict=True):
        a.plot(*envelope(data.t_s, r, CURVE_BINS), label="reference")
        a.plot(*envelope(data.t_s, s, CURVE_BINS), label="simulated", alpha=0.8)
    axes[0].legend(loc="upper right")
    fig.suptitle(data.title)
    return _save(fig, path)


def _workspace_plot(subplots: Subplots) -> PlotSteps:
    """The WMDS CG's path on the hall floor."""
    fig, a = subplots(figsize=(5.5, 5.5))
    a.set_xlabel("x [m]")
    a.set_ylabel("y [m]")
    a.grid(True)
    fig.subplots_adjust(left=0.15, right=0.97, bottom=0.11, top=0.93)
    data, path = yield
    a.plot(data.path_x, data.path_y, label="WMDS CG")
    a.plot(data.path_x[0], data.path_y[0], "ko", label="start")
    a.set_aspect("equal", adjustable="datalim")
    a.legend()
    a.set_title(f"hall floor: {data.title}")
    return _save(fig, path)


def _perception_plot(subplots: Subplots) -> PlotSteps:
    """Perceived vehicle vs perceived simulator per channel (``perception.py``), the
    detection threshold as a band and the false cues shaded."""
    from wmds_service.perception import CHANNELS

    fig, axes = subplots(len(CHANNELS), 1, figsize=(10, 10), sharex=True)
    for a in axes:
        a.grid(True)
    axes[-1].set_xlabel("t [s]")
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.06, top=0.94, hspace=0.14)
    data, path = yield
    t = data.perception_t_s
    for a, tr in zip(axes, data.perception, strict=True):
        th = tr.threshold
        a.axhspan(-th, th, color="0.85", label="below threshold")
        a.plot(t, tr.vehicle, label="perceived vehicle")
        a.plot(t, tr.simulator, label="perceived simulator", alpha=0.8)
        lo = min(float(tr.vehicle.min()), float(tr.simulator.min()), -th)
        hi = max(float(tr.vehicle.max()), float(tr.simulator.max()), th)
        a.fill_between(t, lo, hi, where=tr.false_cue, color="tab:red", alpha=0.15,
                       linewidth=0, label="false cue")
        a.set_ylabel(f"{tr.name} [{tr.unit}]")
    axes[0].legend(loc="upper right", fontsize=8, ncol=4)
    fig.suptitle(f"{data.title}: perceived motion "
                 "(otoliths fx, fy; canals roll, pitch, yaw rate)")
    return _save(fig, path)


# every plot of a run, by file name, in the order draw_plots draws them
PLOTS: dict[str, Callable[[Subplots], PlotSteps]] = {
    "error_cdf.png": _error_cdf_plot,
    "timeseries.png": _timeseries_plot,
    "workspace.png": _workspace_plot,
    "perception.png": _perception_plot,
}


def prepare(names: Iterable[str] | None = None) -> dict[str, PlotSteps]:
    """The plots ``names`` (default all, in :data:`PLOTS` order) with their frames built."""
    subplots = agg_subplots()
    prepared = {}
    for name, plot in PLOTS.items():
        if names is None or name in names:
            steps = plot(subplots)
            next(steps)
            prepared[name] = steps
    return prepared


def finish(prepared: dict[str, PlotSteps], data: PlotData, out_dir: Path) -> list[Path]:
    """Draw ``data`` into every prepared plot and save it in ``out_dir``; their paths."""
    paths = []
    for name, steps in prepared.items():
        try:
            steps.send((data, out_dir / name))
        except StopIteration as done:
            paths.append(done.value)
        else:  # a plot function yields once
            raise RuntimeError(f"plot {name} did not finish")
    return paths


def draw_plots(data: PlotData, out_dir: Path,
               names: Iterable[str] | None = None) -> list[Path]:
    """``error_cdf.png``, ``timeseries.png``, ``workspace.png``, ``perception.png`` (or the
    ``names`` of :data:`PLOTS` only), in that order.

    Fixed margins instead of ``tight_layout`` (which lays out every tick label once more
    before the figure is drawn: a third of the plotting time)."""
    return finish(prepare(names), data, out_dir)


def _save(fig: Any, path: Path) -> Path:
    from wmds_service.files import atomic_write

    # zlib level 1 (Pillow's default 6): the encoder's CPU 0.076 -> ~0.03 s for the four
    # figures, files +10-20 % (216 -> 248 kB beside a 26 MB MCAP); wmds run median 1.16 ->
    # 1.085 s over 10 interleaved pairs (issue #13)
    with atomic_write(path, "wb", durable=False) as fh:
        fig.savefig(fh, format="png", dpi=DPI, pil_kwargs={"compress_level": PNG_LEVEL})
    return path
