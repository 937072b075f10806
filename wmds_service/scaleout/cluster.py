"""``--scheduler`` values and the Dask client behind them.

``tcp://HOST:PORT`` (also ``tls://``) connects to a running scheduler; ``local:N`` starts a
``LocalCluster`` of N worker processes with one thread each (libsumo allows one simulation per
process, and the simulation holds the GIL), each warmed by
:mod:`wmds_service.studies.worker_preload`.
"""

from __future__ import annotations

import contextlib
import re
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from wmds_service.errors import InputError

_REMOTE = re.compile(r"^(tcp|tls)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(\d{1,5})$")
_LOCAL = re.compile(r"^local:(\d{1,4})$")
PRELOAD = "wmds_service.studies.worker_preload"
CONNECT_TIMEOUT_S = 15.0
INSTALL_HINT = "install the optional extra: pip install 'wmds[dask]' (the distributed package)"


@dataclass(frozen=True, slots=True)
class SchedulerSpec:
    """A parsed ``--scheduler``: ``address`` of a running scheduler, or ``local_workers``."""

    text: str
    address: str | None = None
    local_workers: int = 0


def parse_scheduler(text: str, *, field: str = "--scheduler") -> SchedulerSpec:
    """Parse ``tcp://HOST:PORT``, ``tls://HOST:PORT`` or ``local:N`` (N from 1 to 256).

    Raises
    ------
    InputError
        Anything else; the message names ``field`` and the valid forms.
    """
    value = text.strip()
    remote = _REMOTE.match(value)
    if remote is not None:
        port = int(remote.group(3))
        if not 1 <= port <= 65535:
            raise InputError(field, f"{text!r}: port {port} is not in 1..65535")
        return SchedulerSpec(text=value, address=value)
    local = _LOCAL.match(value)
    if local is not None:
        n = int(local.group(1))
        if not 1 <= n <= 256:
            raise InputError(field, f"{text!r}: local:N needs 1 <= N <= 256 workers")
        return SchedulerSpec(text=value, local_workers=n)
    raise InputError(field, f"{text!r}: expected tcp://HOST:PORT, tls://HOST:PORT (a running "
                     "Dask scheduler) or local:N (a LocalCluster of N processes)")


def require_distributed() -> Any:
    """The ``distributed`` module, or an :class:`InputError` saying how to install it."""
    try:
        import distributed
    except ImportError as exc:
        raise InputError("--scheduler", f"Dask is not installed: {INSTALL_HINT}") from exc
    return distributed


class ClusterUnreachable(RuntimeError):
    """No Dask scheduler answered at the address."""


@contextlib.contextmanager
def connect(spec: SchedulerSpec) -> Iterator[Any]:
    """A synchronous :class:`distributed.Client` for ``spec``; a local cluster is closed after.

    Raises
    ------
    InputError
        ``distributed`` is missing.
    ClusterUnreachable
        The scheduler did not answer within :data:`CONNECT_TIMEOUT_S`.
    """
    distributed = require_distributed()
    if spec.address is not None:
        try:
            client = distributed.Client(spec.address, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as exc:
            raise ClusterUnreachable(f"no Dask scheduler answered at {spec.address} within "
                                     f"{CONNECT_TIMEOUT_S:g} s: {exc}") from exc
        with client:
            yield client
        return
    cluster = distributed.LocalCluster(
        n_workers=spec.local_workers, threads_per_worker=1, processes=True,
        dashboard_address=None, host="127.0.0.1",
        # the nanny imports the stack and loads the kernels before the worker takes tasks
        preload=[PRELOAD])
    with cluster, distributed.Client(cluster) as client:
        yield client
