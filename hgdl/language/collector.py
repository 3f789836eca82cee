"""The cyclic garbage collector paused while the front end builds a description's objects.

Parsing and binding a description allocate a few hundred objects an event (tokens, parse
nodes, syntax and model records) and keep most of them until the end: every few thousand
allocations Python's collector would traverse them all again, a third of the parse's time at
1000 events and more the larger the file.  None of them forms a reference cycle (each is freed
by its reference count: ``tests/language/test_collector.py``), so nothing is left for the
collector to find; it runs again, as configured, once the outermost :func:`paused` block ends.
"""

from __future__ import annotations

import gc
from types import TracebackType

__all__ = ["paused"]


class paused:  # noqa: N801 - used as a context manager, like contextlib's
    """``with paused(): ...`` runs the block with the collector disabled (if it was enabled:
    nested blocks and a collector the caller disabled are left as they are)."""

    __slots__ = ("_resume",)

    def __enter__(self) -> None:
        self._resume = gc.isenabled()
        if self._resume:
            gc.disable()

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 traceback: TracebackType | None) -> None:
        if self._resume:
            gc.enable()
