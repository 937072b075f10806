"""What a short-lived command's process does while it starts (standard library only)."""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def imports_uncollected() -> Iterator[None]:
    """Import without the cyclic collector, then move what was made out of its reach.

    An import of the stack or of matplotlib makes hundreds of thousands of objects that live
    as long as the process; the collector's passes over them during the import find nothing
    to free (matplotlib's import 0.48 -> 0.44 s CPU in a fresh process). Afterwards they are
    frozen (``gc.freeze``: later passes skip them, and a fork does not copy their pages when a
    pass would touch them) and collection resumes as it was."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        gc.freeze()
        if was_enabled:
            gc.enable()
