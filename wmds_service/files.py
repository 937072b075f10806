"""Writing files so that a reader never sees half of one (numpy-free, cheap to import)."""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any


@contextmanager
def atomic_write(path: Path, mode: str = "w", *, durable: bool = True) -> Iterator[IO[Any]]:
    """Write ``path`` via a temporary sibling and an atomic rename; a write that fails
    leaves the previous file and no temporary one.

    The rename alone is what keeps a reader from seeing half a file. ``durable`` adds an
    fsync before it, so the file also survives a power cut (a journal commit: 20-50 ms
    here, even for a small file). A run's artifacts are written with ``durable=False``:
    they can be made again from the job, and the service fsyncs them itself when it
    publishes them (:func:`wmds_service.jobs.worker.publish_artifacts`)."""
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        with open(tmp, mode) as fh:
            yield fh
            if durable:
                fh.flush()
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
