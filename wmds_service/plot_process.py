"""The process that draws a run's plots while the run goes on (``wmds run``).

Importing this module is light (the standard library only): ``wmds run`` forks its
:class:`PlotProcess` first thing, before numpy, so the child imports numpy and matplotlib on
the other core while the parent imports the simulation stack and simulates. The drawing
itself is :mod:`wmds_service.plots`.
"""

from __future__ import annotations

import gc
import multiprocessing
import os
import pickle
import threading
import traceback
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from wmds_service.plots import PlotData, PlotSteps

# the plots a :class:`PlotProcess` hands to the process it forks once the data is there:
# about half of the drawing's CPU (horizontal8 60 s: error_cdf 0.22 s, timeseries 0.20,
# workspace 0.09, perception 0.29)
FORKED_PLOTS = ("workspace.png", "perception.png")


class PlotError(RuntimeError):
    """The plot process failed or ended without drawing (the message says which)."""


def _plot_server(conn: Any) -> None:
    """The child's side: import matplotlib and load the fonts (a small figure drawn), build
    the plots' frames if the data is not there yet (:func:`wmds_service.plots.prepare`),
    then draw the one :class:`PlotData` the parent sends; reply ``("ok", paths)`` or
    ``("error", traceback)``. End of file (the parent gone or done without plots) ends it."""
    import io

    from wmds_service.startup import imports_uncollected

    with imports_uncollected():
        from wmds_service.plots import DPI, agg_subplots, prepare

        fig, a = agg_subplots()(figsize=(1, 1))
        a.set_xlabel("x")
        fig.savefig(io.BytesIO(), format="png", dpi=DPI)
    # while the parent still simulates: the frames (axes, labels, grid) need no data
    prepared = None if conn.poll() else prepare()
    try:
        head, n_buffers = conn.recv()
        buffers = [conn.recv_bytes() for _ in range(n_buffers)]
    except EOFError:
        return
    data, out_dir = pickle.loads(head, buffers=buffers)
    try:
        paths = _draw_in_two(data, Path(out_dir), prepared)
    except Exception:  # noqa: BLE001  (reported to the parent, which raises it)
        conn.send(("error", traceback.format_exc()))
        return
    conn.send(("ok", [str(p) for p in paths]))


def _draw_in_two(data: PlotData, out_dir: Path,
                 prepared: dict[str, PlotSteps] | None = None) -> list[Path]:
    """Every plot, :data:`FORKED_PLOTS` in a process forked now and the rest in this one,
    at the same time: while the parent writes the MCAP, the three share the two cores
    instead of the plots waiting for one. ``prepared``: every plot with its frame built
    (else each process builds its own). An error in the forked one is raised here with its
    traceback."""
    from wmds_service.plots import PLOTS, finish, prepare

    here = tuple(name for name in PLOTS if name not in FORKED_PLOTS)
    read_fd, write_fd = os.pipe()
    # the objects made so far (matplotlib's modules, the data) out of the collector's reach:
    # its passes would write to their pages and copy them into the fork
    gc.freeze()
    pid = os.fork()
    if pid == 0:  # the forked process: draw, report a failure down the pipe, leave at once
        os.close(read_fd)
        code = 1
        try:
            mine = (prepare(FORKED_PLOTS) if prepared is None
                    else {name: prepared[name] for name in FORKED_PLOTS})
            finish(mine, data, out_dir)
            code = 0
        except BaseException:  # noqa: BLE001  (its traceback goes to the drawing process)
            os.write(write_fd, traceback.format_exc().encode())
        finally:
            os._exit(code)
    os.close(write_fd)
    try:
        finish(prepare(here) if prepared is None else {name: prepared[name] for name in here},
               data, out_dir)
    finally:
        with os.fdopen(read_fd, "rb") as fh:
            failure = fh.read().decode(errors="replace")
        _, status = os.waitpid(pid, 0)
    if failure or status != 0:
        raise PlotError(f"drawing {', '.join(FORKED_PLOTS)} failed (wait status {status})"
                        f"{':' + chr(10) + failure if failure else ''}")
    return [out_dir / name for name in PLOTS]


class PlotProcess:
    """A child process that draws one run's plots.

    Start it before the simulation (it imports matplotlib meanwhile, on the other core),
    :meth:`submit` the run's :class:`PlotData`, write the MCAP, then :meth:`result`. Started
    with ``fork`` while the parent is still light (call it before the heavy imports; the
    parent must have no threads then). A child that dies or fails raises :class:`PlotError`
    from :meth:`result`, with its traceback.
    """

    def __init__(self) -> None:
        ctx = multiprocessing.get_context("fork")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_plot_server, args=(child,), daemon=True,
                                 name="wmds-plots")
        self._proc.start()
        child.close()
        self._sender: threading.Thread | None = None
        self._send_failed = False

    def submit(self, data: PlotData, out_dir: Path) -> None:
        """Send the data to draw into ``out_dir`` and return at once.

        Pickle protocol 5 with the arrays out of band: each array goes down the pipe from its
        own memory, no pickled copy of the data is made (the run's peak RSS). A thread sends
        them: the pipe holds 64 KB, so the parent would otherwise wait until the child has
        imported matplotlib and reads (0.1-0.25 s of ``wmds run``). A child that is gone is
        a :class:`PlotError` from :meth:`result`."""
        buffers: list[pickle.PickleBuffer] = []
        head = pickle.dumps((data, str(out_dir)), protocol=5, buffer_callback=buffers.append)

        def send() -> None:
            try:
                self._conn.send((head, len(buffers)))
                for buf in buffers:
                    self._conn.send_bytes(buf.raw())
            except OSError:  # a broken pipe: the child died before the data came
                self._send_failed = True

        self._sender = threading.Thread(target=send, name="wmds-plot-data", daemon=True)
        self._sender.start()

    def result(self) -> list[Path]:
        """Wait for the plots; their paths."""
        if self._sender is not None:
            self._sender.join()
            if self._send_failed:
                self._conn.close()
                self._proc.join()
                raise PlotError(f"the plot process ended before drawing (exit code "
                                f"{self._proc.exitcode})")
        try:
            status, value = self._conn.recv()
        except EOFError:
            self._proc.join()
            raise PlotError(f"the plot process ended without drawing (exit code "
                            f"{self._proc.exitcode})") from None
        finally:
            self._conn.close()
        self._proc.join()
        if status != "ok":
            raise PlotError(f"drawing the plots failed:\n{value}")
        return [Path(p) for p in value]

    def close(self) -> None:
        """End the child without plots (nothing was submitted, or the run failed)."""
        if self._sender is not None:
            self._sender.join()
        self._conn.close()
        self._proc.join(timeout=5)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join()
