"""Warm child processes: forked from a server that has imported the stack and loaded the
compiled kernels, so a child starts ready instead of paying ~1.5 s of imports and kernel
loading.

One mechanism for the sweep and the service: Python's ``multiprocessing`` fork server, told
to import :data:`PRELOAD` first (:mod:`wmds_service.studies.worker_preload` imports the
simulation, runs one 10 ms job and writes its artifacts, so numba has loaded the kernels of
the loop and of the MCAP writer and matplotlib is imported). Each child is a fork of that
server: a process of its own (a crash or ``os._exit`` ends only it, libsumo gets a fresh
process; the server never runs SUMO), started in ~10 ms.

* the sweep: a ``ProcessPoolExecutor`` with ``mp_context=warm_context()``;
* the service: one ``warm_context().Process`` per job (:mod:`wmds_service.jobs.executor`).

The fork server is a child of the process that first uses it and exits when that process
dies (multiprocessing keeps a pipe to it). Where the platform has no fork server the
context is ``spawn`` (cold children).
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.context

#: Modules the fork server imports before it forks any child.
PRELOAD = ["wmds_service.studies.worker_preload", "wmds_service.jobs.worker"]


def has_fork_server() -> bool:
    """Whether this platform has multiprocessing's fork server (Linux, macOS)."""
    return "forkserver" in multiprocessing.get_all_start_methods()


def warm_context() -> multiprocessing.context.BaseContext:
    """The start method of warm children: ``forkserver`` with :data:`PRELOAD`, else
    ``spawn``. Never plain ``fork``: the parent may have threads or a SUMO simulation
    open."""
    if has_fork_server():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(PRELOAD)
        return ctx
    return multiprocessing.get_context("spawn")


def ensure_fork_server() -> None:
    """Start the fork server now (it imports and warms up, ~2 s) rather than at the first
    child; a no-op without one. Blocking: call it from a thread in async code."""
    if has_fork_server():
        warm_context()
        from multiprocessing import forkserver

        forkserver.ensure_running()
