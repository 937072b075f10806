"""Imported once by the sweep's fork server, so that every sweep worker starts ready.

The sweep and the service run their workers from a ``forkserver``
(:mod:`wmds_service.processes.warm`): that server process imports this module, which
imports the simulation stack and runs one 10 ms job with its artifacts so that numba loads
the compiled kernels (from its disk cache) and the lazy imports (metrics, matplotlib) happen. Each
worker is then a fork of the server and starts with all of it in place, instead of paying
~0.5 s of imports and kernel loading itself. The server never runs SUMO, so the forked
workers start with no simulation open (libsumo allows one per process).
"""

from __future__ import annotations

import gc
import tempfile
from pathlib import Path

from wmds_service.runner import prepare_job, run_job, write_artifacts
from wmds_service.studies.sweep import run_one  # noqa: F401  (what the workers call)

WARM_UP_S = 0.01  # simulated seconds of the warm-up job


def warm_up() -> None:
    """Run one short job and write its artifacts into a temporary folder (kernels of the
    loop and the MCAP writer loaded, matplotlib imported, lazy imports done); a failure
    only skips the warm-up (each worker then loads what it needs itself)."""
    try:
        result, metrics = run_job(prepare_job("horizontal8", "dynCLC", WARM_UP_S, {}))
        with tempfile.TemporaryDirectory(prefix="wmds-warm-up-") as tmp:
            write_artifacts(result, metrics, Path(tmp))
    except Exception:  # noqa: BLE001  (never take the fork server down)
        pass


warm_up()
# everything loaded so far out of the collector's reach: in each forked worker, its passes
# would write to these objects' pages and copy them (a fork's memory is shared until written)
gc.freeze()
