"""Imported once by the sweep's fork server, so that every sweep worker starts ready.

``wmds_service.studies.sweep`` runs its workers from a ``forkserver``: that server process imports
this module, which imports the simulation stack and runs one 10 ms job so that numba loads
the compiled kernels (from its disk cache) and the lazy imports of the metrics happen. Each
worker is then a fork of the server and starts with all of it in place, instead of paying
~0.5 s of imports and kernel loading itself. The server never runs SUMO, so the forked
workers start with no simulation open (libsumo allows one per process).
"""

from __future__ import annotations

from wmds_service.runner import prepare_job, run_job
from wmds_service.studies.sweep import run_one  # noqa: F401  (what the workers call)

WARM_UP_S = 0.01  # simulated seconds of the warm-up job


def warm_up() -> None:
    """Run one short job (kernel load and lazy imports); a failure only skips the warm-up
    (each worker then loads what it needs itself)."""
    try:
        run_job(prepare_job("horizontal8", "dynCLC", WARM_UP_S, {}))
    except Exception:  # noqa: BLE001  (never take the fork server down)
        pass


warm_up()
